"""The shared-data returns protocol: one fixed dataset per seed that every method trains on.

Online collection (Algorithm 1) lets each method gather its own data with its own planner, so at
a small budget a method's return mixes how well it models with how well it explored. Here every
method of a seed trains on the same transitions (equal data digests, which ``ria report``'s
pairing check reads), fixed before any run:

* ``Config.shared_random_episodes`` episodes of uniform random actions, and
* ``Config.shared_expert_episodes`` episodes of the true-physics MPC planner
  (:class:`NoisyOraclePolicy`: the pendulum's physics, told each episode's setting, with the
  config's planner budget) whose actions get Gaussian noise of ``Config.shared_noise`` times the
  action range's half-width,

each in a training setting drawn at random. The dataset depends only on the family, the seed,
these knobs, the planner and the history length (:func:`shared_data_key`), and is cached under
``RIA_CACHE_DIR`` so that the methods of a sweep collect it once.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ria_core.envs import get_family
from ria_core.method.config import Config, cache_dir
from ria_core.method.data import Trajectory, TransitionDataset
from ria_core.method.rollout import RandomPolicy, collect
from ria_core.planning.oracle import TruePendulumModel
from ria_core.planning.scoring import model_agent

RANDOM_SEED_OFFSET = 900
"""The random episodes use the collection seed ``seed * 1000 + 900`` and the expert's
``seed * 1000 + 901``: apart from Algorithm 1's ``seed * 1000 + iteration`` streams."""


class NoisyOraclePolicy:
    """The true pendulum physics planned with MPC, plus Gaussian action noise.

    ``collect`` tells it each batch's settings (``set_settings``) before the first step; it then
    plans every environment with its own true mass and length.

    Args:
        config: supplies the planner (``config.planner``), the noise (``config.shared_noise``)
            and the family (pendulum).
        seed: seeds the planner's and the noise's generators.
    """

    def __init__(self, config: Config, seed: int) -> None:
        spec = get_family(config.env)
        if spec.name != "pendulum":
            raise ValueError(f"the true-physics planner is the pendulum's; got {spec.name!r}")
        self.spec, self.config, self.seed = spec, config, seed
        self.low, self.high = spec.action_bounds()
        self.rng = np.random.default_rng(seed)
        self.agent = None

    def reset(self, n_envs: int) -> None:
        if self.agent is not None:
            self.agent.reset(n_envs)

    def set_settings(self, params: np.ndarray) -> None:
        """``params [n, 2]``: (mass, length) of the ``n`` episodes about to run."""
        model = TruePendulumModel(mass=params[:, 0].tolist(), length=params[:, 1].tolist())
        self.agent = model_agent(
            model, self.spec.reward_fn, self.low, self.high, self.config.planner, seed=self.seed
        )
        self.agent.reset(len(params))

    def act(self, obs: np.ndarray, history: np.ndarray) -> np.ndarray:
        if self.agent is None:
            raise RuntimeError("NoisyOraclePolicy needs set_settings before act (collect does it)")
        a = self.agent.act(obs, history)
        half = (self.high - self.low) / 2
        noisy = a + self.config.shared_noise * half * self.rng.standard_normal(a.shape)
        return np.clip(noisy, self.low, self.high).astype(np.float32)


def shared_data_key(config: Config) -> str:
    """A 12-digit hash of what the shared dataset depends on (and nothing else: not the method,
    the networks or the training budget)."""
    fields = {
        "env": config.env,
        "seed": config.seed,
        "random": config.shared_random_episodes,
        "expert": config.shared_expert_episodes,
        "noise": config.shared_noise,
        "planner": asdict(config.planner),
        "history_len": config.model.history_len,
    }
    text = json.dumps(fields, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def collect_shared(config: Config, progress: bool = False) -> list[Trajectory]:
    """Collect the shared dataset of ``config``'s family and seed (no cache)."""
    spec = get_family(config.env)
    low, high = spec.action_bounds()
    base = config.seed * 1000 + RANDOM_SEED_OFFSET
    k = config.model.history_len
    trajs: list[Trajectory] = []
    if config.shared_random_episodes:
        policy = RandomPolicy(low, high, seed=base)
        trajs += collect(
            config.env, "train", config.shared_random_episodes, policy, seed=base, history_len=k
        )
    if config.shared_expert_episodes:
        expert = NoisyOraclePolicy(config, seed=base + 1)
        trajs += collect(
            config.env,
            "train",
            config.shared_expert_episodes,
            expert,
            seed=base + 1,
            history_len=k,
            progress=progress,
        )
    return trajs


def shared_data_path(config: Config) -> Path:
    """Where the shared dataset of ``config`` is cached (``RIA_CACHE_DIR``)."""
    return (
        cache_dir()
        / "shared_data"
        / f"{config.env}-seed{config.seed}-{shared_data_key(config)}.npz"
    )


def shared_trajectories(config: Config, progress: bool = False) -> list[Trajectory]:
    """The shared dataset of ``config``: read from the cache, or collected and cached (written
    atomically, so two runs of a sweep that collect it at once leave one whole file)."""
    path = shared_data_path(config)
    if path.exists():
        return TransitionDataset.load(path).trajectories
    trajs = collect_shared(config, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = TransitionDataset(history_len=config.model.history_len)
    ds.add(trajs)
    ds.save(path)
    return trajs
