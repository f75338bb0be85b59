"""Evaluation of a trained run: zero-shot returns, one-step and open-loop prediction errors.

Definitions (also stated in the book):

* **Zero-shot return**: the trained model plans with CEM/MPC in a test setting it never saw,
  with no adaptation step; the context z comes from the real history of the current episode.
  We report the mean return per test setting, per test group (the reference code's groups)
  with its standard deviation over the group's episodes, and over all test episodes.
* **One-step prediction error**: on held-out transitions collected with uniform random actions
  (so every method is scored on the same data), the mean over transitions and over state
  dimensions of ``(mu(s, a, z) - s')^2`` in raw observation space, where ``mu`` is the
  ensemble-mean predicted next observation and z is encoded from the transition's real history
  window. The paper reports a "prediction error" without fully specifying it (space,
  normalisation, data); compare our figures to its numbers with that caveat.
* **Open-loop error curve**: from a start step t0 >= k, roll the model forward h steps on the
  real actions, z held at its value from the real history before t0; the error after step j is
  the mean squared error between the predicted and the real observation j steps ahead.

Both errors use what the model holds fixed when it plans (``planning_context``): z, and for
TMCL the head it chooses at test time from the same history (adapted or the mean over heads).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from ria_core.envs import get_family
from ria_core.method.config import Config
from ria_core.method.data import Trajectory, TransitionDataset
from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.factory import make_agent
from ria_core.method.rollout import HELDOUT_SEEDS, RandomPolicy, collect
from ria_core.planning.scoring import map_context


def pick_settings(config: Config, split: str = "test") -> list[int]:
    """Indices of the settings evaluated: all, or ``config.eval_settings`` spread over groups."""
    spec = get_family(config.env)
    n = len(spec.settings(split))
    if config.eval_settings is None or config.eval_settings >= n:
        return list(range(n))
    groups = spec.test_groups if split == "test" else [list(range(n))]
    # Round-robin over the groups so a small budget still touches each group.
    order, g = [], 0
    while len(order) < config.eval_settings:
        group = groups[g % len(groups)]
        pos = g // len(groups)
        if pos < len(group) and group[pos] not in order:
            order.append(group[pos])
        g += 1
        if g > 10 * n:
            break
    return sorted(order)


def evaluate_returns(
    model: ContextualDynamics,
    config: Config,
    seed: int = 10_000,
    split: str = "test",
    progress: bool = False,
) -> tuple[dict, list[Trajectory]]:
    """Zero-shot MPC returns on the settings of ``split`` (see the module docstring).

    Returns:
        The :func:`summarise_returns` summary and the evaluated trajectories.
    """
    spec = get_family(config.env)
    settings = pick_settings(config, split)
    env_ids = [i for i in settings for _ in range(config.eval_episodes_per_setting)]
    agent = make_agent(model, config, seed=seed)
    model.eval()
    trajs = collect(
        config.env,
        split,
        len(env_ids),
        agent,
        seed=seed,
        history_len=config.model.history_len,
        env_ids=env_ids,
        progress=progress,
    )
    return summarise_returns(trajs, spec.test_groups if split == "test" else [settings]), trajs


RETURN_SEED_OFFSET = 10_000
"""The zero-shot evaluation of a run with seed ``s`` plans from master seed ``s + 10,000``:
every method of one seed meets the same test episodes, and no training episode."""


def returns_seed(config: Config) -> int:
    """The master seed of ``config``'s zero-shot evaluation (:data:`RETURN_SEED_OFFSET`)."""
    return config.seed + RETURN_SEED_OFFSET


class ReturnCurve:
    """The paper's Figure 4 for one run: the zero-shot test return after every iteration of
    Algorithm 1, with the run's own evaluation protocol and seed (:func:`evaluate_returns`).

    Pass it to :func:`ria_core.experiment.training.train` as ``on_iteration``: each iteration's row
    then holds ``test_return`` (the :func:`summarise_returns` summary) and ``return_seconds``.
    Without ``config.curve_settings`` the last row's summary is the run's final evaluation
    (:func:`ria_core.experiment.runs.evaluate_run` reads it instead of planning again); with it,
    every point is planned on that many settings (the final evaluation then plans on its own). With
    ``config.curve_every`` = k > 1 only iterations 0, k, 2k, ... before the last are planned,
    and the last point is read from the final evaluation (:func:`final_curve_point`).
    """

    def __init__(self, config: Config) -> None:
        self.config = config
        # The curve's own protocol: the final one, on fewer settings if curve_settings says so.
        self.curve_config = (
            config
            if config.curve_settings is None
            else config.replace(eval_settings=config.curve_settings)
        )

    def plans_after(self, iteration: int) -> bool:
        """Whether a point is planned after ``iteration`` (``config.curve_every``)."""
        every = self.config.curve_every
        if every == 1:
            return True
        return iteration % every == 0 and iteration < self.config.iterations - 1

    def settings(self) -> list[int]:
        """The test settings every point of the curve plans in."""
        return pick_settings(self.curve_config)

    def __call__(self, iteration: int, model: ContextualDynamics) -> dict:
        if not self.plans_after(iteration):
            return {}
        t0 = time.perf_counter()
        summary, _ = evaluate_returns(model, self.curve_config, seed=returns_seed(self.config))
        return {"test_return": summary, "return_seconds": time.perf_counter() - t0}


