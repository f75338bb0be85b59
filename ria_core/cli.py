"""The ``ria`` command line.

    ria envs                                   list the dynamics families
    ria train --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria run   --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria evaluate runs/NAME                     re-evaluate a saved run
    ria sweep --envs pendulum --methods ria,no_intervention --seeds 0,1,2 --out results/X
    ria sweep ... --jobs 2 | --cluster local:4 | --cluster tcp://HOST:8786   where runs run
    ria analyse runs/NAME                      clustering scores, probes and figures
    ria report results/X                       tables, paired comparisons, learning curves

Every command prints ``--help``. Output folders are never overwritten without ``--force``.
A damaged file of a run folder gives one line, ``error: FILE: PROBLEM; REMEDY``, not a
traceback; ``ria sweep`` redoes such a run. A bad argument gives one line too, before any
work starts, naming the value and what is allowed: ``ria train: error: argument --seed: '-1'
is not a seed; allowed: a whole number from 0 to 4294967295`` (exit status 2), or ``error:
...`` for a check that needs more than the argument itself, such as a ``--set`` value that the
config refuses (exit status 1).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

from ria_core.config import MAX_SEED, SCALES, Config

# Config fields that `ria sweep` sets for each run from its own arguments, so --set may not.
_SWEEP_SETS = {
    "env": "--envs",
    "method": "--methods",
    "seed": "--seeds",
    "scale": "--scale",
}


class _UsageError(SystemExit):
    """A bad command line: its text is the one line printed, its exit status 2 (as argparse)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line (no usage block) and raised, not printed, so that
    :func:`main` prints each error once, whoever raised it."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{self.prog}: error: {message} (see `{self.prog} --help`)")


# ---------------------------------------------------------------------- argument types
def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a seed; allowed: a whole number from 0 to {MAX_SEED}"
        )
    return value


def _seeds(text: str) -> list[int]:
    seeds = [_seed(t) for t in _split(text)]
    if not seeds:
        raise argparse.ArgumentTypeError(f"{text!r} names no seed; allowed: e.g. 0,1,2")
    _no_repeats(seeds, "seed", text)
    return seeds


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number of jobs; allowed: a whole number >= 1"
        )
    return value


