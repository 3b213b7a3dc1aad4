"""Hyperparameters of each decision dimension, defaults from Table III.

Step units: the lane-changing (L) dimension counts *L steps* (one per Δ = 5 env
steps, Table III's 0.5 s time-step); the following (F) dimension and the flat
D3QN count env steps (0.1 s). See docs/agents.md for how Table III's two
"time-step of ... update" rows are read.
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

_T = TypeVar("_T")

TD_LOSSES = {"mse", "huber"}
"""Allowed ``DQNHyperparams.td_loss`` values."""

MASKED_EXPLORATIONS = {"allowed", "all"}
"""Allowed ``DQNHyperparams.masked_exploration`` values."""

MASK_SCOPES = {"road", "keep_only"}
"""Allowed ``DQNHyperparams.mask_scope`` values."""

FIELDS_ADDED_LATER: dict[str, Any] = {
    "n_steps": 1,
    "bootstrap_at_trip_end": False,
    "action_masking": False,
    "masked_exploration": "allowed",
    "mask_scope": "road",
}
"""Hyperparameters added after benchmark folders began to record them, each
with the value the code before it behaved as: a recorded group that lacks one
was run at that value (``benchmark.cell`` matches it so)."""


def from_mapping(cls: type[_T], values: _T | Mapping[str, Any] | None) -> _T:
    """Build a hyperparameter dataclass from an instance, a mapping or None.

    Raises:
        ValueError: on an unknown key (the message lists the valid ones).
    """
    if values is None:
        return cls()
    if isinstance(values, cls):
        return values
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(
            f"unknown {cls.__name__} keys {unknown}; valid keys: {sorted(names)}"
        )
    return cls(**dict(values))


@dataclass(frozen=True)
class DQNHyperparams:
    """EG-GDDQN (L dimension) and flat D3QN settings.

    Attributes:
        learning_rate: Adam learning rate (Table III: 0.00075).
        buffer_size: replay snapshots kept (not in the paper): 200 000 holds
            every L decision of a 1000-episode run (≈ 175 000); the flat
            D3QN counts env steps, so its buffer holds the last 200 000.
        batch_size: transitions per gradient step (Table III: 64).
        gamma: discount per decision (Table III: 0.99).
        tau: soft update rate, applied after every gradient step as in
            Algorithm 1 (Table III: 0.01).
        exploration_initial: ε_0 (Table III: 0.6).
        exploration_final: ε_T (Table III: 0.02).
        exploration_steps: T [dimension steps] (Table III: 140000).
        learning_starts: steps before the first gradient step.
        train_freq: steps between training calls (Table III's "time-step of
            current network update": 100).
        gradient_steps: gradient steps per training call.
        net_arch: hidden widths of the value and advantage streams.
        max_grad_norm: gradient clipping norm.
        td_loss: ``"mse"``, the squared TD error δ² of eq. "Lvalue" (default),
            or ``"huber"`` (SB3's DQN), whose gradient is bounded: it moves the
            rare large errors of crashes (≈ 50) no more than a 1-point error,
            and the advantages of the lane commands stay ≈ 0 (docs/agents.md).
        priority_exponent: α of prioritised replay, 0.6 by default; the paper
            samples uniformly (α = 0). At the paper's budget, with the
            whole-run buffers, PAH-MLGAT crashes on 2.8 % of its test trips
            against 11.6 % with uniform 100 000-snapshot buffers
            (docs/agents.md § "Hyperparameters").
        priority_weight_initial: β_0 of the importance-sampling weights,
            raised linearly to 1 over ``exploration_steps`` (used for α > 0).
        priority_after_exploration: with α > 0, draw uniformly until the ε
            schedule ends (``exploration_steps``) and by priority from then on;
            the priorities are kept up to date from the first draw.
        n_steps: transitions n summed into each TD target, the n-step return
            r_t + γ r_{t+1} + … + γ^(n−1) r_{t+n−1} + γ^n max Q(g_{t+n}), cut
            short at an outcome or a time limit; not in the paper, whose
            targets are one-step (1, the default).
        action_masking: choose and bootstrap among the lane commands the env
            can run (``info["lane_action_mask"]``: none while a change is
            under way, none off the road's lanes): the ε-greedy draw and the
            greedy choice skip the others, and the double-DQN target
            maximises over the next observation's allowed commands, so an
            ignored command never trains its Q-value (invalid-action masking,
            as sb3-contrib's ``MaskablePPO`` does for policy gradients). The
            flat D3QN masks its joint actions by their lane part, "keep" only
            on the steps where the env reads no lane command. Not in the
            paper, whose network scores every command in every state (False,
            the default).
        masked_exploration: with ``action_masking``, what the ε draw runs
            over: ``"allowed"`` (default), uniformly over the allowed
            commands, as ``MaskablePPO`` samples; ``"all"``, uniformly over
            every command, a disallowed draw becoming "keep" (the command the
            env runs in its place; D3QN keeps the draw's acceleration), so
            the commands run while exploring are those of the unmasked agent.
            With two allowed commands, "allowed" draws the change in half the
            explored decisions, "all" in a third (docs/agents.md).
        mask_scope: with ``action_masking``, which of the env's masks apply:
            ``"road"`` (default), every command the road does not let run;
            ``"keep_only"``, only the decisions where the road lets nothing
            but "keep" run (a lane change under way, the acceleration lane
            before the merge zone), every command allowed in the others, so
            that a command ignored there (e.g. "right" on lane 0 before the
            diverge zone) trains toward the value of keeping the lane, as
            without masking.
    """

    learning_rate: float = 7.5e-4
    buffer_size: int = 200_000
    batch_size: int = 64
    gamma: float = 0.99
    tau: float = 0.01
    exploration_initial: float = 0.6
    exploration_final: float = 0.02
    exploration_steps: int = 140_000
    learning_starts: int = 1_000
    train_freq: int = 100
    gradient_steps: int = 50
    net_arch: tuple[int, ...] = (64,)
    max_grad_norm: float = 10.0
    td_loss: str = "mse"
    priority_exponent: float = 0.6
    priority_weight_initial: float = 0.4
    priority_after_exploration: bool = False
    n_steps: int = 1
    action_masking: bool = False
    masked_exploration: str = "allowed"
    mask_scope: str = "road"

    def draws_uniformly(self, step: int) -> bool:
        """Whether a prioritised buffer draws uniformly at ``step`` [ε steps]."""
        return self.priority_after_exploration and step < self.exploration_steps

    def __post_init__(self) -> None:
        _check_types(self)
        _check_positive(self, "batch_size", "train_freq", "n_steps")
        _check_positive(self, "buffer_size", "exploration_steps", "gradient_steps")
        _check_priorities(self)
        if self.td_loss not in TD_LOSSES:
            raise ValueError(
                f"DQNHyperparams.td_loss={self.td_loss!r}: allowed {sorted(TD_LOSSES)}"
            )
        for name, allowed, default in (
            ("masked_exploration", MASKED_EXPLORATIONS, "allowed"),
            ("mask_scope", MASK_SCOPES, "road"),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(
                    f"DQNHyperparams.{name}={value!r}: allowed {sorted(allowed)}"
                )
            if value != default and not self.action_masking:
                raise ValueError(
                    f"DQNHyperparams.{name}={value!r} needs action_masking=True "
                    "(without a mask every command is allowed)"
                )


@dataclass(frozen=True)
class DDPGHyperparams:
    """EN-GDPG (F dimension) settings.

    Attributes:
        actor_learning_rate: Adam learning rate of the actor (Table III: 2.5e-5).
        critic_learning_rate: Adam learning rate of the critic (Table III: 1e-4).
        buffer_size: replay snapshots kept (not in the paper): 1 000 000 holds
            every env step of a 1000-episode run (≈ 880 000).
        batch_size: transitions per gradient step (Table III: 64).
        gamma: discount per env step (Table III: 0.99).
        tau: soft update rate, applied after every gradient step as in
            Algorithm 1 (Table III: 0.005).
        noise_initial: σ_0 in normalised action units u ∈ [−1, 1], which map
            to [a_dec, 0, a_acc] piecewise linearly (Table III: 0.5).
        noise_final: σ_T (Table III: 0.05).
        noise_steps: T [env steps] (Table III: 700000).
        learning_starts: env steps before the first gradient step.
        train_freq: env steps between training calls (Table III: 200).
        gradient_steps: gradient steps (critic + actor) per training call.
        actor_net_arch: hidden widths of the actor head.
        critic_net_arch: hidden widths of the critic head (wider, §IV-C).
        critic_features_dim: width of the critic's extractor (the actor's is
            the extractor's ``features_dim``).
        priority_exponent: α of prioritised replay (not in the paper, which
            samples uniformly: α = 0, the default).
        priority_weight_initial: β_0 of the importance-sampling weights,
            raised linearly to 1 over ``noise_steps`` (used for α > 0).
        priority_after_exploration: with α > 0, draw uniformly until the σ
            schedule ends (``noise_steps``) and by priority from then on; the
            priorities are kept up to date from the first draw.
        bootstrap_at_trip_end: a trip that ends without a crash (the exit or
            a missed exit, outcomes of the L task) bootstraps the critic's
            target from the CAV's last state, r + γ Q'(g, μ'(g)), as a time
            limit does, instead of ending the return. F's per-step reward is
            positive while the CAV drives in its lane's speed range, so a
            return that ends at the exit pays F for delaying it; not in the
            paper, which does not say how F's returns end (False, the default:
            every final outcome is terminal).
    """

    actor_learning_rate: float = 2.5e-5
    critic_learning_rate: float = 1e-4
    buffer_size: int = 1_000_000
    batch_size: int = 64
    gamma: float = 0.99
    tau: float = 0.005
    noise_initial: float = 0.5
    noise_final: float = 0.05
    noise_steps: int = 700_000
    learning_starts: int = 5_000
    train_freq: int = 200
    gradient_steps: int = 50
    actor_net_arch: tuple[int, ...] = (64, 64)
    critic_net_arch: tuple[int, ...] = (256, 256)
    critic_features_dim: int = 128
    priority_exponent: float = 0.0
    priority_weight_initial: float = 0.4
    priority_after_exploration: bool = False
    bootstrap_at_trip_end: bool = False

    def draws_uniformly(self, step: int) -> bool:
        """Whether a prioritised buffer draws uniformly at ``step`` [env steps]."""
        return self.priority_after_exploration and step < self.noise_steps

    def __post_init__(self) -> None:
        _check_types(self)
        _check_positive(self, "batch_size", "train_freq")
        _check_positive(self, "buffer_size", "noise_steps", "gradient_steps")
        _check_priorities(self)


_SCALAR_TYPES: dict[str, type] = {
    "int": numbers.Integral,
    "float": numbers.Real,
    "bool": bool,
    "str": str,
}
"""The numbers module's classes accept NumPy scalars as well."""


def _check_types(obj: Any) -> None:
    """Raise ValueError on a field whose value has the wrong type.

    ``--set`` passes what is not a Python literal as a string, so a check
    catches ``follow.bootstrap_at_trip_end=true`` (a string, and truthy) where
    ``True`` was meant, and ``learning_rate=1e-3x``.
    """
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if field.type == "tuple[int, ...]":
            items = value if isinstance(value, (tuple, list)) else [None]
            valid = all(_is(v, numbers.Integral) for v in items)
        elif field.type in _SCALAR_TYPES:
            valid = _is(value, _SCALAR_TYPES[field.type], field.type == "bool")
        else:
            raise TypeError(
                f"{type(obj).__name__}.{field.name}: no type check for a field "
                f"annotated {field.type!r}; add it to _check_types"
            )
        if not valid:
            raise ValueError(
                f"{type(obj).__name__}.{field.name}={value!r}: expected {field.type}"
            )


def _is(value: Any, kind: type, bool_allowed: bool = False) -> bool:
    return isinstance(value, kind) and (bool_allowed or not isinstance(value, bool))


def _check_positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if value < 1:
            raise ValueError(f"{type(obj).__name__}.{name} must be >= 1, got {value}")


def _check_priorities(obj: DQNHyperparams | DDPGHyperparams) -> None:
    name = type(obj).__name__
    if obj.priority_exponent < 0:
        raise ValueError(
            f"{name}.priority_exponent must be >= 0, got {obj.priority_exponent}"
        )
    if not 0.0 <= obj.priority_weight_initial <= 1.0:
        raise ValueError(
            f"{name}.priority_weight_initial must be in [0, 1], "
            f"got {obj.priority_weight_initial}"
        )
    if obj.priority_after_exploration and obj.priority_exponent == 0:
        raise ValueError(
            f"{name}.priority_after_exploration needs priority_exponent > 0 "
            "(α = 0 draws uniformly throughout)"
        )
