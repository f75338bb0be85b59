"""Batched episode collection, history windows, and the simplest policies.

``collect`` runs a batch of environments in lockstep so that a planner sees all their observations
at once and plans them in one batch. The history window handed to the policy (the last k real
transitions ``[obs, act, next_obs]``, oldest first, zero rows before the episode start) is exactly
what :func:`history_windows` rebuilds from a stored trajectory, so training and acting agree.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from tqdm.auto import tqdm

from ria_core.envs import get_family, make
from ria_core.method.data import Trajectory


@runtime_checkable
class Policy(Protocol):
    """What :func:`collect` needs from a policy (e.g. ``MPCAgent``, :class:`RandomPolicy`)."""

    def reset(self, n_envs: int) -> None:
        """Start ``n_envs`` new episodes (forget any per-episode state)."""
        ...

    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        """``obs [n, ds]``, ``history [n, k, 2*ds + da]`` -> actions ``[n, da]``."""
        ...


class RandomPolicy:
    """Uniform actions in ``[action_low, action_high]``, from its own seeded generator.

    Args:
        action_low: ``[da]`` lower bounds.
        action_high: ``[da]`` upper bounds.
        seed: generator seed (None: fresh entropy). ``reset`` does not reseed, so successive
            episodes get fresh actions.
    """

    def __init__(
        self, action_low: np.ndarray, action_high: np.ndarray, seed: int | None = None
    ) -> None:
        self.low = np.asarray(action_low, dtype=np.float32)
        self.high = np.asarray(action_high, dtype=np.float32)
        self.rng = np.random.default_rng(seed)

    def reset(self, n_envs: int) -> None:
        pass

    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        """``obs [n, ds]`` -> ``[n, da]`` uniform actions (``history`` unused)."""
        n = len(obs)
        return self.rng.uniform(self.low, self.high, size=(n, self.low.size)).astype(np.float32)


def history_window(
    obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray, t: int, k: int
) -> np.ndarray:
    """The context window for step ``t`` of one trajectory.

    Args:
        obs: ``[T, ds]``; act: ``[T, da]``; next_obs: ``[T, ds]``.
        t: the step the window is for (0 <= t <= T); it holds transitions ``t-k .. t-1``.
        k: window length.

    Returns:
        ``[k, 2*ds + da]`` rows ``[obs, act, next_obs]``, oldest first; rows for transitions
        before the episode start are zero.
    """
    trans = np.concatenate([obs, act, next_obs], axis=-1)
    out = np.zeros((k, trans.shape[-1]), dtype=trans.dtype)
    start = max(t - k, 0)
    if t > start:
        out[k - (t - start) :] = trans[start:t]
    return out


def history_windows(obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray, k: int) -> np.ndarray:
    """:func:`history_window` for every step of one trajectory at once.

    Args:
        obs: ``[T, ds]``; act: ``[T, da]``; next_obs: ``[T, ds]``.
        k: window length.

    Returns:
        ``[T, k, 2*ds + da]``; entry ``t`` equals ``history_window(obs, act, next_obs, t, k)``.
    """
    trans = np.concatenate([obs, act, next_obs], axis=-1)
    n_steps, width = trans.shape
    padded = np.concatenate([np.zeros((k, width), dtype=trans.dtype), trans], axis=0)
    # Window t is padded[t : t + k]: padded row j holds transition j - k.
    idx = np.arange(n_steps)[:, None] + np.arange(k)[None, :]
    return padded[idx]


HELDOUT_SEEDS: dict[str, int] = {
    "analysis": 4_000_000_001,
    "test": 4_000_000_002,
    "train": 4_000_000_003,
}
"""Master seeds of the measurement protocol's episodes (``Config.measurement="balanced"``):
the contexts of the cluster analysis, and the held-out transitions of each split. Training
collects with master seeds ``seed * 1000 + iteration``, so these are never trained on for any
seed below 4,000,000; and they are the same for every run, so all methods and seeds are
scored on the same episodes."""


def episode_seed(seed: int, episode: int) -> int:
    """The seed of episode ``episode``'s environment in ``collect(..., seed=seed)``.

    Derived per episode (not per batch), so that running the same episodes in batches of any
    size gives the same environments.
    """
    return int(np.random.SeedSequence((seed, episode)).generate_state(1)[0])


def collect(
    family: str,
    split: str,
    n_episodes: int,
    policy: Policy,
    seed: int,
    history_len: int = 10,
    env_ids: list[int] | None = None,
    progress: bool = False,
    batch_size: int | None = None,
    max_steps: int | None = None,
) -> list[Trajectory]:
    """Collect full-length episodes, running the environments of a batch in lockstep.

    Episode ``i`` runs in ``ria_core.envs.make(family, split, seed=episode_seed(seed, i))``; every
    step the policy gets all the batch's observations and history windows at once. Episodes run
    the family's ``episode_length`` steps (no early termination). Actions are clipped to the
    action space and stored as sent.

    Args:
        family: family name for ``ria_core.envs.make``.
        split: ``"train"`` or ``"test"``.
        n_episodes: number of episodes (= environments).
        policy: has ``reset(n_envs)`` and ``act(obs [n, ds], history [n, k, 2ds+da]) -> [n, da]``.
        seed: master seed; same seed (and a deterministic policy) -> same trajectories.
        history_len: k, rows in the history window passed to the policy.
        env_ids: one setting index per episode (pins ``reset(options={"env_id": ...})``); None
            draws settings at random from the split.
        progress: show a tqdm bar over environment steps (of the batch).
        batch_size: environments run in lockstep at a time (None: all ``n_episodes``); the policy
            is reset before each batch. Results do not depend on it for a deterministic policy.
        max_steps: cut episodes to this many steps (None: the family's ``episode_length``); only
            for quick checks and benchmarks, since shortened episodes are not the protocol.

    Returns:
        ``n_episodes`` trajectories, in episode order, with ``float32`` obs/act/next_obs and
        ``float64`` rewards.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if env_ids is not None and len(env_ids) != n_episodes:
        raise ValueError(f"env_ids has {len(env_ids)} entries but n_episodes={n_episodes}")
    if history_len < 0:
        raise ValueError(f"history_len must be >= 0, got {history_len}")
    batch_size = n_episodes if batch_size is None else batch_size
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    n_steps = get_family(family).episode_length
    if max_steps is not None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        n_steps = min(n_steps, max_steps)
    trajs: list[Trajectory] = []
    with tqdm(
        total=n_episodes * n_steps, disable=not progress, desc=f"collect {family}/{split}"
    ) as bar:
        for first in range(0, n_episodes, batch_size):
            episodes = range(first, min(first + batch_size, n_episodes))
            ids = None if env_ids is None else [env_ids[i] for i in episodes]
            trajs += _collect_batch(
                family,
                split,
                [episode_seed(seed, i) for i in episodes],
                ids,
                policy,
                n_steps,
                history_len,
                bar,
            )
    return trajs


def _collect_batch(
    family: str,
    split: str,
    seeds: list[int],
    env_ids: list[int] | None,
    policy: Policy,
    n_steps: int,
    history_len: int,
    bar: tqdm,
) -> list[Trajectory]:
    """Run one environment per seed in lockstep for ``n_steps`` steps."""
    envs = [make(family, split, seed=s) for s in seeds]
    n = len(envs)
    try:
        infos = []
        first_obs = []
        for j, env in enumerate(envs):
            options = None if env_ids is None else {"env_id": int(env_ids[j])}
            o, info = env.reset(options=options)
            first_obs.append(o)
            infos.append(info)
        space = envs[0].action_space
        low, high = space.low.astype(np.float32), space.high.astype(np.float32)
        ds, da = len(first_obs[0]), low.size
        obs = np.zeros((n, n_steps, ds), dtype=np.float32)
        act = np.zeros((n, n_steps, da), dtype=np.float32)
        next_obs = np.zeros((n, n_steps, ds), dtype=np.float32)
        rew = np.zeros((n, n_steps), dtype=np.float64)
        hist = np.zeros((n, history_len, 2 * ds + da), dtype=np.float32)
        cur = np.stack(first_obs).astype(np.float32)
        policy.reset(n)
        # A planner that plans with the known parameters (the control) is told them; others
        # have no set_settings and learn the setting from the history alone.
        if hasattr(policy, "set_settings"):
            spec = get_family(family)
            policy.set_settings(np.stack([spec.param_vector(info["params"]) for info in infos]))
        for t in range(n_steps):
            a = np.asarray(policy.act(cur, hist), dtype=np.float32).reshape(n, da)
            a = np.clip(a, low, high)
            nxt = np.empty_like(cur)
            for j, env in enumerate(envs):
                o, r, _terminated, _truncated, _ = env.step(a[j])
                nxt[j] = o
                rew[j, t] = r
            obs[:, t], act[:, t], next_obs[:, t] = cur, a, nxt
            if history_len > 0:
                # Oldest row drops out; the newest transition enters at the end.
                hist = np.roll(hist, -1, axis=1)
                hist[:, -1] = np.concatenate([cur, a, nxt], axis=-1)
            cur = nxt
            bar.update(n)
    finally:
        for env in envs:
            env.close()
    return [
        Trajectory(
            obs=obs[j],
            act=act[j],
            next_obs=next_obs[j],
            rew=rew[j],
            params=dict(infos[j]["params"]),
            env_id=int(infos[j]["env_id"]),
            split=split,
        )
        for j in range(n)
    ]
