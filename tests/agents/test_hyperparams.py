from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hierarchical_agents.hyperparams import DDPGHyperparams, DQNHyperparams


@pytest.mark.parametrize(
    ("cls", "values", "message"),
    [
        (DDPGHyperparams, {"bootstrap_at_trip_end": "false"}, "expected bool"),
        (DDPGHyperparams, {"actor_learning_rate": "1e-3x"}, "expected float"),
        (DDPGHyperparams, {"batch_size": 64.0}, "expected int"),
        (DDPGHyperparams, {"priority_after_exploration": 1}, "expected bool"),
        (DQNHyperparams, {"gamma": True}, "expected float"),
        (DQNHyperparams, {"net_arch": (64, "a")}, r"expected tuple\[int, \.\.\.\]"),
        (DQNHyperparams, {"td_loss": 1}, "expected str"),
    ],
)
def test_hyperparams__refuse_a_value_of_the_wrong_type(cls, values, message) -> None:
    name = next(iter(values))
    with pytest.raises(ValueError, match=f"{cls.__name__}.{name}=.*{message}"):
        cls(**values)


def test_hyperparams__take_numpy_scalars_ints_for_floats_and_lists() -> None:
    params = DQNHyperparams(
        learning_rate=1, exploration_steps=np.int64(500), gamma=np.float32(0.9)
    )
    assert params.exploration_steps == 500
    assert DDPGHyperparams(actor_net_arch=[32, 32]).actor_net_arch == [32, 32]


def test_hyperparams__a_field_type_without_a_check_is_a_clear_error() -> None:
    @dataclasses.dataclass(frozen=True)
    class WithOptional(DQNHyperparams):
        extra: float | None = None

    with pytest.raises(TypeError, match="WithOptional.extra: no type check"):
        WithOptional()


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"td_loss": "l1"}, "td_loss='l1': allowed"),
        ({"masked_exploration": "any"}, "masked_exploration='any': allowed"),
        ({"masked_exploration": "all"}, "needs action_masking=True"),
        ({"mask_scope": "lanes"}, "mask_scope='lanes': allowed"),
        ({"mask_scope": "keep_only"}, "needs action_masking=True"),
    ],
)
def test_dqn_hyperparams__refuse_a_value_outside_its_choices(values, message) -> None:
    with pytest.raises(ValueError, match=message):
        DQNHyperparams(**values)
