"""Algorithm 1 of the paper: iterations of (collect episodes, then train on all data so far).

One trainer serves every method; :class:`ria_core.methods.MethodSpec` switches loss terms on and
off. Per gradient step (the inner loop of Algorithm 1), for a batch of B samples:

1. contexts ``z = g(tau)`` from each sample's history window tau_{t-k:t-1};
2. prediction loss (eq. 1): Gaussian NLL of the ensemble on the normalised state difference,
   over the sample's future segment: the M = ``config.future_length`` transitions t ... t+M-1,
   each predicted one step from its true state with the one z of the window;
3. for ``ria``: the ACDE matrix ``d [B, B]`` (eq. 5) from the model's predicted means under every
   (state, context) pair, the states drawn from the B*M future transitions, similarity
   ``w = exp(-d / beta)`` (no gradient), the intervention relation loss (eq. 6) and the dist
   loss (mean ``d`` over same-trajectory pairs);
4. one Adam step on the sum.

With ``config.curve_points``, the run also records a learning curve (``ria_core.curve``):
clustering and prediction errors after evenly spaced epochs, in ``curve.csv``.

The run folder (when given) holds ``config.json``, ``losses.csv`` (one row per epoch, written as
training goes), ``curve.csv`` (when a curve is recorded), ``model.pt`` (after every iteration),
``data.npz`` and ``train.json``, each written whole to a temporary name and then moved into
place (``ria_core.files``), so no reader ever sees part of one.
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor
from tqdm.auto import tqdm

from ria_core.config import Config
from ria_core.data import Batch, SegmentSampler, TransitionDataset
from ria_core.envs import get_family, make
from ria_core.files import (
    DamagedRunError,
    atomic_write,
    read_json,
    read_table,
    write_json_atomic,
)
from ria_core.intervention import pairwise_l1, pairwise_l1_at, similarity_weights
from ria_core.losses import dist_loss, gaussian_nll, relation_loss
from ria_core.methods import MethodSpec, get_method
from ria_core.model import ContextualDynamics
from ria_core.planning.mpc import MPCAgent
from ria_core.rollout import RandomPolicy, collect
from ria_core.tmcl import tmcl_loss

LOSS_TERMS = ("total", "nll", "relation", "dist", "backward", "reg", "acde_all")
"""Columns of ``losses.csv`` besides iteration/epoch (terms a method does not use are 0).
``acde_all`` is a diagnostic, not a loss: the mean ACDE over all pairs i != j of the batch
(methods with the intervention only), the scale against which the dist loss is small or large:
f starts out almost blind to z, so every ACDE, the dist loss included, grows as f learns to
use z."""


@dataclass
class TrainResult:
    """What :func:`train` returns: the trained model and everything needed to analyse it."""

    model: ContextualDynamics
    """The trained encoder + dynamics + head, in eval mode."""
    dataset: TransitionDataset
    """All training trajectories collected."""
    config: Config
    """The configuration that produced this run."""
    run_dir: Path | None
    """The run folder (None when training ran without one)."""
    losses: list[dict[str, float]] = field(default_factory=list)
    """One row per epoch: iteration, epoch, steps and the mean of each loss term."""
    iterations: list[dict[str, float]] = field(default_factory=list)
    """One row per iteration: mean return of the episodes collected, wall times."""
    wall_time: float = 0.0
    """Seconds spent in :func:`train`."""
    curve: list[dict[str, float]] = field(default_factory=list)
    """Learning-curve rows (``ria_core.curve.CURVE_COLUMNS``), when ``config.curve_points``."""


def resolve_device(name: str) -> torch.device:
    """``cpu`` | ``cuda`` | ``auto`` -> a torch device (auto: a GPU when present)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' was asked for but no CUDA GPU is available; use 'auto'")
    return torch.device(name)


def build_model(config: Config) -> ContextualDynamics:
    """The untrained model of ``config.method`` for ``config.env``."""
    spec = get_family(config.env)
    return ContextualDynamics(spec.obs_dim, spec.act_dim, config.model, get_method(config.method))


