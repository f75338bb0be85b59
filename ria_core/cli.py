"""The ``ria`` command line.

    ria envs                                   list the dynamics families
    ria train --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria run   --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria evaluate runs/NAME                     re-evaluate a saved run
    ria sweep --envs pendulum --methods ria,no_intervention --seeds 0,1,2 --out results/X
    ria analyse runs/NAME                      clustering scores, probes and figures
    ria report results/X                       tables, paired comparisons, learning curves

Every command prints ``--help``. Output folders are never overwritten without ``--force``.
A damaged file of a run folder gives one line, ``error: FILE: PROBLEM; REMEDY``, not a
traceback; ``ria sweep`` redoes such a run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ria_core.config import SCALES, Config


def _cmd_envs(args: argparse.Namespace) -> int:
    from ria_core.envs import families

    rows = []
    for name, spec in families().items():
        rows.append(
            (
                name,
                str(spec.obs_dim),
                str(spec.act_dim),
                str(spec.episode_length),
                str(len(spec.settings("train"))),
                str(len(spec.settings("test"))),
                ", ".join(spec.param_names),
            )
        )
    header = ("family", "obs", "act", "T", "train", "test", "parameters")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
    return 0


def _prepare_out(out: Path, config: Config, force: bool) -> None:
    from ria_core.runs import prepare_run_dir

    try:
        prepare_run_dir(out, config, force)
    except FileExistsError as err:
        raise SystemExit(f"error: {err}") from None


def _config_from_args(args: argparse.Namespace) -> Config:
    overrides = {"env": args.env, "method": args.method, "seed": args.seed}
    if getattr(args, "device", None):
        overrides["device"] = args.device
    try:
        return Config.for_scale(args.scale, **overrides)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold the run folder's lock (see ``ria_core.runs.run_lock``), or exit with an error."""
    from ria_core.runs import run_lock

    with run_lock(out, wait=False) as held:
        if not held:
            raise SystemExit(f"error: another process is writing {out}; wait for it to finish")
        yield


def _cmd_train(args: argparse.Namespace) -> int:
    from ria_core.training import train

    config = _config_from_args(args)
    out = Path(args.out)
    with _locked(out):
        _prepare_out(out, config, args.force)
        result = train(config, run_dir=out, progress=not args.quiet)
    print(f"trained {config.method} on {config.env} in {result.wall_time:.1f} s -> {out}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from ria_core.runs import evaluate_run
    from ria_core.training import train

    config = _config_from_args(args)
    out = Path(args.out)
    with _locked(out):
        _prepare_out(out, config, args.force)
        result = train(config, run_dir=out, progress=not args.quiet)
        metrics = evaluate_run(result, progress=not args.quiet)  # metrics.json last
    _print_metrics(metrics)
    print(f"-> {out / 'metrics.json'}")
    return 0


def _print_metrics(metrics: dict) -> None:
    ret = metrics["test_return"]
    err = metrics["prediction_error"]
    returns = (
        "no returns (eval_returns=False)"
        if ret is None
        else f"test return {ret['mean']:.1f} +- {ret['std']:.1f} over {ret['episodes']} episodes"
    )
    print(
        f"{metrics['method']} on {metrics['env']} (seed {metrics['seed']}): {returns}; "
        f"one-step MSE test {err['test']:.4g}, train {err['train']:.4g}"
    )


def _load(run_dir: str):
    from ria_core.training import load_run

    try:
        return load_run(run_dir)
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ria_core.runs import evaluate_run

    metrics = evaluate_run(_load(args.run_dir), progress=not args.quiet)
    _print_metrics(metrics)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    from ria_core.analysis.report import FILES, analyse_run

    result = _load(args.run_dir)
    if not result.model.method.uses_context:
        raise SystemExit(f"error: method {result.config.method!r} learns no context to analyse")
    report = analyse_run(result, seed=args.seed)
    scores = report["clustering"]["both"]
    print(
        f"{result.config.method}: ARI {scores['ari']:.3f}, v-measure {scores['v_measure']:.3f}; "
        f"wrote {', '.join(FILES)} into {result.run_dir}"
    )
    return 0


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _parse_overrides(items: list[str]) -> dict:
    """``["future_length=1", "model.head=symmetric"]`` -> ``{"future_length": 1, "model":
    {"head": "symmetric"}}``; values are read as JSON when they parse, else as strings."""
    import json

    out: dict = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"error: --set needs KEY=VALUE, got {item!r}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ria_core.sweep import sweep

    try:
        rows = sweep(
            overrides=_parse_overrides(args.set),
            envs=_split(args.envs),
            methods=_split(args.methods),
            seeds=[int(s) for s in _split(args.seeds)],
            scale=args.scale,
            out=Path(args.out),
            jobs=args.jobs,
            force=args.force,
            analyse=not args.no_analyse,
        )
    except (ValueError, FileExistsError) as err:
        raise SystemExit(f"error: {err}") from None
    for row in rows:
        print(f"{row['status']:>8}  {row['run_dir']}")
        if "damaged" in row:
            print(f"          (redone: {row['damaged']})")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from ria_core.report import format_report, write_curves

    try:
        text = format_report(args.folder)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    print(text)
    paths = write_curves(args.folder)
    for path in paths:
        print(f"wrote {path}")
    if not paths:
        print("no learning curves to plot (runs record them with curve_points > 0)")
    return 0


def _add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env", default="pendulum", help="dynamics family (see `ria envs`)")
    p.add_argument("--method", default="ria", help="method (ria, no_intervention, true_label, ...)")
    p.add_argument(
        "--scale", default=None, choices=SCALES, help="problem size (default: RIA_SCALE)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="run folder to write")
    p.add_argument("--device", choices=("cpu", "cuda", "auto"), default=None)
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ria",
        description="Relational Intervention Approach (Guo, Gong, Tao, ICLR 2022): "
        "train, plan, evaluate and analyse.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("envs", help="list the dynamics families and their settings")
    p.set_defaults(func=_cmd_envs)
    p = sub.add_parser("train", help="run Algorithm 1 (collect + train) and save a run folder")
    _add_run_args(p)
    p.set_defaults(func=_cmd_train)
    p = sub.add_parser("run", help="train with MPC collection, then evaluate (metrics.json)")
    _add_run_args(p)
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("evaluate", help="re-evaluate a saved run folder")
    p.add_argument("run_dir")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_evaluate)
    p = sub.add_parser("analyse", help="clustering scores, probes and figures of a run's z_hat")
    p.add_argument("run_dir")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_analyse)
    p = sub.add_parser("sweep", help="run methods x seeds x families; skips completed runs")
    p.add_argument("--envs", default="pendulum", help="comma-separated families")
    p.add_argument("--methods", default="ria,no_intervention,true_label")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--scale", default=None, choices=SCALES)
    p.add_argument("--out", required=True, help="folder that holds one sub-folder per run")
    p.add_argument("--jobs", type=int, default=1, help="runs in parallel (joblib)")
    p.add_argument("--force", action="store_true", help="redo runs whose config differs")
    p.add_argument("--no-analyse", action="store_true", help="skip `ria analyse` of each run")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a Config field in every run (repeatable; nested: model.z_dim=5)",
    )
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("report", help="tables beside the paper's, paired comparisons, curves")
    p.add_argument("folder", help="results folder of `ria sweep` (ENV/METHOD/seedN/ runs)")
    p.set_defaults(func=_cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