def _cluster(text: str) -> str:
    from ria_core.sweep import parse_cluster

    try:
        parse_cluster(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _known_envs() -> list[str]:
    from ria_core.envs import families

    return sorted(families())


def _known_methods() -> list[str]:
    from ria_core.methods import METHODS

    return list(METHODS)


def _name(kind: str, known: Callable[[], list[str]]) -> Callable[[str], str]:
    """An argument type: one name out of ``known()``."""

    def parse(text: str) -> str:
        allowed = known()
        if text not in allowed:
            raise argparse.ArgumentTypeError(
                f"unknown {kind} {text!r}; allowed: {', '.join(allowed)}"
            )
        return text

    return parse


def _names(kind: str, known: Callable[[], list[str]]) -> Callable[[str], list[str]]:
    """An argument type: a comma-separated list of distinct names out of ``known()``."""
    one = _name(kind, known)

    def parse(text: str) -> list[str]:
        names = [one(t) for t in _split(text)]
        if not names:
            raise argparse.ArgumentTypeError(
                f"{text!r} names no {kind}; allowed: comma-separated names from "
                f"{', '.join(known())}"
            )
        _no_repeats(names, kind, text)
        return names

    return parse


def _no_repeats(items: list, kind: str, text: str) -> None:
    seen = set()
    for item in items:
        if item in seen:
            raise argparse.ArgumentTypeError(f"{kind} {item!r} appears twice in {text!r}")
        seen.add(item)


def _out_folder(text: str) -> str:
    """A folder to write: not empty, not a file, inside folders that can be created."""
    if not text.strip():
        raise argparse.ArgumentTypeError("'' is not a folder; allowed: a folder path")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise argparse.ArgumentTypeError(f"{text!r} lies inside {str(parent)!r}, a file")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise argparse.ArgumentTypeError(
                    f"{text!r} cannot be created: {str(parent)!r} is not writable"
                )
            break
    return text


def _run_folder(text: str) -> str:
    """An existing folder (whether it holds a whole run is checked when it is loaded)."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"no run folder {text!r}")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a run folder")
    return text


def _results_folder(text: str) -> str:
    """A results folder; a missing one is reported by ``format_report`` ("no runs in ...")."""
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a results folder")
    return text


def _assignment(text: str) -> tuple[list[str], object]:
    """``KEY=VALUE`` of ``--set``: the key's dotted parts and the value, read as JSON when it
    parses, else as a string. Whether the key and value suit a Config is checked later."""
    key, sep, value_text = text.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(p.strip() for p in parts):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not KEY=VALUE; allowed: e.g. future_length=1 or model.z_dim=5"
        )
    try:
        value = json.loads(value_text)
    except json.JSONDecodeError:
        value = value_text
    return [p.strip() for p in parts], value


def _check_device(config: Config) -> None:
    from ria_core.training import resolve_device

    try:
        resolve_device(config.device)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None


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
        config = Config.for_scale(args.scale, **overrides)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    _check_device(config)
    return config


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


def _parse_overrides(items: list[tuple[list[str], object]]) -> dict:
    """``[(["future_length"], 1), (["model", "head"], "symmetric")]`` (``--set`` read by
    :func:`_assignment`) -> ``{"future_length": 1, "model": {"head": "symmetric"}}``."""
    out: dict = {}
    for parts, value in items:
        key = ".".join(parts)
        if parts[0] in _SWEEP_SETS:
            flag = _SWEEP_SETS[parts[0]]
            raise SystemExit(f"error: --set {key}=...: a sweep sets {parts[0]} with {flag}")
        *parents, leaf = parts
        node = out
        for i, p in enumerate(parents):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                owner = ".".join(parts[: i + 1])
                raise SystemExit(f"error: --set {key}=... conflicts with --set {owner}=...")
        if isinstance(node.get(leaf), dict):
            raise SystemExit(f"error: --set {key}=... conflicts with --set {key}.FIELD=...")
        node[leaf] = value
    return out


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ria_core.sweep import ClusterError, sweep

    overrides = _parse_overrides(args.set)
    # sweep() builds (and so checks) every config before its first run; checking one config
    # here first names the culprit: the scale (RIA_SCALE when --scale is not given), then the
    # --set overrides, then the device.
    first = {"env": args.envs[0], "method": args.methods[0], "seed": args.seeds[0]}
    try:
        Config.for_scale(args.scale, **first)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    try:
        config = Config.for_scale(args.scale, **first, **overrides)
    except ValueError as err:
        raise SystemExit(f"error: --set: {err}") from None
    _check_device(config)
    try:
        rows = sweep(
            overrides=overrides,
            envs=args.envs,
            methods=args.methods,
            seeds=args.seeds,
            scale=args.scale,
            out=Path(args.out),
            jobs=args.jobs,
            force=args.force,
            analyse=not args.no_analyse,
            cluster=args.cluster,
        )
    except (ValueError, FileExistsError, ClusterError) as err:
        raise SystemExit(f"error: {err}") from None
    for row in rows:
        print(f"{row['status']:>8}  {row['run_dir']}")
        if "damaged" in row:
            print(f"          (redone: {row['damaged']})")
    lost = sum(row["status"] == "lost" for row in rows)
    if lost:
        raise SystemExit(
            f"error: {lost} run(s) lost with the Dask workers that ran them; run the same "
            "sweep again to redo them"
        )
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
    p.add_argument(
        "--env",
        type=_name("env", _known_envs),
        default="pendulum",
        help="dynamics family (see `ria envs`)",
    )
    p.add_argument(
        "--method",
        type=_name("method", _known_methods),
        default="ria",
        help="method (ria, no_intervention, true_label, ...)",
    )
    p.add_argument(
        "--scale",
        default=None,
        choices=SCALES,
        help="problem size (default: RIA_SCALE)",
    )
    p.add_argument("--seed", type=_seed, default=0, help=f"0 to {MAX_SEED}")
    p.add_argument("--out", type=_out_folder, required=True, help="run folder to write")
    p.add_argument("--device", choices=("cpu", "cuda", "auto"), default=None)
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def build_parser() -> argparse.ArgumentParser:
    # The parser of `ria` and its subcommands; how its errors end: see main().
    parser = _Parser(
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
    p.add_argument("run_dir", type=_run_folder)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_evaluate)
    p = sub.add_parser("analyse", help="clustering scores, probes and figures of a run's z_hat")
    p.add_argument("run_dir", type=_run_folder)
    p.add_argument("--seed", type=_seed, default=0, help=f"0 to {MAX_SEED}")
    p.set_defaults(func=_cmd_analyse)
    p = sub.add_parser("sweep", help="run methods x seeds x families; skips completed runs")
    p.add_argument(
        "--envs",
        type=_names("env", _known_envs),
        default="pendulum",
        help="comma-separated families",
    )
    p.add_argument(
        "--methods",
        type=_names("method", _known_methods),
        default="ria,no_intervention,true_label",
        help="comma-separated methods",
    )
    p.add_argument(
        "--seeds",
        type=_seeds,
        default="0,1,2",
        help=f"comma-separated, 0 to {MAX_SEED}",
    )
    p.add_argument("--scale", default=None, choices=SCALES)
    p.add_argument(
        "--out",
        type=_out_folder,
        required=True,
        help="folder that holds one sub-folder per run",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--jobs", type=_jobs, default=1, help="runs in parallel on this machine (joblib), >= 1"
    )
    where.add_argument(
        "--cluster",
        type=_cluster,
        default=None,
        metavar="local[:N]|tcp://HOST:PORT",
        help="run on a Dask cluster: a LocalCluster of N worker processes (default: one per "
        "core), or the scheduler at an address (needs the cluster extra)",
    )
    p.add_argument("--force", action="store_true", help="redo runs whose config differs")
    p.add_argument("--no-analyse", action="store_true", help="skip `ria analyse` of each run")
    p.add_argument(
        "--set",
        action="append",
        type=_assignment,
        default=[],
        metavar="KEY=VALUE",
        help="override a Config field in every run (repeatable; nested: model.z_dim=5)",
    )
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("report", help="tables beside the paper's, paired comparisons, curves")
    p.add_argument(
        "folder",
        type=_results_folder,
        help="results folder of `ria sweep` (ENV/METHOD/seedN/ runs)",
    )
    p.set_defaults(func=_cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``ria`` with the arguments ``argv`` (default: the command line); return 0.

    A bad argument, and any check that fails before work starts, ends in SystemExit after one
    line on stderr that names the value and what is allowed: ``ria CMD: error: ...`` for the
    command line itself (exit status 2), ``error: ...`` otherwise (exit status 1). The line is
    also the SystemExit's text, ``str(exit)``.
    """
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except SystemExit as exit_:
        if isinstance(exit_.code, str):  # our one-line errors; --help exits with 0 instead
            print(exit_.code, file=sys.stderr)
            exit_.code = 2 if isinstance(exit_, _UsageError) else 1
        raise


if __name__ == "__main__":
    sys.exit(main())
