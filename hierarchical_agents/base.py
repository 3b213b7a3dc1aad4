"""SB3-style shell shared by the PAH learners and the flat D3QN.

It owns what every algorithm needs and nothing algorithm-specific: the env
loop with episode bookkeeping, SB3's logger and callbacks, the progress bar,
``predict``, ``save``/``load`` (a zip with the constructor parameters and the
state dicts, rebuilt through the constructor as SB3 does) and the replay-buffer
checkpoint that SB3's ``CheckpointCallback`` calls.
"""

from __future__ import annotations

import gzip
import io
import os
import pickle
import time
import zipfile
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.utils import get_device
from torch import Tensor

from hierarchical_agents.adapter import (
    CAV_MASK,
    INFO_METRICS,
    NODE_MASK,
    accel_bounds,
    adj_key,
    check_observation_space,
    env_lane_decision_interval,
    graph_sizes,
    nodes_key,
    slot_rewards,
)
from hierarchical_agents.callbacks import make_callback

_Self = TypeVar("_Self", bound="CAVAlgorithm")
_FORMAT_VERSION = 1


class CAVAlgorithm(ABC):
    """Base class: one centralised controller for all CAV slots of the env.

    Args:
        env: the centralised gymnasium env (or None to build from spaces, e.g.
            to ``predict`` after ``load``).
        seed: seed of torch, the exploration RNG and the env resets (episode k
            is reset with ``seed + k``); None leaves them unseeded.
        device: torch device (``"auto"`` picks CUDA when present).
        verbose: 0 silent, 1 logs to stdout at each ``log_interval`` episode.
        tensorboard_log: folder for SB3's csv and tensorboard logs, or None.
        lane_decision_interval: Δ [env steps]; None reads it from the env (5).
        observation_space: used when ``env`` is None.
        action_space: used when ``env`` is None.
    """

    #: The constructor's hyperparameter groups: argument name -> dataclass
    #: (e.g. PAH's ``lane``); each argument takes the dataclass or a mapping of
    #: some of its fields, the rest at their defaults.
    HYPERPARAMS: ClassVar[dict[str, type]] = {}

    def __init__(
        self,
        env: gym.Env | None,
        seed: int | None = None,
        device: torch.device | str = "cpu",
        verbose: int = 0,
        tensorboard_log: str | None = None,
        lane_decision_interval: int | None = None,
        observation_space: spaces.Dict | None = None,
        action_space: spaces.Dict | None = None,
    ) -> None:
        if env is None and (observation_space is None or action_space is None):
            raise ValueError("give an env, or both observation_space and action_space")
        obs_space = observation_space if env is None else env.observation_space
        self.observation_space = check_observation_space(obs_space)
        self.action_space = action_space if env is None else env.action_space
        if "lane" not in self.action_space.spaces or "accel" not in (
            self.action_space.spaces
        ):
            raise ValueError(f"expected Dict(lane, accel) actions, got {action_space}")
        self.env = env
        self.n_nodes, self.n_cavs = graph_sizes(self.observation_space)
        self.a_dec, self.a_acc = accel_bounds(self.action_space)
        self.lane_decision_interval = (
            lane_decision_interval or env_lane_decision_interval(env)
        )
        self.seed = seed
        self.device = resolve_device(device)
        self.verbose = verbose
        self.tensorboard_log = tensorboard_log
        self._params: dict[str, Any] = {
            "seed": seed,
            "verbose": verbose,
            "tensorboard_log": tensorboard_log,
            "lane_decision_interval": self.lane_decision_interval,
        }
        self.num_timesteps = 0
        self.num_episodes = 0
        self.rng = np.random.default_rng(seed)
        if seed is not None:
            torch.manual_seed(seed)
        self.ep_info_buffer: deque[dict[str, float]] = deque(maxlen=100)
        self._logger: Logger | None = None
        self._last_obs: dict[str, np.ndarray] | None = None
        self._losses: dict[str, list[float]] = {}
        self._ep_reward_l = 0.0
        self._ep_reward_f = 0.0
        self._ep_len = 0

    # ------------------------------------------------------------------ hooks
    @abstractmethod
    def _start_episode(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        """Reset per-episode learner state after ``env.reset`` (its return)."""

    @abstractmethod
    def _collect_step(
        self, obs: dict[str, np.ndarray]
    ) -> tuple[dict[str, np.ndarray], bool, bool, dict[str, Any]]:
        """Act on ``obs`` with exploration, step the env, store transitions."""

    @abstractmethod
    def _end_episode(self, final_obs: dict[str, np.ndarray]) -> None:
        """Store the episode's final observation and close open transitions."""

    @abstractmethod
    def _train(self) -> None:
        """Run the gradient and target updates due at ``num_timesteps``."""

    @abstractmethod
    def _exploration(self) -> dict[str, float]:
        """Current exploration values, by logger key."""

    @abstractmethod
    def _act(
        self,
        obs: dict[str, np.ndarray],
        state: Any,
        deterministic: bool,
        lane_decision: np.ndarray | None,
        action_masks: np.ndarray | None,
    ) -> tuple[dict[str, np.ndarray], Any]:
        """Action for one observation (see ``predict``)."""

    @abstractmethod
    def _state_dicts(self) -> dict[str, Any]:
        """Networks and optimizers, for ``save``."""

    @abstractmethod
    def _load_state_dicts(self, state: dict[str, Any]) -> None:
        """Restore ``_state_dicts``."""

    @abstractmethod
    def _replay_buffers(self) -> dict[str, Any]:
        """Replay buffers by name, for ``save_replay_buffer``."""

    @abstractmethod
    def _set_replay_buffers(self, buffers: dict[str, Any]) -> None:
        """Restore ``_replay_buffers``."""

    # ---------------------------------------------------------------- helpers
    def obs_tensor(
        self, obs: Mapping[str, np.ndarray], dimension: str
    ) -> dict[str, Tensor]:
        """One observation's keys of ``dimension`` as a batch of one.

        Only the CAV rows of the adjacency are kept (what the extractors read).
        """
        return {
            nodes_key(dimension): self._tensor(obs[nodes_key(dimension)]),
            adj_key(dimension): self._tensor(obs[adj_key(dimension)][: self.n_cavs]),
            NODE_MASK: self._tensor(obs[NODE_MASK]),
        }

    def _tensor(self, array: np.ndarray) -> Tensor:
        return torch.as_tensor(np.asarray(array, dtype=np.float32)).to(self.device)[
            None
        ]

    def accel_from_normalised(self, u: np.ndarray) -> np.ndarray:
        """Map [-1, 0, 1] piecewise linearly to (a_dec, 0, a_acc) [m/s²].

        Zero maps to zero (not to the middle of the asymmetric range, -1 m/s²
        by default), so an untrained actor keeps its speed instead of braking
        to a standstill; the map stays monotone and continuous.
        """
        u = np.asarray(u)
        scaled = np.where(u < 0.0, -u * self.a_dec, u * self.a_acc)
        return scaled.astype(np.float32)

    def _record_loss(self, name: str, value: float) -> None:
        self._losses.setdefault(name, []).append(value)

    # -------------------------------------------------------------- SB3 API
    @property
    def logger(self) -> Logger:
        """SB3 logger (stdout / csv / tensorboard, set up on ``learn``)."""
        if self._logger is None:
            self._logger = self._default_logger("run")
        return self._logger

    def set_logger(self, logger: Logger) -> None:
        """Use ``logger`` (e.g. from ``stable_baselines3.common.logger.configure``)."""
        self._logger = logger

    def get_env(self) -> gym.Env | None:
        """The training env."""
        return self.env

    def set_env(self, env: gym.Env) -> None:
        """Train on ``env`` from now on (its spaces must match)."""
        check_observation_space(env.observation_space)
        for key, space in self.observation_space.spaces.items():
            if env.observation_space[key].shape != space.shape:
                raise ValueError(f"env's {key} shape differs from the model's")
        self.env = env
        self._last_obs = None

    def get_vec_normalize_env(self) -> None:
        """No observation normalisation wrapper (for SB3's CheckpointCallback)."""
        return None

    @property
    def replay_buffer(self) -> dict[str, Any]:
        """The replay buffers (SB3's CheckpointCallback checks this exists)."""
        return self._replay_buffers()

    def _default_logger(self, tb_log_name: str) -> Logger:
        formats = ["stdout"] if self.verbose >= 1 else []
        if self.tensorboard_log is None:
            return configure(None, formats) if formats else Logger(None, [])
        run = 1
        while os.path.exists(
            os.path.join(self.tensorboard_log, f"{tb_log_name}_{run}")
        ):
            run += 1
        folder = os.path.join(self.tensorboard_log, f"{tb_log_name}_{run}")
        return configure(folder, [*formats, "csv", "tensorboard"])

    def learn(
        self: _Self,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 1,
        progress_bar: bool = True,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
    ) -> _Self:
        """Train for ``total_timesteps`` env steps (Algorithm 1's loop).

        Args:
            total_timesteps: env steps to run in this call.
            callback: an SB3 callback, a list of them, or an old-style function.
            log_interval: dump the logger every this many episodes.
            progress_bar: show a tqdm progress bar.
            reset_num_timesteps: restart the step counter (and schedules) at 0;
                False continues, e.g. after loading a checkpoint.
            tb_log_name: run name under ``tensorboard_log``.

        Returns:
            self.
        """
        if self.env is None:
            raise ValueError("no env to learn on: pass one to the constructor or load")
        if total_timesteps < 1:
            raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps}")
        if reset_num_timesteps:
            self.num_timesteps = 0
            self.num_episodes = 0
            self._last_obs = None
        if self._logger is None:
            self._logger = self._default_logger(tb_log_name)
        callback = make_callback(callback, total_timesteps if progress_bar else None)
        callback.init_callback(self)  # type: ignore[arg-type]
        if self._last_obs is None:
            self._reset_env()
        end = self.num_timesteps + total_timesteps
        start_time, start_steps = time.time(), self.num_timesteps
        episode_summary: dict[str, float] = {}
        callback.on_training_start(locals(), globals())
        callback.on_rollout_start()
        while self.num_timesteps < end:
            next_obs, terminated, truncated, info = self._collect_step(self._last_obs)
            self.num_timesteps += 1
            self._track_episode(info)
            self._train()
            if terminated or truncated:
                self._end_episode(next_obs)
                episode_summary = self._finish_episode(info)
                if log_interval > 0 and self.num_episodes % log_interval == 0:
                    fps = (self.num_timesteps - start_steps) / max(
                        time.time() - start_time, 1e-9
                    )
                    self._dump_logs(fps)
                self._reset_env()
            else:
                self._last_obs = next_obs
            callback.update_locals(locals())
            if not callback.on_step():
                break
        callback.on_rollout_end()
        callback.on_training_end()
        return self

    def _reset_env(self) -> None:
        assert self.env is not None
        seed = None if self.seed is None else self.seed + self.num_episodes
        self._last_obs, info = self.env.reset(seed=seed)
        self._ep_reward_l = self._ep_reward_f = 0.0
        self._ep_len = 0
        self._start_episode(self._last_obs, info)

    def _track_episode(self, info: Mapping[str, Any]) -> None:
        r_l, r_f = slot_rewards(info, self.n_cavs)
        self._ep_reward_l += float(r_l.sum())
        self._ep_reward_f += float(r_f.sum())
        self._ep_len += 1

    def _finish_episode(self, info: Mapping[str, Any]) -> dict[str, float]:
        self.num_episodes += 1
        summary = {
            "ep_reward_L": self._ep_reward_l,
            "ep_reward_F": self._ep_reward_f,
            "ep_len": float(self._ep_len),
        }
        for key, value in dict(info.get(INFO_METRICS, {})).items():
            if np.isscalar(value) and not isinstance(value, str):
                summary[f"episode/{key}"] = float(value)
        self.ep_info_buffer.append(summary)
        return summary

    def _dump_logs(self, fps: float) -> None:
        log = self.logger
        last = self.ep_info_buffer[-1]
        for key, value in last.items():
            log.record(key if "/" in key else f"rollout/{key}", value)
        for key in ("ep_reward_L", "ep_reward_F", "episode/success_rate"):
            values = [ep[key] for ep in self.ep_info_buffer if key in ep]
            if values:
                name = key.split("/")[-1]
                log.record(f"rollout/{name}_mean100", float(np.mean(values)))
        for key, value in self._exploration().items():
            log.record(f"rollout/{key}", value)
        for key, values in self._losses.items():
            log.record(f"train/{key}", float(np.mean(values)))
        self._losses.clear()
        log.record("time/episodes", self.num_episodes)
        log.record("time/fps", int(fps))
        log.record("time/total_timesteps", self.num_timesteps)
        log.dump(step=self.num_timesteps)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: bool | np.ndarray | None = None,
        deterministic: bool = True,
        lane_decision: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
    ) -> tuple[dict[str, np.ndarray], Any]:
        """Actions for one (unbatched) observation, SB3's signature.

        Args:
            observation: the env's Dict observation.
            state: what the previous call returned within this episode (PAH
                keeps its lane-decision clock in it), or None at the start.
            episode_start: True on an episode's first observation.
            deterministic: greedy actions (no ε, no noise).
            lane_decision: ``info["lane_decision"]`` returned with
                ``observation`` (which slots' lane command the env reads next);
                None lets PAH predict it from its clock.
            action_masks: ``info["lane_action_mask"]`` returned with
                ``observation`` ([M, 3] bool; sb3-contrib's argument name):
                needed by a model trained with ``action_masking``, unused
                otherwise.

        Returns:
            ``({"lane": [M] int64, "accel": [M] float32 m/s²}, state)``.

        Raises:
            ValueError: for a model trained with ``action_masking`` called
                without ``action_masks`` (the flat D3QN: or without
                ``lane_decision``).
        """
        if episode_start is not None and bool(np.any(episode_start)):
            state = None
        with torch.inference_mode():
            return self._act(
                observation, state, deterministic, lane_decision, action_masks
            )

    # -------------------------------------------------------------- save/load
    def save(self, path: str | Path) -> None:
        """Write a zip with the constructor parameters and all state dicts.

        As in SB3, ``.zip`` is appended only to a path without a suffix.
        """
        path = Path(path)
        if not path.suffix:
            path = path.with_suffix(".zip")
        path.parent.mkdir(parents=True, exist_ok=True)
        data = {
            "format_version": _FORMAT_VERSION,
            "class": type(self).__name__,
            "params": self._params,
            "observation_space": self.observation_space,
            "action_space": self.action_space,
            "num_timesteps": self.num_timesteps,
            "num_episodes": self.num_episodes,
            "rng_state": self.rng.bit_generator.state,
        }
        with zipfile.ZipFile(path, "w") as archive:
            for name, obj in (("data.pt", data), ("policy.pth", self._state_dicts())):
                buffer = io.BytesIO()
                torch.save(obj, buffer)
                archive.writestr(name, buffer.getvalue())

    @classmethod
    def load(
        cls: type[_Self],
        path: str | Path,
        env: gym.Env | None = None,
        device: torch.device | str = "cpu",
        **kwargs: Any,
    ) -> _Self:
        """Rebuild a saved model through its constructor and restore its state.

        Args:
            path: the zip written by ``save`` (``.zip`` may be left out).
            env: env to continue training or evaluating on (spaces must match).
            device: torch device of the loaded networks, whichever device
                saved them (a model trained on CUDA loads on a CPU-only machine).
            **kwargs: constructor parameters to override (e.g. ``verbose``).

        Raises:
            ValueError: if the file holds another algorithm class.
        """
        path = Path(path)
        if not path.suffix and not path.exists():
            path = path.with_suffix(".zip")
        with zipfile.ZipFile(path) as archive:
            data = _torch_load(archive.read("data.pt"))
            # Tensors come to the CPU; load_state_dict copies them to the device.
            state = _torch_load(archive.read("policy.pth"))
        if data["class"] != cls.__name__:
            raise ValueError(f"{path} holds a {data['class']}, not a {cls.__name__}")
        params = {**data["params"], **kwargs}
        model = cls(
            env=env,
            device=device,
            observation_space=data["observation_space"],
            action_space=data["action_space"],
            **params,
        )
        if env is not None:
            model.set_env(env)
        model._load_state_dicts(state)
        model.num_timesteps = data["num_timesteps"]
        model.num_episodes = data["num_episodes"]
        model.rng.bit_generator.state = data["rng_state"]
        return model

    def save_replay_buffer(self, path: str | Path) -> None:
        """Pickle the replay buffers, gzip-compressed (to resume training).

        Only the filled part of each buffer is written
        (``GraphReplayBuffer.__getstate__``); padding rows and the mostly-zero
        adjacency compress well, so a fast compression level pays.
        """
        with gzip.open(path, "wb", compresslevel=1) as f:
            pickle.dump(self._replay_buffers(), f, protocol=pickle.HIGHEST_PROTOCOL)

    def load_replay_buffer(self, path: str | Path) -> None:
        """Restore buffers written by ``save_replay_buffer``.

        Reads the gzip files of this version and the plain pickles of 0.2.
        The buffers sample onto this model's device, whichever device the
        model that saved them had.

        Raises:
            ValueError: if the saved buffers are not the ones this model's
                settings build (other names, kind, capacity, priority
                exponent or shapes): training would go on with replay the
                settings do not describe.
        """
        with open(path, "rb") as f:
            compressed = f.read(2) == b"\x1f\x8b"  # gzip's magic number
        with (gzip.open if compressed else open)(path, "rb") as f:
            buffers = pickle.load(f)
        self.set_replay_buffers(buffers, source=str(path))

    def set_replay_buffers(self, buffers: dict[str, Any], source: str) -> None:
        """Replace the replay buffers by saved ones (see ``load_replay_buffer``).

        Args:
            buffers: Buffers by name, as ``replay_buffer`` returns them.
            source: Where they were read, for the error message.

        Raises:
            ValueError: if they are not the buffers this model's settings build.
        """
        current = self._replay_buffers()
        if set(buffers) != set(current):
            raise ValueError(
                f"{source} holds replay buffers {sorted(buffers)}, this "
                f"{type(self).__name__} has {sorted(current)}"
            )
        for name, buffer in buffers.items():
            saved, wanted = buffer.layout(), current[name].layout()
            if saved != wanted:
                raise ValueError(
                    f"{source}: the saved {name!r} replay buffer is {saved}, this "
                    f"model's settings build {wanted}; load it into a model "
                    "with the settings that saved it"
                )
        for buffer in buffers.values():
            buffer.device = self.device
        self._set_replay_buffers(buffers)