def planned_curve_points(config: Config) -> int:
    """How many points of the return curve are planned in a run of ``config`` (0 without
    ``return_curve``; see :class:`ReturnCurve` and ``config.curve_every``)."""
    if not config.return_curve:
        return 0
    curve = ReturnCurve(config)
    return sum(curve.plans_after(i) for i in range(config.iterations))


def projected_run_seconds(phases: dict[str, float], config: Config) -> float:
    """Seconds a run of ``config`` takes, projected from the measured seconds per phase of
    ``bench/returns_cost.py`` (``"train"``: one iteration's training, ``"MPC collection"``: one
    iteration's collection, ``"curve point"``, ``"final evaluation"``, ``"analysis"``).

    Every iteration trains; every one after the first collects with the planner (the first
    collects with random actions, which costs next to nothing); each planned curve point
    (:func:`planned_curve_points`) plans once more; then the final evaluation and the analysis.
    This holds while an iteration costs the same whatever its index, as measured there.
    """
    n = config.iterations
    return (
        n * phases["train"]
        + (n - 1) * phases["MPC collection"]
        + planned_curve_points(config) * phases["curve point"]
        + phases["final evaluation"]
        + phases["analysis"]
    )


def final_curve_point(config: Config, final: dict, transitions: int) -> dict:
    """The return curve's last point read from the final evaluation ``final`` (a
    :func:`summarise_returns` summary), for ``config.curve_every`` > 1: the mean and std of its
    per-setting returns over the curve's settings, in the layout of ``metrics.json``'s
    ``return_curve`` rows."""
    settings = ReturnCurve(config).settings()
    missing = [i for i in settings if i not in final["per_setting"]]
    if missing:
        raise ValueError(f"the final evaluation has no return in the curve's settings {missing}")
    values = np.array([final["per_setting"][i] for i in settings])
    return {
        "iteration": config.iterations - 1,
        "transitions": transitions,
        "test_return": float(values.mean()),
        "test_return_std": float(values.std()),
        "settings": len(settings),
        "from_final_evaluation": True,
    }


def summarise_returns(trajs: list[Trajectory], groups: list[list[int]]) -> dict:
    """Mean returns per setting, per group (mean and std over episodes) and overall."""
    rets = np.array([t.episode_return for t in trajs])
    ids = np.array([t.env_id for t in trajs])
    per_setting = {int(i): float(rets[ids == i].mean()) for i in np.unique(ids)}
    per_group = []
    for g, members in enumerate(groups):
        mask = np.isin(ids, members)
        if mask.any():
            per_group.append(
                {"group": g, "mean": float(rets[mask].mean()), "std": float(rets[mask].std())}
            )
    return {
        "mean": float(rets.mean()),
        "std": float(rets.std()),
        "episodes": len(rets),
        "per_setting": per_setting,
        "per_group": per_group,
    }


def balanced_heldout_data(config: Config, split: str) -> TransitionDataset:
    """Random-action episodes in *every* setting of ``split``, the same number in each
    (``config.heldout_train_episodes`` / ``config.heldout_test_episodes``), from the held-out
    seed of :data:`ria_core.method.rollout.HELDOUT_SEEDS`: so no setting, and no extreme group, is
    left unscored."""
    spec = get_family(config.env)
    per_setting = config.heldout_test_episodes if split == "test" else config.heldout_train_episodes
    env_ids = [i for i in range(len(spec.settings(split))) for _ in range(per_setting)]
    seed = HELDOUT_SEEDS[split]
    return random_episodes(config, split, env_ids, seed)


def random_episodes(config: Config, split: str, env_ids: list[int], seed: int) -> TransitionDataset:
    """Uniform-random-action episodes, one in each setting of ``env_ids`` (indices into
    ``split``'s list), from master seed ``seed``, as a dataset."""
    low, high = get_family(config.env).action_bounds()
    trajs = collect(
        config.env,
        split,
        len(env_ids),
        RandomPolicy(low, high, seed=seed),
        seed=seed,
        history_len=config.model.history_len,
        env_ids=env_ids,
    )
    ds = TransitionDataset(history_len=config.model.history_len)
    ds.add(trajs)
    return ds


def measurement_data(config: Config, split: str, seed: int) -> TransitionDataset:
    """The held-out transitions of ``split`` that a run's prediction errors are measured on:
    :func:`balanced_heldout_data` under ``config.measurement == "balanced"``, else
    :func:`heldout_data` with ``seed`` (the protocol of runs made before the balanced one)."""
    if config.measurement == "balanced":
        return balanced_heldout_data(config, split)
    return heldout_data(config, split, seed)


