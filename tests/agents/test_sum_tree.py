from __future__ import annotations

import numpy as np
import pytest

from hierarchical_agents.sum_tree import SumTree


def test_sum_tree__total_and_draw_frequencies_follow_the_priorities() -> None:
    tree = SumTree(5)  # not a power of two
    tree.set(np.arange(5), np.array([0.0, 1.0, 3.0, 0.0, 6.0]))
    assert tree.total == pytest.approx(10.0)
    mass = np.random.default_rng(0).random(20_000) * tree.total
    counts = np.bincount(tree.find(mass), minlength=5) / mass.size
    np.testing.assert_allclose(counts, [0.0, 0.1, 0.3, 0.0, 0.6], atol=0.01)


def test_sum_tree__updates_refresh_the_sums_and_zero_leaves_are_never_found() -> None:
    tree = SumTree(1000)
    tree.set(np.arange(1000), 1.0)
    tree.set(np.arange(0, 1000, 2), 0.0)  # every even item off
    tree.set(np.array([1, 1]), np.array([5.0, 5.0]))  # a repeated item
    assert tree.total == pytest.approx(499 + 5.0)
    # Masses at and past the boundaries, where rounding could step into a
    # subtree of sum 0.
    mass = np.concatenate(
        [np.linspace(0, tree.total, 5000), [np.nextafter(tree.total, 0)]]
    )
    found = tree.find(mass)
    assert np.all(found % 2 == 1) and np.all(tree.get(found) > 0)


@pytest.mark.parametrize("bad", [-1.0, np.nan, np.inf])
def test_sum_tree__bad_priorities_and_capacity_raise(bad: float) -> None:
    with pytest.raises(ValueError, match="priorities"):
        SumTree(4).set(np.array([0]), bad)
    with pytest.raises(ValueError, match="capacity"):
        SumTree(0)


def test_sum_tree__every_inner_node_is_the_sum_of_its_children_after_batches() -> None:
    rng = np.random.default_rng(0)
    tree = SumTree(300)  # 512 leaves, 9 levels
    for _ in range(200):
        items = rng.integers(0, 300, rng.integers(1, 80))  # repeats included
        tree.set(items, rng.random(items.size))
    inner = np.arange(1, tree._leaves)
    np.testing.assert_array_equal(
        tree.tree[inner], tree.tree[2 * inner] + tree.tree[2 * inner + 1]
    )
    assert tree.tree[tree._leaves + 300 :].sum() == 0.0  # padding leaves stay 0