def action_bounds(env_name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(low [da], high [da])`` of a family's action space."""
    env = make(env_name)
    try:
        return env.action_space.low.copy(), env.action_space.high.copy()
    finally:
        env.close()


def make_agent(model: ContextualDynamics, config: Config, seed: int) -> MPCAgent:
    """An MPC agent that plans with ``model`` and the family's known reward."""
    low, high = action_bounds(config.env)
    return MPCAgent(model, get_family(config.env).reward_fn, low, high, config.planner, seed=seed)


# ---------------------------------------------------------------------- the losses of one step
def compute_losses(
    model: ContextualDynamics,
    batch: Batch,
    method: MethodSpec,
    config: Config,
    generator: torch.Generator | None = None,
    warmup: bool = False,
) -> dict[str, Tensor]:
    """All loss terms of one batch, and their weighted sum under ``"total"``.

    ``warmup`` (TMCL only): every head learns from every segment instead of the winner only.
    """
    z = model.encode(batch.history)  # [B, dz] or None
    # The future segment: each context predicts its sample's M transitions t ... t+M-1, one
    # step each from the true states (Algorithm 1's tau_{t:M}). With M = 1 these are the
    # batch's own transitions and every line below is the one-step objective.
    m = batch.future_length
    obs, act, next_obs = batch.future_rows()  # [B*M, .]
    # [B*M, dz]; with M = 1, z itself, so that the autograd graph (and the order in which z's
    # gradients are summed) is exactly the one-step objective's.
    z_rows = z if z is None or m == 1 else z.repeat_interleave(m, dim=0)
    target = model.target(obs, next_obs)  # [B*M, ds]
    terms: dict[str, Tensor] = {}
    if method.n_heads > 1:
        # Multiple-choice learning: segments = the samples of one trajectory in the batch.
        mean_all, log_var_all = model.forward_all(obs, act, z_rows)
        segments = batch.traj.repeat_interleave(m, dim=0)
        terms["nll"] = tmcl_loss(mean_all, log_var_all, target, segments, warmup)[0]
    else:
        mean, log_var = model(obs, act, z_rows)  # [E, B*M, ds]
        terms["nll"] = gaussian_nll(mean, log_var, target.unsqueeze(0).expand_as(mean))
    # PETS adds its regulariser to the NLL summed over members; ours is averaged, hence / E.
    terms["reg"] = model.dynamics.regularization() / model.ensemble_size

    needs_d = method.relation == "intervention" or method.dist != "none"
    if needs_d:
        # The intervention's states: the B*M future transitions (or a random subset of them).
        s_obs, s_act, s_next = obs, act, next_obs
        if config.acde_states is not None and config.acde_states < len(s_obs):
            pick = torch.randperm(len(s_obs), generator=generator, device=s_obs.device)
            pick = pick[: config.acde_states]
            s_obs, s_act, s_next = s_obs[pick], s_act[pick], s_next[pick]
        members = None
        if config.acde_members is not None and config.acde_members < model.ensemble_size:
            members = torch.randperm(model.ensemble_size, generator=generator, device=obs.device)
            members = members[: config.acde_members]
        # [E', S, B, ds]: every state under every context, for the members in use. Only the
        # dist loss needs its gradient.
        with torch.set_grad_enabled(torch.is_grad_enabled() and method.dist != "none"):
            mu = model.pairwise_mean(s_obs, s_act, z, members)

    same_traj = batch.same_trajectory()
    d_w = None  # the B x B ACDE behind the weights w: no gradient (w is a constant target)
    if method.relation == "intervention":
        with torch.no_grad():
            # Per member [E, B, B], then averaged: the distance as the ensemble sees it.
            d_w = pairwise_l1(mu).mean(dim=0)
            if method.backward_in_weights:
                d_back = model.backward_pairwise_mean(s_next, s_act, z, members)
                d_back = pairwise_l1(d_back)
                d_w = 0.5 * (d_w + d_back.mean(dim=0))
    d_dist = None  # the ACDE with gradient, at the pairs the dist loss uses only
    if method.dist != "none":
        same = same_traj if method.dist == "trajectory" else batch.same_environment()
        rows, cols = torch.nonzero(
            same & ~torch.eye(len(same), dtype=torch.bool, device=same.device), as_tuple=True
        )
        d_pairs = pairwise_l1_at(mu, rows, cols).mean(dim=0)  # [P]
        d_dist = torch.zeros(same.shape, dtype=d_pairs.dtype, device=d_pairs.device)
        d_dist = d_dist.index_put((rows, cols), d_pairs)

    if method.relation != "none":
        logits = model.head.pairwise_logits(z)
        if method.relation == "intervention":
            terms["relation"] = relation_loss(
                logits, same_traj, similarity_weights(d_w, config.beta)
            )
        elif method.relation == "trajectory":
            terms["relation"] = relation_loss(logits, same_traj)
        else:  # true_label: the oracle knows which samples share an environment
            terms["relation"] = relation_loss(logits, batch.same_environment())
    if method.dist != "none":
        terms["dist"] = dist_loss(d_dist, same)
    if model.backward_model is not None:
        x_back = model._expand(model.model_input(next_obs, act))
        b_mean, b_log_var = model.backward_model(x_back, model._expand(z_rows))
        terms["backward"] = gaussian_nll(b_mean, b_log_var, -target.unsqueeze(0).expand_as(b_mean))

    weights = {
        "nll": 1.0,
        "reg": 1.0,
        "relation": config.relation_weight,
        "dist": config.dist_weight,
        "backward": method.backward_weight,
    }
    terms["total"] = sum(weights[k] * v for k, v in terms.items())
    if d_w is not None:
        off = ~torch.eye(len(d_w), dtype=torch.bool, device=d_w.device)
        terms["acde_all"] = d_w[off].mean()  # diagnostic only: not in the total
    return terms


def _check_finite(terms: dict[str, Tensor], where: str) -> None:
    for name, value in terms.items():
        v = float(value.detach())
        if not math.isfinite(v):
            raise FloatingPointError(
                f"{where}: loss term '{name}' is {v}. Try a smaller lr, grad_clip, or check the "
                "data for non-finite observations."
            )


# ---------------------------------------------------------------------- the run folder
class _RunWriter:
    """Writes a run folder as training goes, so a crash loses at most one iteration.

    Every file is written whole to a temporary name and moved into place
    (:func:`ria_core.files.atomic_write`): ``losses.csv`` and ``curve.csv`` are rewritten after
    each row rather than appended to, so no reader ever sees half a row.
    """

    def __init__(self, run_dir: Path | None, config: Config) -> None:
        self.run_dir = run_dir
        self._losses: list[dict[str, float]] = []
        if run_dir is None:
            return
        run_dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(run_dir / "config.json", config.to_dict())

    def curve(self, rows: list[dict[str, float]]) -> None:
        if self.run_dir is not None and rows:
            from ria_core.curve import CURVE_COLUMNS

            _write_csv(self.run_dir / "curve.csv", list(CURVE_COLUMNS), rows)

    def epoch(self, row: dict[str, float]) -> None:
        if self.run_dir is not None:
            self._losses.append(row)
            columns = ["iteration", "epoch", "steps", *LOSS_TERMS]
            _write_csv(self.run_dir / "losses.csv", columns, self._losses)

    def checkpoint(self, model: ContextualDynamics, dataset: TransitionDataset) -> None:
        if self.run_dir is not None:
            model.save(self.run_dir / "model.pt")  # both saves are atomic
            dataset.save(self.run_dir / "data.npz")

    def finish(self, info: dict[str, Any]) -> None:
        if self.run_dir is not None:
            write_json_atomic(self.run_dir / "train.json", info)


def _write_csv(path: Path, columns: list[str], rows: list[dict[str, float]]) -> None:
    with atomic_write(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


# ---------------------------------------------------------------------- Algorithm 1
def train(
    config: Config,
    run_dir: str | Path | None = None,
    progress: bool = True,
) -> TrainResult:
    """Run Algorithm 1 for ``config`` and return the trained model with its data.

    Iteration 0 collects with random actions; later iterations with the MPC agent (or random
    actions again when ``config.collect == "random"``). After each collection the model trains
    ``config.epochs_per_iteration`` epochs over all data so far, with no re-initialisation.
    """
    config.validate()
    start = time.perf_counter()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator(device=device).manual_seed(config.seed)
    method = get_method(config.method)
    spec = get_family(config.env)
    run_dir = None if run_dir is None else Path(run_dir)
    writer = _RunWriter(run_dir, config)

    model = build_model(config).to(device)
    dataset = TransitionDataset(history_len=config.model.history_len)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(params, lr=config.lr)
    sampler = SegmentSampler(
        dataset, config.batch_size, config.segments_per_trajectory, rng, config.future_length
    )
    low, high = action_bounds(config.env)
    result = TrainResult(model=model, dataset=dataset, config=config, run_dir=run_dir)
    probe, probe_epochs = None, set()
    if config.curve_points > 0:
        from ria_core.curve import LearningCurve, curve_epochs

        probe = LearningCurve(config, uses_context=method.uses_context)
        total_epochs = config.iterations * config.epochs_per_iteration
        probe_epochs = set(curve_epochs(total_epochs, config.curve_points))
    total_steps = 0

    bar = tqdm(range(config.iterations), desc=f"{config.method}/{config.env}", disable=not progress)
    for it in bar:
        t0 = time.perf_counter()
        model.eval()
        if it == 0 or config.collect == "random":
            policy = RandomPolicy(low, high, seed=config.seed * 1000 + it)
        else:
            policy = make_agent(model, config, seed=config.seed * 1000 + it)
        new = collect(
            config.env,
            "train",
            config.episodes_per_iteration,
            policy,
            seed=config.seed * 1000 + it,
            history_len=config.model.history_len,
        )
        dataset.add(new)
        t_collect = time.perf_counter() - t0
        model.fit_normalizers(dataset)
        if probe is not None and it == 0:
            result.curve.append(probe(model, 0))  # the untrained model, for the curve's start

        model.train()
        t1 = time.perf_counter()
        for epoch in range(config.epochs_per_iteration):
            sums = dict.fromkeys(LOSS_TERMS, 0.0)  # a term a method lacks stays 0
            steps = 0
            for index in sampler.epoch(config.max_steps_per_epoch, config.steps_per_epoch):
                batch = dataset.batch(index, device=device, future_length=config.future_length)
                warmup = it < config.tmcl_warmup_iterations
                terms = compute_losses(model, batch, method, config, generator, warmup)
                _check_finite(terms, f"iteration {it}, epoch {epoch}, step {steps}")
                optimizer.zero_grad(set_to_none=True)
                terms["total"].backward()
                if config.grad_clip is not None:
                    torch.nn.utils.clip_grad_norm_(params, config.grad_clip)
                optimizer.step()
                for k, v in terms.items():
                    sums[k] += float(v.detach())
                steps += 1
            total_steps += steps
            row = {"iteration": it, "epoch": epoch, "steps": steps}
            row.update({k: sums[k] / steps for k in LOSS_TERMS})
            result.losses.append(row)
            writer.epoch(row)
            if it * config.epochs_per_iteration + epoch in probe_epochs:
                result.curve.append(probe(model, total_steps))
                writer.curve(result.curve)
        model.eval()
        writer.checkpoint(model, dataset)
        it_row = {
            "iteration": it,
            "episodes": len(new),
            "transitions": len(dataset),
            "collect_return": float(np.mean([t.episode_return for t in new])),
            "collect_seconds": t_collect,
            "train_seconds": time.perf_counter() - t1,
        }
        result.iterations.append(it_row)
        bar.set_postfix(
            loss=f"{result.losses[-1]['total']:.3f}", ret=f"{it_row['collect_return']:.0f}"
        )

    result.wall_time = time.perf_counter() - start
    writer.finish(
        {"wall_time": result.wall_time, "iterations": result.iterations, "spec": spec.name}
    )
    return result


def load_run(run_dir: str | Path) -> TrainResult:
    """Reload a run folder written by :func:`train` (model, data, config, loss log).

    Runs no code from the folder's files. A missing file raises :class:`FileNotFoundError`, a
    truncated or corrupted one :class:`ria_core.files.DamagedRunError`; both say which file.
    """
    run_dir = Path(run_dir)
    missing = [n for n in ("config.json", "model.pt", "data.npz") if not (run_dir / n).exists()]
    if missing:
        raise FileNotFoundError(f"{run_dir} is not a complete run folder: missing {missing}")
    config = read_config(run_dir / "config.json")
    model = ContextualDynamics.load(run_dir / "model.pt")
    model.eval()
    if model.method.name != config.method:
        raise ValueError(
            f"{run_dir}: model.pt holds a '{model.method.name}' model but config.json says "
            f"'{config.method}'"
        )
    spec = get_family(config.env)
    if (model.obs_dim, model.act_dim) != (spec.obs_dim, spec.act_dim):
        raise ValueError(
            f"{run_dir}: model.pt was trained on another family (obs {model.obs_dim}, act "
            f"{model.act_dim}) but config.json says '{config.env}' (obs {spec.obs_dim}, act "
            f"{spec.act_dim})"
        )
    dataset = TransitionDataset.load(run_dir / "data.npz")
    info = read_json(run_dir / "train.json") if (run_dir / "train.json").exists() else {}
    if not isinstance(info, dict):
        raise DamagedRunError(run_dir / "train.json", "not a train.json (no JSON object)")
    return TrainResult(
        model=model,
        dataset=dataset,
        config=config,
        run_dir=run_dir,
        losses=read_table(run_dir / "losses.csv"),
        iterations=info.get("iterations", []),
        wall_time=info.get("wall_time", 0.0),
        curve=read_table(run_dir / "curve.csv"),
    )


def read_config(path: str | Path) -> Config:
    """The :class:`Config` stored in a run's ``config.json``.

    :class:`ria_core.files.DamagedRunError` when the file is not whole JSON or not a config.
    """
    data = read_json(path)
    try:
        return Config.from_dict(data)
    except (TypeError, ValueError, AttributeError) as err:
        raise DamagedRunError(path, f"not a run config ({err})") from None