def heldout_data(config: Config, split: str, seed: int) -> TransitionDataset:
    """Random-action episodes in the settings of ``split``, for prediction errors."""
    spec = get_family(config.env)
    n_episodes = max(1, int(np.ceil(config.eval_transitions / spec.episode_length)))
    settings = pick_settings(config, split)
    env_ids = [settings[i % len(settings)] for i in range(n_episodes)]
    return random_episodes(config, split, env_ids, seed)


@torch.no_grad()
def prediction_error(
    model: ContextualDynamics, data: TransitionDataset, batch: int = 4096
) -> float:
    """One-step state-space MSE of the ensemble-mean prediction (module docstring)."""
    model.eval()
    n = len(data)
    total, count = 0.0, 0
    device = next(model.parameters()).device
    for start in range(0, n, batch):
        b = data.batch(np.arange(start, min(n, start + batch)), device=device)
        z = map_context(model.planning_context(b.history, b.params), model.per_member)
        pred = model.predict_next_obs(model.per_member(b.obs), model.per_member(b.act), z).mean(
            dim=0
        )
        total += float(((pred - b.next_obs) ** 2).sum())
        count += b.obs.numel()
    return total / count


@torch.no_grad()
def transition_errors(
    model: ContextualDynamics, data: TransitionDataset, batch: int = 4096
) -> dict[str, np.ndarray]:
    """Per-transition one-step errors of the ensemble-mean prediction, ``[N]`` each.

    ``raw``: the mean over state dimensions of the squared error in observation space (what
    :func:`prediction_error` averages). ``normalised``: the same in the model's target space,
    each dimension of the state difference divided by its training standard deviation, so a
    dimension with a large range (a velocity) does not outweigh the others. ``env_id``: each
    transition's setting.
    """
    model.eval()
    n = len(data)
    raw, norm = [], []
    device = next(model.parameters()).device
    std = model.out_norm.std.to(device)
    for start in range(0, n, batch):
        b = data.batch(np.arange(start, min(n, start + batch)), device=device)
        z = map_context(model.planning_context(b.history, b.params), model.per_member)
        pred = model.predict_next_obs(model.per_member(b.obs), model.per_member(b.act), z).mean(
            dim=0
        )
        sq = (pred - b.next_obs) ** 2
        raw.append(sq.mean(dim=-1).cpu().numpy())
        norm.append((sq / std**2).mean(dim=-1).cpu().numpy())
    return {
        "raw": np.concatenate(raw).astype(float),
        "normalised": np.concatenate(norm).astype(float),
        "env_id": np.asarray(data.flat["env_id"][:n]),
    }


def error_summary(errors: dict[str, np.ndarray]) -> dict:
    """:func:`transition_errors` summarised, per space (``raw``, ``normalised``): the ``mean``
    and ``median`` over transitions, the mean ``per_setting`` (setting id -> mean) and the
    ``worst_setting`` (the id with the largest mean), so one extreme setting cannot hide in a
    mean or dominate it unseen."""
    ids = errors["env_id"]
    out = {}
    for space in ("raw", "normalised"):
        e = errors[space]
        per = {int(i): float(e[ids == i].mean()) for i in np.unique(ids)}
        out[space] = {
            "mean": float(e.mean()),
            "median": float(np.median(e)),
            "per_setting": per,
            "worst_setting": max(per, key=per.get),
        }
    return out


@torch.no_grad()
def open_loop_errors(
    model: ContextualDynamics, data: TransitionDataset, horizon: int, starts_per_traj: int = 4
) -> list[float]:
    """Mean squared error after each of ``horizon`` open-loop model steps (module docstring)."""
    model.eval()
    k = data.history_len
    errs = np.zeros(horizon)
    count = 0
    rng = np.random.default_rng(0)
    f = data.flat
    device = next(model.parameters()).device
    for i, traj in enumerate(data.trajectories):
        T = len(traj)
        if T < k + horizon:
            continue
        t0s = rng.choice(
            np.arange(k, T - horizon + 1),
            size=min(starts_per_traj, T - horizon + 1 - k),
            replace=False,
        )
        idx = f["offset"][i] + t0s
        b = data.batch(idx, device=device)
        z = map_context(model.planning_context(b.history, b.params), model.per_member)
        obs = model.per_member(b.obs)
        for j in range(horizon):
            act = torch.as_tensor(traj.act[t0s + j], device=device)
            obs = model.predict_next_obs(obs, model.per_member(act), z)
            pred = obs.mean(dim=0)
            # Continue every member from the ensemble mean, as the "mean" propagation does.
            obs = model.per_member(pred)
            true = torch.as_tensor(traj.next_obs[t0s + j], device=device)
            errs[j] += float(((pred - true) ** 2).mean(dim=-1).sum())
        count += len(t0s)
    return (errs / max(count, 1)).tolist()
