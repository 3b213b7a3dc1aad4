"""Soft (Polyak) target-network update over fixed parameter lists.

Written here instead of calling SB3's ``polyak_update`` on every gradient
step: that function walks ``module.parameters()`` and dispatches two ops per
tensor from Python on each call, which for the learners' small networks costs
more than the arithmetic (``benchmarks/perf_learner.py`` times an update).
The lists are taken once, since a module's parameters are updated in place
(by the optimizer and by ``load_state_dict``) and never replaced, and the same
two ops run as multi-tensor (``torch._foreach_*``) calls, so the result is
bit-identical to ``polyak_update``.
"""

from __future__ import annotations

import torch
from torch import nn


class SoftTargetUpdate:
    """θ' ← (1 − τ)·θ' + τ·θ for every parameter θ' of a target network.

    Args:
        online: the network that learns.
        target: its target copy (same architecture).
        tau: step size τ ∈ [0, 1] of each update (1: a hard copy, 0: frozen).

    Raises:
        ValueError: on τ outside [0, 1] or networks of different shapes.
    """

    def __init__(self, online: nn.Module, target: nn.Module, tau: float) -> None:
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"tau must be in [0, 1], got {tau}")
        self.tau = tau
        self._online = list(online.parameters())
        self._target = list(target.parameters())
        shapes = [p.shape for p in self._online]
        if shapes != [p.shape for p in self._target]:
            raise ValueError("online and target networks differ in their parameters")

    @torch.no_grad()
    def __call__(self) -> None:
        """Move the target's parameters toward the online ones by τ."""
        torch._foreach_mul_(self._target, 1.0 - self.tau)
        torch._foreach_add_(self._target, self._online, alpha=self.tau)
