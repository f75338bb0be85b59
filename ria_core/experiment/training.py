"""Algorithm 1 of the paper: iterations of (collect episodes, then train on all data so far).

One trainer serves every method; :class:`ria_core.method.methods.MethodSpec` switches loss terms on
and off. Each gradient step (the inner loop of Algorithm 1) takes one Adam step on the weighted sum
of the paper's loss terms on one batch, :func:`ria_core.method.objective.compute_losses` (one
function per term there: prediction eq. 1, relation eq. 2 / 6, dist, backward).

With ``config.curve_points``, the run also records a learning curve (``ria_core.experiment.curve``):
clustering and prediction errors after evenly spaced epochs, in ``curve.csv``.

The run folder (when given) is written as training goes, in the format of
:mod:`ria_core.experiment.run_folder` (which also reads it back:
:func:`~ria_core.experiment.run_folder.load_run`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor
from tqdm.auto import tqdm

from ria_core.envs import get_family
from ria_core.experiment.curve import LearningCurve, curve_epochs
from ria_core.experiment.run_folder import RunWriter, TrainResult
from ria_core.experiment.shared_data import shared_trajectories
from ria_core.method.config import Config
from ria_core.method.data import SegmentSampler, TransitionDataset
from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.factory import build_model, make_agent, resolve_device
from ria_core.method.methods import get_method
from ria_core.method.objective import LOSS_TERMS, compute_losses
from ria_core.method.rollout import RandomPolicy, collect


def use_tf32(device: torch.device) -> bool:
    """Let float32 matrix products and convolutions on ``device`` use TF32 where the card has
    it (CUDA compute capability 8.0 and later: Ampere, Hopper, ...); return whether they do.

    TF32 keeps float32's range with a 10-bit mantissa in the products (sums stay float32). It is
    a process-wide switch of torch, turned on here only for a CUDA device that has it; on a CPU
    nothing changes and the answer is False. ``metrics.json`` records the answer
    (``matmul_tf32``)."""
    if device.type != "cuda" or torch.cuda.get_device_capability(device)[0] < 8:
        return False
    torch.backends.cuda.matmul.allow_tf32 = True
    torch.backends.cudnn.allow_tf32 = True
    return True


def _check_finite(terms: dict[str, Tensor], where: str) -> None:
    for name, value in terms.items():
        v = float(value.detach())
        if not math.isfinite(v):
            raise FloatingPointError(
                f"{where}: loss term '{name}' is {v}. Try a smaller lr, grad_clip, or check the "
                "data for non-finite observations."
            )


# ---------------------------------------------------------------------- Algorithm 1
def train(
    config: Config,
    run_dir: str | Path | None = None,
    progress: bool = True,
    on_iteration: Callable[[int, ContextualDynamics], dict[str, Any]] | None = None,
) -> TrainResult:
    """Run Algorithm 1 for ``config`` and return the trained model with its data.

    Iteration 0 collects with random actions; later iterations with the MPC agent (or random
    actions again when ``config.collect == "random"``). After each collection the model trains
    ``config.epochs_per_iteration`` epochs over all data so far, with no re-initialisation.

    ``on_iteration(iteration, model)``, when given, is called after each iteration's training
    (the model in eval mode); what it returns is added to that iteration's row of
    ``result.iterations`` (and ``train.json``). :class:`ria_core.experiment.evaluation.ReturnCurve`
    is one: the test return after every iteration. It must not draw from the trainer's random
    streams (the planner has its own generator), so that it does not change the training.
    """
    config.validate()
    start = time.perf_counter()
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    use_tf32(device)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator(device=device).manual_seed(config.seed)
    method = get_method(config.method)
    spec = get_family(config.env)
    run_dir = None if run_dir is None else Path(run_dir)
    writer = RunWriter(run_dir, config)

    model = build_model(config).to(device)
    dataset = TransitionDataset(history_len=config.model.history_len)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(params, lr=config.lr)
    sampler = SegmentSampler(
        dataset, config.batch_size, config.segments_per_trajectory, rng, config.future_length
    )
    low, high = spec.action_bounds()
    result = TrainResult(model=model, dataset=dataset, config=config, run_dir=run_dir)
    probe, probe_epochs = None, set()
    if config.curve_points > 0:
        probe = LearningCurve(config, uses_context=method.uses_context)
        total_epochs = config.iterations * config.epochs_per_iteration
        probe_epochs = set(curve_epochs(total_epochs, config.curve_points))
    total_steps = 0

    bar = tqdm(range(config.iterations), desc=f"{config.method}/{config.env}", disable=not progress)
    for it in bar:
        t0 = time.perf_counter()
        model.eval()
        if config.collect == "shared":
            # The shared-data protocol: no collection of the method's own; the seed's one
            # dataset, the same for every method (config.validate: one iteration).
            new = shared_trajectories(config)
        else:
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
                terms = compute_losses(model, batch, method, config, generator, iteration=it)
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
        if on_iteration is not None:
            it_row.update(on_iteration(it, model))
        result.iterations.append(it_row)
        writer.iteration(result.iterations)
        bar.set_postfix(
            loss=f"{result.losses[-1]['total']:.3f}", ret=f"{it_row['collect_return']:.0f}"
        )

    result.wall_time = time.perf_counter() - start
    writer.finish(
        {"wall_time": result.wall_time, "iterations": result.iterations, "spec": spec.name}
    )
    return result
