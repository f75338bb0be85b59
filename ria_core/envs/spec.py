"""``FamilySpec``, the description of one dynamics family, and the registry that holds them."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

SPLITS: tuple[str, ...] = ("train", "test")
"""The two parameter splits every family provides."""

RewardFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
"""``reward_fn(obs [..., ds], act [..., da], next_obs [..., ds]) -> rew [...]``."""

EnvFactory = Callable[[dict[str, float]], gym.Env]
"""Builds a gymnasium env whose dynamics follow one parameter setting."""

ParamSetter = Callable[[gym.Env, dict[str, float]], None]
"""Changes, in place, the parameters of an env built by the factory (before its next reset)."""


def check_split(split: str) -> str:
    """Return ``split`` if it is one of ``SPLITS``; ``ValueError`` naming the allowed ones."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; allowed: {', '.join(map(repr, SPLITS))}")
    return split


@dataclass(frozen=True, eq=False)  # eq=False: hashable by identity (fields hold lists)
class FamilySpec:
    """One dynamics family: an environment whose physical parameters vary between episodes."""

    name: str
    """Registry key, e.g. ``"pendulum"``."""

    param_names: tuple[str, ...]
    """The varied parameters, e.g. ``("mass", "length")``; every setting has exactly these keys."""

    train_settings: Sequence[Mapping[str, float]]
    """Settings of the train split (for the built-in families: the cross product of the lists)."""

    test_settings: Sequence[Mapping[str, float]]
    """Settings of the test split (out of distribution with respect to the train split)."""

    episode_length: int
    """Steps per episode; the env truncates there and never terminates early (built-ins)."""

    obs_dim: int
    """Size ``ds`` of the observation vector."""

    act_dim: int
    """Size ``da`` of the action vector."""

    reward_fn: RewardFn
    """Batched torch reward, exactly the env's: ``(obs [..., ds], act [..., da],
    next_obs [..., ds]) -> [...]``, computed in the dtype of its inputs."""

    env_factory: EnvFactory
    """Builds a gymnasium env for one setting (``dict`` of ``param_names`` to values)."""

    set_params: ParamSetter | None = None
    """Optional fast path: re-parameterise an env from ``env_factory`` in place. Without it,
    ``make`` rebuilds the env whenever the episode's setting changes."""

    validate_params: Callable[[Mapping[str, float]], None] | None = None
    """Optional family-specific check of one setting; raises ``ValueError`` with a clear message.
    Key names and finiteness are checked by :meth:`validate` for every family."""

    test_groups: list[list[int]] = field(default_factory=list)
    """Which test settings form each group (indices into ``settings("test")``); empty means one
    group holding every test setting."""

    description: str = ""
    """One line for humans: what varies and how."""

    def __post_init__(self) -> None:
        # Normalise containers so the spec does not alias the caller's lists.
        object.__setattr__(self, "param_names", tuple(self.param_names))
        object.__setattr__(self, "train_settings", tuple(dict(s) for s in self.train_settings))
        object.__setattr__(self, "test_settings", tuple(dict(s) for s in self.test_settings))
        groups = self.test_groups or [list(range(len(self.test_settings)))]
        object.__setattr__(self, "test_groups", [list(map(int, g)) for g in groups])
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"family name must be a non-empty string, got {self.name!r}")
        for split in SPLITS:
            settings = self.settings(split)
            if not settings:
                raise ValueError(f"family {self.name!r}: the {split} split has no settings")
            for setting in settings:
                self.validate(setting)
        n_test = len(self.test_settings)
        for group in self.test_groups:
            bad = [i for i in group if not 0 <= i < n_test]
            if bad:
                raise ValueError(
                    f"family {self.name!r}: test_groups index {bad[0]} is outside 0..{n_test - 1}"
                )
        if self.episode_length < 1:
            raise ValueError(f"episode_length must be >= 1, got {self.episode_length}")

    def settings(self, split: str) -> list[dict[str, float]]:
        """Fresh copies of the split's settings (``split`` is ``"train"`` or ``"test"``)."""
        chosen = self.train_settings if check_split(split) == "train" else self.test_settings
        return [dict(s) for s in chosen]

    def validate(self, params: Mapping[str, Any]) -> dict[str, float]:
        """Check one setting and return it as a plain dict; raise ``ValueError`` if it is bad."""
        if not isinstance(params, Mapping):
            raise ValueError(f"family {self.name!r}: params must be a dict, got {params!r}")
        if set(params) != set(self.param_names):
            raise ValueError(
                f"family {self.name!r}: params {sorted(params)} do not match the family's "
                f"parameters {list(self.param_names)}"
            )
        for key, value in params.items():
            if (
                not isinstance(value, numbers.Real)
                or isinstance(value, bool)
                or not math.isfinite(value)
            ):
                raise ValueError(
                    f"family {self.name!r}: parameter {key}={value!r} must be a finite number"
                )
        if self.validate_params is not None:
            self.validate_params(params)
        # Plain Python numbers, so settings print and serialise cleanly (no numpy scalars).
        return {
            k: int(params[k]) if isinstance(params[k], numbers.Integral) else float(params[k])
            for k in self.param_names
        }

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low [da], high [da])`` of the family's action space (copies; every setting of a
        family shares one action space, so the first training setting's env is asked)."""
        env = self.env_factory(dict(self.train_settings[0]))
        try:
            return env.action_space.low.copy(), env.action_space.high.copy()
        finally:
            env.close()

    def param_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low [P], high [P])``: each parameter's smallest and largest training value, in
        ``param_names`` order (what the known-parameters control scales its z by). A
        parameter with one training value gets a box of width 1 around it."""
        values = np.array(
            [[float(s[k]) for k in self.param_names] for s in self.train_settings], dtype=np.float32
        )
        low, high = values.min(axis=0), values.max(axis=0)
        flat = high <= low
        low, high = np.where(flat, low - 0.5, low), np.where(flat, high + 0.5, high)
        return low, high

    def param_vector(self, params: Mapping[str, float]) -> np.ndarray:
        """One setting as ``[P]`` float32 values in ``param_names`` order (KeyError naming a
        missing parameter)."""
        try:
            return np.array([float(params[k]) for k in self.param_names], dtype=np.float32)
        except KeyError as err:
            raise KeyError(
                f"setting {dict(params)!r} of family {self.name!r} lacks parameter {err}; its "
                f"parameters: {', '.join(self.param_names)}"
            ) from None

    def index_of(self, params: Mapping[str, float], split: str) -> int:
        """Index of ``params`` in ``settings(split)``, or ``-1`` when it is not one of them."""
        for i, setting in enumerate(self.settings(split)):
            if all(math.isclose(setting[k], params[k]) for k in self.param_names):
                return i
        return -1


def positive(family: str, *names: str) -> Callable[[Mapping[str, float]], None]:
    """A ``validate_params`` that requires each named parameter to be strictly positive."""

    def check(params: Mapping[str, float]) -> None:
        for name in names:
            if params[name] <= 0:
                raise ValueError(
                    f"family {family!r}: {name}={params[name]!r} is not allowed; "
                    f"{name} must be > 0 (it scales a physical quantity)"
                )

    return check


_REGISTRY: dict[str, FamilySpec] = {}


def register_family(spec: FamilySpec, *, overwrite: bool = False) -> FamilySpec:
    """Add a family so that ``make(spec.name, ...)`` builds it.

    Raises ``ValueError`` if the name is taken, unless ``overwrite=True``.
    """
    if not isinstance(spec, FamilySpec):
        raise TypeError(f"register_family expects a FamilySpec, got {type(spec).__name__}")
    if spec.name in _REGISTRY and not overwrite:
        raise ValueError(
            f"family {spec.name!r} is already registered; pass overwrite=True to replace it "
            f"or choose a name not in {sorted(_REGISTRY)}"
        )
    _REGISTRY[spec.name] = spec
    return spec


def unregister_family(name: str) -> FamilySpec:
    """Remove a family from the registry and return its spec."""
    get_family(name)
    return _REGISTRY.pop(name)


def get_family(name: str) -> FamilySpec:
    """The spec registered under ``name``; ``KeyError`` naming the known families otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise KeyError(
            f"unknown family {name!r}; registered families: {', '.join(sorted(_REGISTRY))}"
        ) from None


def families() -> dict[str, FamilySpec]:
    """A copy of the registry: family name to spec, in registration order."""
    return dict(_REGISTRY)
