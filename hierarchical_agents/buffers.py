"""Replay buffer of graph observations with per-CAV-slot transitions.

SB3's ``DictReplayBuffer`` holds one scalar reward and done per env and step,
and its next observation is always the next step's. Here one env step carries
up to M CAV transitions, each with its own reward, done and presence mask, and a
lane-changing transition spans Δ steps that start at different steps for
different CAVs. So this buffer stores each observation once (a *snapshot*) and
one transition per (snapshot, slot) that points at its own next snapshot;
samples are SB3-style NamedTuples of (snapshot, slot) pairs.

To keep memory low only the CAV rows ``adj[:M]`` are stored (HV rows hold only
their self-loop, which the extractors rebuild), and only one dimension's keys.

``PrioritizedGraphReplayBuffer`` draws the same transitions in proportion to
their TD errors (proportional prioritised replay, Schaul et al., 2016); the
paper samples uniformly, which ``replay_buffer`` builds for α = 0.

With ``n_steps`` > 1 a drawn transition carries the n-step return: its slot's
chain of transitions (each points at the snapshot where the next one starts)
is followed at sampling time, as SB3's ``NStepReplayBuffer`` does over its
consecutive rows; SB3's buffer cannot be used, since its rows are env steps
of one env and ours are per-slot transitions of varying length. The paper's
targets are one-step (``n_steps`` = 1, the default).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import torch
from gymnasium import spaces
from torch import Tensor

from hierarchical_agents.adapter import NODE_MASK, adj_key, graph_sizes, nodes_key
from hierarchical_agents.sum_tree import SumTree


class GraphReplaySamples(NamedTuple):
    """A batch of B CAV transitions.

    Attributes:
        observations: ``nodes_*`` [B, N, F], ``adj_*`` [B, M, N], ``node_mask``
            [B, N].
        slots: [B] long, the CAV slot of each transition.
        actions: [B] (long lane/joint index, or float normalised accel in [-1, 1]).
        next_observations: like ``observations``.
        rewards: [B] float.
        dones: [B] float, 1 where the slot's outcome is final (no bootstrap).
        weights: [B] float importance-sampling weights of a prioritised draw
            (largest 1), or None for a uniform draw.
        discounts: [B] float γ^k that multiplies the bootstrap of an n-step
            sample (k ≤ n the transitions it sums; SB3's field of that name),
            or None for one-step samples (the learner's γ).
        next_action_masks: [B, A] bool, the actions allowed in the next
            observation (stored with its snapshot), or None for a buffer
            that keeps no masks.
        indices: [B] int64 flat (snapshot · M + slot) indices of a draw from
            a prioritised buffer (by priority or uniform), for
            ``update_priorities``; None for a ``GraphReplayBuffer`` draw.
    """

    observations: dict[str, Tensor]
    slots: Tensor
    actions: Tensor
    next_observations: dict[str, Tensor]
    rewards: Tensor
    dones: Tensor
    weights: Tensor | None = None
    indices: np.ndarray | None = None
    discounts: Tensor | None = None
    next_action_masks: Tensor | None = None


class GraphReplayBuffer:
    """Ring buffer of snapshots plus per-slot transitions between snapshots.

    Args:
        buffer_size: number of snapshots kept.
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``: which node features and adjacency to keep.
        discrete: whether actions are integer indices (else float).
        device: torch device of the samples.
        n_steps: transitions summed into each sample's return (1: one-step).
        gamma: discount per transition of the n-step return (used for
            ``n_steps`` > 1).
        action_mask_width: A > 0 keeps, with each snapshot, the [M, A] mask
            of the discrete actions allowed in it (the env's
            ``lane_action_mask``, or a joint action's version of it) and
            returns the next snapshot's with each sample; 0 keeps none.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        dimension: str,
        discrete: bool,
        device: torch.device | str = "cpu",
        n_steps: int = 1,
        gamma: float = 0.99,
        action_mask_width: int = 0,
    ) -> None:
        if buffer_size < 2:
            raise ValueError(f"buffer_size must be >= 2, got {buffer_size}")
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if action_mask_width < 0 or (action_mask_width and not discrete):
            raise ValueError(
                f"action_mask_width must be 0, or > 0 for discrete actions; got "
                f"{action_mask_width} (discrete={discrete})"
            )
        self.n_steps = n_steps
        self.gamma = gamma
        n, m = graph_sizes(observation_space)
        f = observation_space[nodes_key(dimension)].shape[-1]
        self.buffer_size = buffer_size
        self.dimension = dimension
        self.device = torch.device(device)
        self.nodes_key, self.adj_key = nodes_key(dimension), adj_key(dimension)
        self.n_cavs = m
        self.nodes = np.zeros((buffer_size, n, f), dtype=np.float32)
        self.adj = np.zeros((buffer_size, m, n), dtype=np.float32)
        self.node_mask = np.zeros((buffer_size, n), dtype=np.float32)
        self.valid = np.zeros((buffer_size, m), dtype=bool)
        self.actions = np.zeros((buffer_size, m), np.int64 if discrete else np.float32)
        self.rewards = np.zeros((buffer_size, m), dtype=np.float32)
        self.dones = np.zeros((buffer_size, m), dtype=np.float32)
        self.next_index = np.zeros((buffer_size, m), dtype=np.int64)
        self._arrays = self._ARRAYS
        if action_mask_width:
            self.action_mask = np.zeros((buffer_size, m, action_mask_width), bool)
            self._arrays = (*self._ARRAYS, "action_mask")
        self.pos = 0
        self.full = False
        self._valid_flat: np.ndarray | None = None  # cache, see ``_valid_indices``
        self._unsaved = (0, 0)  # rows [lo, hi) written since ``mark_saved``

    def __len__(self) -> int:
        """Number of stored transitions."""
        return int(self._valid_indices().size)

    _ARRAYS = (
        "nodes", "adj", "node_mask", "valid", "actions", "rewards", "dones",
        "next_index",
    )  # fmt: skip
    """The per-snapshot arrays of every buffer; ``action_mask`` joins them in a
    buffer that keeps masks (``_arrays`` lists a buffer's own)."""

    @property
    def action_mask_width(self) -> int:
        """Actions per stored mask row (0: the buffer keeps no masks)."""
        return self.action_mask.shape[-1] if "action_mask" in self._arrays else 0

    def layout(self) -> dict[str, Any]:
        """What a saved buffer must share with a model's to replace it."""
        return {
            "kind": type(self).__name__,
            "buffer_size": self.buffer_size,
            "dimension": self.dimension,
            "nodes": self.nodes.shape[1:],
            "adj": self.adj.shape[1:],
            "actions": self.actions.dtype.name,
            "n_steps": self.n_steps,
            **({"gamma": self.gamma} if self.n_steps > 1 else {}),
            **({"action_mask_width": w} if (w := self.action_mask_width) else {}),
        }

    @property
    def filled(self) -> int:
        """Number of snapshot rows in use."""
        return self.buffer_size if self.full else self.pos

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the filled snapshots only (the arrays are preallocated)."""
        state = self.__dict__.copy()
        state["_valid_flat"] = None
        for name in self._arrays:
            state[name] = state[name][: self.filled]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickled buffer at its full capacity."""
        state.setdefault("_arrays", self._ARRAYS)  # pickles before masks
        for name in state["_arrays"]:
            filled = state[name]
            array = np.zeros((state["buffer_size"], *filled.shape[1:]), filled.dtype)
            array[: len(filled)] = filled
            state[name] = array
        state.setdefault("_valid_flat", None)  # pickles of 0.3 lack the cache
        state.setdefault("n_steps", 1)  # pickles of 0.3: one-step returns
        state.setdefault("gamma", 0.99)
        self.__dict__.update(state)
        self._unsaved = (0, self.filled)  # saved nowhere this buffer knows of

    # ------------------------------------------------- incremental checkpoints
    def unsaved_rows(self) -> tuple[int, int]:
        """Rows ``[lo, hi)`` that hold every row written since ``mark_saved``.

        A transition completes a snapshot that may precede the last save (an
        L transition spans Δ steps), so ``lo`` can lie below that save's end;
        after a wrap-around the range covers the whole buffer.
        """
        return self._unsaved

    def mark_saved(self) -> None:
        """Record that every row written so far is saved."""
        self._unsaved = (0, 0)

    def rows(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Views of rows ``[lo, hi)`` of every per-snapshot array."""
        return {name: getattr(self, name)[lo:hi] for name in self._arrays}

    def write_rows(self, lo: int, rows: dict[str, np.ndarray]) -> None:
        """Put rows saved by ``rows`` back, from row ``lo`` on."""
        for name in self._arrays:
            getattr(self, name)[lo : lo + len(rows[name])] = rows[name]
        self._valid_flat = None

    def without_rows(self) -> GraphReplayBuffer:
        """A shallow copy that pickles everything but the rows (shared state)."""
        shell = object.__new__(type(self))  # not copy.copy: it would allocate
        shell.__dict__.update(self.__dict__)  # the rows through __setstate__
        for name in self._arrays:
            setattr(shell, name, getattr(self, name)[:0])
        return shell

    def _written(self, row: int) -> None:
        lo, hi = self._unsaved
        self._unsaved = (row, row + 1) if lo >= hi else (min(lo, row), max(hi, row + 1))

    def add_observation(
        self, obs: dict[str, np.ndarray], action_mask: np.ndarray | None = None
    ) -> int:
        """Store a snapshot and return its index (overwrites the oldest).

        Args:
            obs: one unbatched env observation (full ``adj``; rows M: dropped).
            action_mask: [M, A] bool, the actions allowed in ``obs``; needed
                by (and only by) a buffer that keeps masks.

        Raises:
            ValueError: on a mask given to a buffer without masks, or missing
                or of the wrong shape for one with them.
        """
        width = self.action_mask_width
        if (action_mask is None) != (width == 0):
            kept = f"[M, {width}] masks" if width else "no masks"
            raise ValueError(
                f"action_mask is {'missing' if width else 'given'}: this buffer "
                f"keeps {kept}"
            )
        i = self.pos
        if width:
            mask = np.asarray(action_mask, dtype=bool)
            if mask.shape != (self.n_cavs, width):
                raise ValueError(
                    f"action_mask of shape {mask.shape}, expected "
                    f"({self.n_cavs}, {width})"
                )
            self.action_mask[i] = mask
        self.nodes[i] = obs[self.nodes_key]
        self.adj[i] = obs[self.adj_key][: self.n_cavs]
        self.node_mask[i] = obs[NODE_MASK]
        self.valid[i] = False
        self._valid_flat = None
        self._written(i)
        self.pos = (i + 1) % self.buffer_size
        self.full = self.full or self.pos == 0
        return i

    def add_transitions(
        self,
        index: int,
        slots: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        next_index: np.ndarray | int,
    ) -> None:
        """Complete the transitions of ``slots`` that start at snapshot ``index``.

        Args:
            index: snapshot of the observation the actions were chosen on.
            slots: [M] bool, which slots hold a transition.
            actions: [M] actions.
            rewards: [M] rewards.
            dones: [M] bool, final outcome (no bootstrap).
            next_index: [M] or scalar, snapshot of each slot's next observation.
        """
        slots = np.asarray(slots, dtype=bool)
        self.valid[index] |= slots
        self._valid_flat = None
        self._written(index)
        self.actions[index, slots] = np.asarray(actions)[slots]
        self.rewards[index, slots] = np.asarray(rewards)[slots]
        self.dones[index, slots] = np.asarray(dones, dtype=np.float32)[slots]
        nxt = np.broadcast_to(np.asarray(next_index), slots.shape)
        self.next_index[index, slots] = nxt[slots]

    def sample(
        self,
        batch_size: int,
        rng: np.random.Generator,
        beta: float = 1.0,
        uniform: bool = False,
    ) -> GraphReplaySamples:
        """Draw ``batch_size`` transitions uniformly (with replacement).

        Args:
            batch_size: transitions to draw.
            rng: the learner's generator.
            beta: importance-sampling exponent of a prioritised buffer; a
                uniform draw needs no weights (``weights`` is None).
            uniform: used by a prioritised buffer; this one always draws
                uniformly.

        Raises:
            ValueError: if the buffer holds no transition.
        """
        return self._samples(self._uniform_pick(batch_size, rng))

    def _uniform_pick(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Flat indices of ``batch_size`` transitions drawn uniformly."""
        flat = self._valid_indices()
        if flat.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return flat[rng.integers(0, flat.size, size=batch_size)]

    def _samples(
        self,
        pick: np.ndarray,
        weights: np.ndarray | None = None,
        tracked: bool = False,
    ) -> GraphReplaySamples:
        """The transitions at flat indices ``pick``.

        Args:
            pick: flat (snapshot · M + slot) indices.
            weights: importance-sampling weights (None: a plain mean).
            tracked: return ``pick`` as ``indices``, for priority updates.
        """
        idx, slots = np.divmod(pick, self.n_cavs)
        rewards, dones, nxt, discounts = self._returns(idx, slots)
        prioritised = weights is not None
        return GraphReplaySamples(
            observations=self._obs(idx),
            slots=self._tensor(slots),
            actions=self._tensor(self.actions[idx, slots]),
            next_observations=self._obs(nxt),
            rewards=self._tensor(rewards),
            dones=self._tensor(dones),
            weights=self._tensor(weights.astype(np.float32)) if prioritised else None,
            indices=pick if tracked else None,
            discounts=None if discounts is None else self._tensor(discounts),
            next_action_masks=(
                self._tensor(self.action_mask[nxt, slots])
                if self.action_mask_width
                else None
            ),
        )

    def _returns(
        self, idx: np.ndarray, slots: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """Return, done, bootstrap snapshot and γ^k of the transitions at ``idx``.

        A slot's next transition starts at the snapshot its current one points
        at; the sum stops after ``n_steps`` transitions, at a terminal one, or
        where no completed transition of the slot starts (the episode's final
        observation after a time limit, or a transition still open), and then
        bootstraps from that snapshot with γ^k, k the transitions summed.
        Chains only run forward in time, into snapshots newer than ``idx``, so
        a stored transition's chain is never overwritten before it is.

        Returns:
            rewards [B], dones [B], next snapshot indices [B], and discounts
            [B] (None for ``n_steps`` = 1).
        """
        rewards = self.rewards[idx, slots]
        dones = self.dones[idx, slots]
        nxt = self.next_index[idx, slots]
        if self.n_steps == 1:
            return rewards, dones, nxt, None
        rewards, dones, nxt = rewards.copy(), dones.copy(), nxt.copy()
        discounts = np.full(idx.shape, self.gamma, dtype=np.float32)
        for _ in range(self.n_steps - 1):
            go = np.flatnonzero((dones == 0) & self.valid[nxt, slots])
            if go.size == 0:
                break
            j, s = nxt[go], slots[go]
            rewards[go] += discounts[go] * self.rewards[j, s]
            dones[go] = self.dones[j, s]
            nxt[go] = self.next_index[j, s]
            discounts[go] *= self.gamma
        return rewards, dones, nxt, discounts

    def _valid_indices(self) -> np.ndarray:
        """Flat (snapshot · M + slot) indices of the stored transitions.

        Kept until the next write: a training call draws its gradient steps'
        batches back to back, and scanning the full buffer (100 000 × 5
        flags, ≈ 0.3 ms) once per batch cost ≈ 5 % of an F gradient step.
        """
        if self._valid_flat is None:
            self._valid_flat = np.flatnonzero(self.valid)
        return self._valid_flat

    def _obs(self, idx: np.ndarray) -> dict[str, Tensor]:
        return {
            self.nodes_key: self._tensor(self.nodes[idx]),
            self.adj_key: self._tensor(self.adj[idx]),
            NODE_MASK: self._tensor(self.node_mask[idx]),
        }

    def _tensor(self, array: np.ndarray) -> Tensor:
        return torch.as_tensor(array, device=self.device)


class PrioritizedGraphReplayBuffer(GraphReplayBuffer):
    """``GraphReplayBuffer`` that draws transitions in proportion to priority.

    A transition's priority is (|δ| + ``priority_offset``)^α, δ its last TD
    error; a new one gets the largest priority so far, so it is drawn at least
    once soon. Draws are stratified over the total priority and carry the
    importance-sampling weights (p_i / min_batch p)^(−β), largest 1 in each
    batch, that correct the TD loss toward the uniform expectation.

    Args:
        buffer_size: number of snapshots kept.
        observation_space: the env's Dict observation space.
        dimension: ``"L"`` or ``"F"``.
        discrete: whether actions are integer indices (else float).
        alpha: priority exponent α > 0 (α = 0 is uniform: ``GraphReplayBuffer``).
        priority_offset: added to |δ| so no stored transition becomes undrawable.
        device: torch device of the samples.
        n_steps: transitions summed into each sample's return (1: one-step).
        gamma: discount per transition of the n-step return.
        action_mask_width: as in ``GraphReplayBuffer``.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        dimension: str,
        discrete: bool,
        alpha: float,
        priority_offset: float = 1e-3,
        device: torch.device | str = "cpu",
        n_steps: int = 1,
        gamma: float = 0.99,
        action_mask_width: int = 0,
    ) -> None:
        super().__init__(
            buffer_size,
            observation_space,
            dimension,
            discrete,
            device,
            n_steps,
            gamma,
            action_mask_width,
        )
        if alpha <= 0:
            raise ValueError(f"alpha must be > 0, got {alpha}")
        if priority_offset <= 0:
            raise ValueError(f"priority_offset must be > 0, got {priority_offset}")
        self.alpha = alpha
        self.priority_offset = priority_offset
        self.priorities = SumTree(buffer_size * self.n_cavs)
        self.max_priority = 1.0

    def layout(self) -> dict[str, Any]:
        """As ``GraphReplayBuffer.layout``, with the priority settings."""
        return {
            **super().layout(),
            "alpha": self.alpha,
            "priority_offset": self.priority_offset,
        }

    def add_observation(
        self, obs: dict[str, np.ndarray], action_mask: np.ndarray | None = None
    ) -> int:
        """Store a snapshot; the overwritten one's transitions get priority 0."""
        i = super().add_observation(obs, action_mask)
        self.priorities.set(self._flat(i, np.arange(self.n_cavs)), 0.0)
        return i

    def add_transitions(
        self,
        index: int,
        slots: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        next_index: np.ndarray | int,
    ) -> None:
        """As ``GraphReplayBuffer.add_transitions``; new ones at max priority."""
        super().add_transitions(index, slots, actions, rewards, dones, next_index)
        new = np.flatnonzero(np.asarray(slots, dtype=bool))
        self.priorities.set(self._flat(index, new), self.max_priority)

    def sample(
        self,
        batch_size: int,
        rng: np.random.Generator,
        beta: float = 1.0,
        uniform: bool = False,
    ) -> GraphReplaySamples:
        """Draw ``batch_size`` transitions, one per equal slice of the priority.

        Args:
            batch_size: transitions to draw.
            rng: the learner's generator.
            beta: importance-sampling exponent β ∈ [0, 1] (1: full correction).
            uniform: draw uniformly instead, as ``GraphReplayBuffer`` does (the
                same draws from the same generator, no weights), still
                returning the indices so that the TD errors update the
                priorities.

        Raises:
            ValueError: if the buffer holds no transition or β is out of range.
        """
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta}")
        if uniform:
            return self._samples(self._uniform_pick(batch_size, rng), tracked=True)
        total = self.priorities.total
        if total <= 0.0:
            raise ValueError("cannot sample from an empty replay buffer")
        mass = (np.arange(batch_size) + rng.random(batch_size)) * (total / batch_size)
        pick = self.priorities.find(mass)
        priority = self.priorities.get(pick)
        weights = (priority / priority.min()) ** -beta
        return self._samples(pick, weights, tracked=True)

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Set the priorities of drawn transitions from their new TD errors.

        Args:
            indices: [B] ``GraphReplaySamples.indices`` of the draw.
            td_errors: [B] |δ| of each drawn transition.
        """
        priority = (np.abs(td_errors) + self.priority_offset) ** self.alpha
        # A transition overwritten since the draw keeps priority 0.
        alive = self.priorities.get(indices) > 0
        self.priorities.set(indices[alive], priority[alive])
        self.max_priority = max(self.max_priority, float(priority.max()))

    def _flat(self, index: int, slots: np.ndarray) -> np.ndarray:
        return index * self.n_cavs + slots


def replay_buffer(
    buffer_size: int,
    observation_space: spaces.Dict,
    dimension: str,
    discrete: bool,
    alpha: float,
    device: torch.device | str = "cpu",
    n_steps: int = 1,
    gamma: float = 0.99,
    action_mask_width: int = 0,
) -> GraphReplayBuffer:
    """A uniform buffer for α = 0 (the paper), else a prioritised one.

    ``n_steps`` and ``gamma`` set the return of each sample (one-step for
    ``n_steps`` = 1, the paper's); ``action_mask_width`` > 0 keeps action
    masks with the snapshots (``GraphReplayBuffer``).
    """
    if alpha < 0:
        raise ValueError(f"alpha must be >= 0, got {alpha}")
    args = (buffer_size, observation_space, dimension, discrete)
    options: dict[str, Any] = {
        "device": device,
        "n_steps": n_steps,
        "gamma": gamma,
        "action_mask_width": action_mask_width,
    }
    if alpha == 0:
        return GraphReplayBuffer(*args, **options)
    return PrioritizedGraphReplayBuffer(*args, alpha, **options)


def train_on_batch(
    buffer: GraphReplayBuffer,
    batch_size: int,
    rng: np.random.Generator,
    beta: float,
    train_step: Callable[[GraphReplaySamples], tuple[Any, ...]],
    uniform: bool = False,
) -> tuple[Any, ...]:
    """Draw a batch, take ``train_step`` on it, feed its TD errors back.

    Args:
        buffer: the replay buffer.
        batch_size: transitions per batch.
        rng: the learner's generator.
        beta: importance-sampling exponent (used by a prioritised buffer).
        train_step: returns (losses ..., |δ| [B] numpy array).
        uniform: a prioritised buffer draws uniformly (its priorities still
            follow the TD errors).

    Returns:
        ``train_step``'s losses, without the TD errors.
    """
    batch = buffer.sample(batch_size, rng, beta, uniform=uniform)
    *losses, td_errors = train_step(batch)
    if batch.indices is not None:
        assert isinstance(buffer, PrioritizedGraphReplayBuffer)
        buffer.update_priorities(batch.indices, td_errors)
    return tuple(losses)


def importance_weighted(
    loss: Callable[..., Tensor], q: Tensor, target: Tensor, batch: GraphReplaySamples
) -> Tensor:
    """``loss(q, target)``, each sample weighted by the batch's IS weight.

    Args:
        loss: an elementwise torch loss such as ``F.mse_loss``.
        q: [B] predictions.
        target: [B] TD targets.
        batch: the batch (uniform draws have no weights: the plain mean).
    """
    if batch.weights is None:
        return loss(q, target)
    return (batch.weights * loss(q, target, reduction="none")).mean()


_Pending = tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class StepWriter:
    """Feeds a buffer whose transitions all span one env step (F, D3QN).

    Each step's snapshot is written before acting; the step's transitions are
    completed once the next snapshot exists (the next step's, or the episode's
    final observation).

    Args:
        buffer: the buffer to fill.
    """

    def __init__(self, buffer: GraphReplayBuffer) -> None:
        self.buffer = buffer
        self._pending: _Pending | None = None

    def observe(
        self, obs: dict[str, np.ndarray], action_mask: np.ndarray | None = None
    ) -> int:
        """Write the snapshot ``obs``, completing the previous step; its index.

        ``action_mask`` is the snapshot's mask, for a buffer that keeps masks.
        """
        index = self.buffer.add_observation(obs, action_mask)
        if self._pending is not None:
            start, slots, actions, rewards, dones, own_state = self._pending
            next_index = np.where(own_state, start, index)
            self.buffer.add_transitions(
                start, slots, actions, rewards, dones, next_index=next_index
            )
            self._pending = None
        return index

    def step(
        self,
        index: int,
        slots: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        bootstrap_own_state: np.ndarray | None = None,
    ) -> None:
        """Hold the step's transitions (from snapshot ``index``) until the next.

        Args:
            index: the snapshot the step's actions were chosen on.
            slots: [M] bool, the slots with a transition in this step.
            actions: [M] their actions.
            rewards: [M] their rewards.
            dones: [M] bool, outcomes that end the return.
            bootstrap_own_state: [M] bool, slots whose (not done) transition
                bootstraps from snapshot ``index`` itself, not the next one:
                the vehicle has left, so the next snapshot does not show it.
                None: none.
        """
        own_state = np.zeros(np.shape(slots), dtype=bool)
        if bootstrap_own_state is not None:
            own_state = np.asarray(bootstrap_own_state, dtype=bool)
        self._pending = (index, slots, actions, rewards, dones, own_state)

    def discard(self) -> None:
        """Drop a held step (an interrupted episode)."""
        self._pending = None