def saved_class_name(path: str | Path) -> str:
    """Name of the algorithm class a ``save`` zip holds."""
    with zipfile.ZipFile(path) as archive:
        return _torch_load(archive.read("data.pt"))["class"]


def _torch_load(raw: bytes) -> Any:
    # Our own archive: it holds gymnasium spaces and tuples, not only tensors.
    return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=False)


def resolve_device(device: torch.device | str) -> torch.device:
    """The torch device ``device`` names; ``"auto"`` is CUDA when present.

    Unlike SB3's ``get_device``, an explicit CUDA device on a machine without
    one is an error, not a silent fallback to the CPU.

    Raises:
        ValueError: if ``device`` names CUDA and no CUDA device is available.
    """
    if device == "auto":
        return get_device("auto")
    resolved = torch.device(device)
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"device={str(device)!r}, but torch sees no CUDA device here; "
            "use 'cpu', or 'auto' to take CUDA only when present"
        )
    return resolved


def cav_mask(obs: Mapping[str, np.ndarray]) -> np.ndarray:
    """[M] bool presence of the CAV slots in an observation."""
    return np.asarray(obs[CAV_MASK], dtype=bool)


def shared_extractor_kwargs(kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """A copy of the extractor kwargs every network shares (each sets ``dimension``).

    Raises:
        ValueError: if ``kwargs`` sets ``dimension``.
    """
    shared = dict(kwargs or {})
    if "dimension" in shared:
        raise ValueError("features_extractor_kwargs must not set 'dimension'")
    return shared
