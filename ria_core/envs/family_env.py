"""``FamilyEnv``: the gymnasium env that redraws its physical parameters at every reset."""

from __future__ import annotations

import operator
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from ria_core.envs.spec import FamilySpec, check_split, get_family

RESET_OPTIONS: tuple[str, ...] = ("env_id", "params")
"""Keys ``FamilyEnv.reset(options=...)`` understands."""


def _generator(seed: int | None) -> tuple[np.random.Generator, int]:
    """``np.random.default_rng(seed)`` (the same stream), plus the seed gymnasium records."""
    # gymnasium's helper builds Generator(PCG64(SeedSequence(seed))), exactly default_rng(seed),
    # and returns the seed, so ``env.np_random_seed`` is right and never reseeds behind our back.
    return seeding.np_random(None if seed is None else operator.index(seed))


class FamilyEnv(gym.Env):
    """One family's env over one split: each ``reset`` draws a setting, uniformly from the split.

    The draw uses the env's own generator (``np.random.default_rng(seed)``, replaced on
    ``reset(seed=...)``), which also seeds the underlying env's start-state noise, so one seed
    fixes both the parameter sequence and the trajectories.

    ``info`` (from ``reset`` and ``step``) carries ``"params"`` (the episode's setting, a fresh
    dict) and ``"env_id"`` (its index in ``family.settings(split)``, ``-1`` for a pinned setting
    that is not in the split). Episodes are truncated after ``family.episode_length`` steps.

    ``reset(options={"env_id": i})`` uses setting ``i`` for that episode;
    ``reset(options={"params": {...}})`` uses any valid setting. ``params=`` at construction
    pins every episode to one setting.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        family: FamilySpec,
        split: str = "train",
        seed: int | None = None,
        params: Mapping[str, float] | None = None,
    ) -> None:
        self.family = family
        self.split = check_split(split)
        self._settings = family.settings(split)
        self._pinned = None if params is None else family.validate(params)
        self._np_random, self._np_random_seed = _generator(seed)
        self._params = self._pinned if self._pinned is not None else dict(self._settings[0])
        self._env_id = self._id_of(self._params)
        self._env = family.env_factory(dict(self._params))
        self.observation_space = self._env.observation_space
        self.action_space = self._env.action_space
        self._t: int | None = None  # None until the first reset

    # -- read-only views -----------------------------------------------------------------------
    @property
    def params(self) -> dict[str, float]:
        """The current episode's setting (a copy)."""
        return dict(self._params)

    @property
    def env_id(self) -> int:
        """Index of the current setting in ``settings``; ``-1`` if it is not in the split."""
        return self._env_id

    @property
    def settings(self) -> list[dict[str, float]]:
        """The split's settings (copies), in the order ``env_id`` refers to."""
        return [dict(s) for s in self._settings]

    @property
    def base_env(self) -> gym.Env:
        """The underlying, parameterised gymnasium env (e.g. for ``.model.body_mass``)."""
        return self._env.unwrapped

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a freshly drawn (or requested) setting.

        Returns ``obs [ds]`` and ``info`` with ``"params"`` and ``"env_id"``.
        """
        if seed is not None:
            self._np_random, self._np_random_seed = _generator(seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {unknown}; allowed: {', '.join(RESET_OPTIONS)}"
            )
        if "env_id" in options and "params" in options:
            raise ValueError("reset options 'env_id' and 'params' exclude each other; give one")
        # The start-state seed is drawn first, so that one seed gives the same start state
        # whichever setting the episode is pinned to (handy for comparing dynamics).
        inner_seed = int(self._np_random.integers(2**31 - 1))
        if "env_id" in options:
            env_id = options["env_id"]
            n = len(self._settings)
            if isinstance(env_id, bool) or not isinstance(env_id, (int, np.integer)):
                raise ValueError(f"reset option env_id={env_id!r} must be an int in 0..{n - 1}")
            if not 0 <= env_id < n:
                raise ValueError(
                    f"reset option env_id={env_id} is outside 0..{n - 1} "
                    f"(family {self.family.name!r}, split {self.split!r})"
                )
            params = dict(self._settings[int(env_id)])
        elif "params" in options:
            params = self.family.validate(options["params"])
        elif self._pinned is not None:
            params = dict(self._pinned)
        else:
            params = dict(self._settings[int(self._np_random.integers(len(self._settings)))])
        self._apply(params)
        obs, info = self._env.reset(seed=inner_seed)
        self._t = 0
        return obs, self._info(info)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advance one step with ``action [da]``; ``truncated`` at the episode length."""
        if self._t is None:
            raise RuntimeError("call reset() before step()")
        obs, rew, terminated, truncated, info = self._env.step(action)
        self._t += 1
        truncated = bool(truncated) or self._t >= self.family.episode_length
        return obs, float(rew), bool(terminated), truncated, self._info(info)

    def close(self) -> None:
        self._env.close()
        super().close()

    # -- helpers -------------------------------------------------------------------------------
    def _id_of(self, params: Mapping[str, float]) -> int:
        return self.family.index_of(params, self.split)

    def _apply(self, params: dict[str, float]) -> None:
        if self.family.set_params is not None:
            # Always re-apply: the setter works from nominal values, so this is idempotent.
            self.family.set_params(self._env, dict(params))
        elif params != self._params:
            self._env.close()
            self._env = self.family.env_factory(dict(params))
            if (
                self._env.observation_space != self.observation_space
                or self._env.action_space != self.action_space
            ):
                raise ValueError(
                    f"family {self.family.name!r}: setting {params} gives an env whose spaces "
                    "differ from the first setting's; all settings must share the spaces"
                )
        self._params = params
        self._env_id = self._id_of(params)

    def _info(self, info: Mapping[str, Any]) -> dict[str, Any]:
        # Fresh objects every call: callers may keep infos, and gymnasium's checker demands it.
        out = dict(info)
        out["params"] = dict(self._params)
        out["env_id"] = self._env_id
        return out

    def __repr__(self) -> str:
        return f"FamilyEnv({self.family.name!r}, split={self.split!r}, params={self._params})"


def make(
    name: str,
    split: str = "train",
    seed: int | None = None,
    params: Mapping[str, float] | None = None,
) -> FamilyEnv:
    """Build family ``name``'s env over ``split`` (``"train"`` | ``"test"``).

    Args:
        name: a registered family (see ``families()``).
        split: which parameter list each reset draws from.
        seed: seeds the parameter draws and start states (``None``: fresh entropy).
        params: if given, every episode uses this one setting (validated; it need not be in the
            split, in which case ``info["env_id"]`` is ``-1``).
    """
    return FamilyEnv(get_family(name), split=split, seed=seed, params=params)
