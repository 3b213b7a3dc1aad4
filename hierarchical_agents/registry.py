"""The six algorithms of Table II by name (docs/agents.md)."""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from hierarchical_agents.adapter import env_graph_mode, make_env
from hierarchical_agents.base import CAVAlgorithm, saved_class_name
from hierarchical_agents.d3qn import D3QN
from hierarchical_agents.extractors import (
    GCNExtractor,
    MGATExtractor,
    MLMGATExtractor,
    MLPExtractor,
)
from hierarchical_agents.hyperparams import from_mapping
from hierarchical_agents.pah import PAH


@dataclass(frozen=True)
class AlgorithmSpec:
    """One row of Table II.

    Attributes:
        algorithm_class: ``PAH`` or ``D3QN``.
        extractor: features extractor class (Table II's "network").
        graph: env ``graph`` mode it trains on. Table II's "none" (D3QN,
            PAH-DNN) ignores the adjacency; it reads the multilevel node
            features.
    """

    algorithm_class: type[CAVAlgorithm]
    extractor: type[BaseFeaturesExtractor]
    graph: str


ALGORITHMS: dict[str, AlgorithmSpec] = {
    "D3QN": AlgorithmSpec(D3QN, MLPExtractor, "multilevel"),
    "PAH-DNN": AlgorithmSpec(PAH, MLPExtractor, "multilevel"),
    "PAH-GCN": AlgorithmSpec(PAH, GCNExtractor, "basic"),
    "PAH-GAT": AlgorithmSpec(PAH, MGATExtractor, "basic"),
    "PAH-MLGCN": AlgorithmSpec(PAH, GCNExtractor, "multilevel"),
    "PAH-MLGAT": AlgorithmSpec(PAH, MLMGATExtractor, "multilevel"),
}


EXTRACTORS: dict[str, type[BaseFeaturesExtractor]] = {
    cls.__name__: cls
    for cls in (MLPExtractor, GCNExtractor, MGATExtractor, MLMGATExtractor)
}
"""The extractors a PAH row may be given by name, for ablations such as
``--set PAH-MLGAT:features_extractor_class=MGATExtractor`` (MGAT's attention on
the multilevel graph); a name is what a cell's ``settings.json`` records."""


def extractor_class(
    value: str | type[BaseFeaturesExtractor],
) -> type[BaseFeaturesExtractor]:
    """The extractor class ``value`` names (a class is returned as it is).

    Raises:
        ValueError: for a name not in ``EXTRACTORS`` (the message lists them).
    """
    if not isinstance(value, str):
        return value
    try:
        return EXTRACTORS[value]
    except KeyError:
        raise ValueError(
            f"unknown features_extractor_class {value!r}; valid names: "
            f"{list(EXTRACTORS)}"
        ) from None


def algorithm_spec(name: str) -> AlgorithmSpec:
    """Table II row of ``name``.

    Raises:
        ValueError: for an unknown name (the message lists the valid ones).
    """
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(
            f"unknown algorithm {name!r}; valid names: {list(ALGORITHMS)}"
        ) from None


def algorithm_env_config(name: str) -> dict[str, Any]:
    """The env config entries that algorithm ``name`` needs (``{"graph": ...}``)."""
    return {"graph": algorithm_spec(name).graph}


def constructor_arguments(algorithm_class: type[CAVAlgorithm]) -> set[str]:
    """The keyword arguments ``algorithm_class`` takes (besides ``env``)."""
    names = set()
    for cls in algorithm_class.__mro__:
        if "__init__" in vars(cls) and cls is not object:
            for param in inspect.signature(cls.__init__).parameters.values():
                if param.kind in (param.POSITIONAL_OR_KEYWORD, param.KEYWORD_ONLY):
                    names.add(param.name)
    return names - {"self", "env"}


def resolved_overrides(name: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``overrides`` of algorithm ``name`` with its hyperparameters filled in.

    Each hyperparameter group of the algorithm's class (``HYPERPARAMS``: PAH's
    ``lane`` and ``follow``, D3QN's ``dqn``) becomes the complete dict of its
    dataclass, defaults included, so that a record of it changes when a
    default does; the other constructor arguments stay as given.

    Raises:
        ValueError: for an unknown name, an argument the algorithm's class does
            not take (e.g. ``lane`` for D3QN), an unknown hyperparameter key
            or an unknown extractor name.
    """
    algorithm_class = algorithm_spec(name).algorithm_class
    unknown = sorted(set(overrides) - constructor_arguments(algorithm_class))
    if unknown:
        raise ValueError(
            f"{name} ({algorithm_class.__name__}) takes no argument {unknown}; "
            f"its hyperparameter groups: {sorted(algorithm_class.HYPERPARAMS)}"
        )
    if "features_extractor_class" in overrides:
        extractor_class(overrides["features_extractor_class"])
    groups = algorithm_class.HYPERPARAMS
    resolved = dict(overrides)
    for group, params_class in groups.items():
        params = from_mapping(params_class, overrides.get(group))
        resolved[group] = dataclasses.asdict(params)
    return resolved


def make_algorithm(
    name: str,
    env: gym.Env | None = None,
    seed: int | None = None,
    env_config: dict[str, Any] | None = None,
    **overrides: Any,
) -> CAVAlgorithm:
    """Build algorithm ``name`` with Table III defaults.

    Args:
        name: one of ``ALGORITHMS``.
        env: the centralised env; None builds ``MixedAutonomyRamp-v0`` with
            ``env_config`` plus ``algorithm_env_config(name)``.
        seed: seed of the algorithm (and its env resets).
        env_config: extra env config, used only when ``env`` is None.
        **overrides: constructor arguments, e.g. ``lane={"learning_rate": 1e-3}``,
            ``follow={...}`` (PAH), ``dqn={...}`` (D3QN), ``verbose=1``;
            ``features_extractor_class`` (PAH) may be a name of ``EXTRACTORS``.

    Raises:
        ValueError: for an unknown name or extractor name, or an env whose
            graph mode differs from the one the algorithm needs.
    """
    spec = algorithm_spec(name)
    if env is None:
        env = make_env({**(env_config or {}), **algorithm_env_config(name)})
    else:
        mode = env_graph_mode(env)
        if mode is not None and mode != spec.graph:
            raise ValueError(
                f"{name} needs an env with graph={spec.graph!r}, got {mode!r}; "
                f"build it with config=algorithm_env_config({name!r})"
            )
    if spec.algorithm_class is PAH:
        overrides["features_extractor_class"] = extractor_class(
            overrides.get("features_extractor_class", spec.extractor)
        )
    return spec.algorithm_class(env, seed=seed, **overrides)


def load_algorithm(
    path: str, env: gym.Env | None = None, **kwargs: Any
) -> CAVAlgorithm:
    """Load a model saved by any algorithm here, whichever class it is.

    Args:
        path: zip written by ``save``.
        env: env to attach.
        **kwargs: passed to the class's ``load``.
    """
    class_name = saved_class_name(path)
    classes = {cls.__name__: cls for cls in (PAH, D3QN)}
    if class_name not in classes:
        raise ValueError(f"{path} holds an unknown class {class_name!r}")
    return classes[class_name].load(path, env=env, **kwargs)
