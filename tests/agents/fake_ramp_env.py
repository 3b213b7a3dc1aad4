"""A tiny env with MixedAutonomyRamp-v0's observation, action and info contract.

Slot 0 is on the road the whole episode (time-limit truncation, outcome
"timeout"); slot 1 appears at step 3 and exits at step 20 (``leave`` and
``end_outcome`` set when and how each slot's trip ends). Each CAV's node
carries the answer to its own task, so a learner that reads the action from the
right node can solve it:

- L: feature 2 of ``nodes_L`` is the CAV's target command (lane index − 1);
  every step pays 1 while the last lane command read equals the target, summed
  over the Δ steps of a decision and returned by the step that closes the window
  (the last before the next decision, or the final one).

As in ``mixed_autonomy_env``, ``info["lane_decision"]`` returned with an
observation flags the slots whose lane command the *next* step reads.
- F: feature 0 of ``nodes_F`` (and of ``nodes_L``) is a fresh target u in
  [-1, 1]; the step pays
  −(a_norm − u)², a_norm the acceleration normalised to [-1, 1].
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

A_DEC, A_ACC = -5.0, 3.0


class FakeRampEnv(gym.Env):
    """Synthetic centralised env (see the module docstring)."""

    def __init__(
        self,
        n_nodes: int = 10,
        n_cavs: int = 2,
        graph: str = "multilevel",
        episode_steps: int = 30,
        interval: int = 5,
    ) -> None:
        self.n, self.m = n_nodes, n_cavs
        self.episode_steps, self.interval = episode_steps, interval
        self.config = {"graph": graph, "lane_decision_interval": interval}
        f_l, f_f = (10, 7) if graph == "multilevel" else (8, 8)
        self.lane_column = f_f - 1 if graph == "multilevel" else None
        box = lambda *shape: spaces.Box(-1.0, 1.0, shape, np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            nodes_L=box(n_nodes, f_l),
            adj_L=spaces.Box(0.0, 1.0, (n_nodes, n_nodes), np.float32),
            nodes_F=box(n_nodes, f_f),
            adj_F=spaces.Box(0.0, 1.0, (n_nodes, n_nodes), np.float32),
            node_mask=spaces.Box(0, 1, (n_nodes,), np.int8),
            cav_mask=spaces.Box(0, 1, (n_cavs,), np.int8),
        )
        self.action_space = spaces.Dict(
            lane=spaces.MultiDiscrete([3] * n_cavs),
            accel=spaces.Box(A_DEC, A_ACC, (n_cavs,), np.float32),
        )
        self.spawn = np.array([0, 3] + [5] * (n_cavs - 2))[:n_cavs]
        self.leave = np.array([episode_steps + 1, 20] + [25] * (n_cavs - 2))[:n_cavs]
        self.end_outcome = np.array(["exited"] * n_cavs, dtype=object)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        self.target = self.np_random.integers(0, 3, self.m)
        self.command = np.ones(self.m, dtype=np.int64)
        self.acc_l = np.zeros(self.m)
        self.outcome = np.array([""] * self.m, dtype=object)
        self._draw_graph()
        return self._obs(), {"lane_decision": self.decision_due()}

    def present(self) -> np.ndarray:
        return (self.spawn <= self.t) & (self.t < self.leave)

    def decision_due(self) -> np.ndarray:
        return self.present() & ((self.t - self.spawn) % self.interval == 0)

    def _draw_graph(self) -> None:
        rng, n, m = self.np_random, self.n, self.m
        self.n_hv = int(rng.integers(2, n - m + 1))
        self.hv_feat = rng.uniform(-1, 1, (n, 10)).astype(np.float32)
        self.u = rng.uniform(-1, 1, m).astype(np.float32)
        self.weights = rng.uniform(0.2, 1.0, (m, n)).astype(np.float32)
        self.weights *= rng.random((m, n)) < 0.6

    def _obs(self) -> dict[str, np.ndarray]:
        n, m = self.n, self.m
        present = self.present()
        node_mask = np.zeros(n, np.int8)
        node_mask[:m] = present
        node_mask[m : m + self.n_hv] = 1
        f_l = self.observation_space["nodes_L"].shape[1]
        f_f = self.observation_space["nodes_F"].shape[1]
        nodes_l = self.hv_feat[:, :f_l].copy()
        nodes_f = self.hv_feat[:, :f_f].copy()
        nodes_l[:m, 2] = self.target - 1.0
        nodes_f[:m, 0] = self.u
        nodes_l[:m, 0] = self.u  # as in the real env, L's features include F's
        if self.lane_column is not None:
            nodes_f[:m, self.lane_column] = self.command - 1.0
        adj = np.zeros((n, n), np.float32)
        adj[:m] = self.weights
        np.fill_diagonal(adj, 1.0)
        keep = node_mask.astype(np.float32)
        adj *= keep[:, None] * keep[None, :]
        nodes_l *= keep[:, None]
        nodes_f *= keep[:, None]
        return {
            "nodes_L": nodes_l,
            "adj_L": adj,
            "nodes_F": nodes_f,
            "adj_F": adj.copy(),
            "node_mask": node_mask,
            "cav_mask": present.astype(np.int8),
        }

    def step(
        self, action: dict[str, np.ndarray]
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        lane = np.asarray(action["lane"], dtype=np.int64)
        accel = np.asarray(action["accel"], dtype=np.float64)
        if lane.shape != (self.m,) or not np.isin(lane, (0, 1, 2)).all():
            raise ValueError(f"bad lane action {lane}")
        if not np.isfinite(accel).all():
            raise ValueError("accel must be finite")
        present = self.present()
        decide = self.decision_due()
        self.command = np.where(decide, lane, self.command)
        self.acc_l += present * (self.command == self.target)
        a_norm = 2.0 * (np.clip(accel, A_DEC, A_ACC) - A_DEC) / (A_ACC - A_DEC) - 1.0
        reward_f = np.where(present, -((a_norm - self.u) ** 2), 0.0)
        self.t += 1
        ends = present & ~self.present()
        truncated = self.t >= self.episode_steps
        closes = present & (ends | self.decision_due() | truncated)
        reward_l = np.where(closes, self.acc_l, 0.0)
        self.acc_l[closes] = 0.0
        self.outcome[ends] = self.end_outcome[ends]
        if truncated:
            self.outcome[present & ~ends] = "timeout"
        terminated = bool((self.t >= self.leave).all())
        self._draw_graph()
        info = {
            "reward_L": reward_l.astype(np.float32),
            "reward_F": reward_f.astype(np.float32),
            "lane_decision": self.decision_due(),
            "lane_command_ignored": present & ~decide,
            "outcome": self.outcome.copy(),
        }
        if terminated or truncated:
            info["metrics"] = {"success_rate": float(np.mean(self.outcome == "exited"))}
        total = float(reward_l.sum() + reward_f.sum())
        return self._obs(), total, terminated, bool(truncated), info
