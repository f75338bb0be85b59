"""The ``ria`` command line.

    ria envs                                   list the dynamics families
    ria train --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria run   --env pendulum --method ria --scale book --seed 0 --out runs/NAME
    ria evaluate runs/NAME                     re-evaluate a saved run
    ria sweep --envs pendulum --methods ria,no_intervention --seeds 0,1,2 --out results/X
    ria sweep ... --jobs 2 | --cluster local:4 | --cluster tcp://HOST:8786   where runs run
    ria analyse runs/NAME                      clustering scores, probes and figures
    ria report results/X                       tables, paired comparisons, learning curves

Every command prints ``--help``. ``ria train``, ``ria run`` and ``ria sweep`` take an option for
every knob of :class:`~ria_core.method.config.Config` and its nested configs, made from the
dataclasses' fields and documented by their docstrings: ``ria train --scale book --beta 0.3
--model.z-dim 5 --planner.cem.population 64``. ``--scale`` picks the preset; an option given
overrides the preset's value, one not given keeps it, in every run of a sweep too. Output
folders are never overwritten without ``--force``.
A damaged file of a run folder gives one line, ``error: FILE: PROBLEM; REMEDY``, not a
traceback; ``ria sweep`` redoes such a run. A bad argument gives one line too, before any
work starts, naming the value and what is allowed: ``ria train: error: argument --seed: '-1'
is not a seed; allowed: a whole number from 0 to 4294967295`` (exit status 2), or ``error:
...`` for a check that needs more than the argument itself, such as ``--beta -1`` or
``--batch-size 100 --segments-per-trajectory 8`` (exit status 1).

Why argparse and not tyro (CleanRL's choice, which makes the same options from the same
dataclasses): tried on this Config (tyro 1.0.17), a bad value gives a framed block of 5 to 15
lines (``--collect mpcc``, ``--model.z-dim abc``), ``none`` is not read as None
(``--acde-states none``: "no type matching {None}|INT"), and ``--model.z-dim 0`` or
``--seed -1`` pass, since the ranges are the config's checks, not the type's. This generator
keeps every error on one line naming the value and what is allowed, by the one checker of field
values that the config itself uses (:mod:`ria_core.hints`), and runs the config's own checks.

The commands import what they run (training, evaluation, analysis with matplotlib and
scikit-learn, Dask) inside their functions, so ``--help`` and argument errors answer without
loading them; every such import points down the layer order that ``lint-imports`` checks.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import json
import os
import re
import sys
import textwrap
import types
import typing
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from ria_core.hints import field_value
from ria_core.method.config import DEVICES, MAX_SEED, SCALES, Config

# Config fields that `ria sweep` sets for each run from its own arguments (--envs, --methods,
# --seeds, --scale), so it has no option of their own name.
_SWEEP_SETS = ("env", "method", "seed", "scale")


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
    from ria_core.experiment.sweep import parse_cluster

    try:
        parse_cluster(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _known_envs() -> list[str]:
    from ria_core.envs import families

    return sorted(families())


def _known_methods() -> list[str]:
    from ria_core.method.methods import METHODS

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


def _check_device(config: Config) -> None:
    from ria_core.method.factory import resolve_device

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
    from ria_core.experiment.runs import prepare_run_dir

    try:
        prepare_run_dir(out, config, force)
    except FileExistsError as err:
        raise SystemExit(f"error: {err}") from None


def _config_from_args(args: argparse.Namespace) -> Config:
    """The ``--scale`` preset with the Config options given on the command line applied."""
    try:
        config = Config.for_scale(args.scale, **_option_overrides(args))
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    _check_device(config)
    return config


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold the run folder's lock (see ``ria_core.experiment.runs.run_lock``), or exit with an
    error."""
    from ria_core.experiment.runs import run_lock

    with run_lock(out, wait=False) as held:
        if not held:
            raise SystemExit(f"error: another process is writing {out}; wait for it to finish")
        yield


def _cmd_train(args: argparse.Namespace) -> int:
    from ria_core.experiment.training import train

    config = _config_from_args(args)
    out = Path(args.out)
    with _locked(out):
        _prepare_out(out, config, args.force)
        result = train(config, run_dir=out, progress=not args.quiet)
    print(f"trained {config.method} on {config.env} in {result.wall_time:.1f} s -> {out}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from ria_core.experiment.runs import evaluate_run
    from ria_core.experiment.training import train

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


def _load(run_dir: str, device: str | None = None):
    from ria_core.experiment.run_folder import load_run

    try:
        return load_run(run_dir, device=device)
    except (FileNotFoundError, ValueError) as err:
        raise SystemExit(f"error: {err}") from None


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ria_core.experiment.runs import evaluate_run

    metrics = evaluate_run(_load(args.run_dir, args.device), progress=not args.quiet)
    _print_metrics(metrics)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    from ria_core.experiment.run_folder import ANALYSIS_FILES
    from ria_core.experiment.runs import analyse_run

    result = _load(args.run_dir, args.device)
    if not result.model.method.uses_context:
        raise SystemExit(f"error: method {result.config.method!r} learns no context to analyse")
    report = analyse_run(result, seed=args.seed)
    scores = report["clustering"]["both"]
    print(
        f"{result.config.method}: ARI {scores['ari']:.3f}, v-measure {scores['v_measure']:.3f}; "
        f"wrote {', '.join(ANALYSIS_FILES)} into {result.run_dir}"
    )
    return 0


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ria_core.experiment.sweep import ClusterError, sweep

    overrides = _option_overrides(args)
    # sweep() builds (and so checks) every config before its first run; checking one config
    # here first names the culprit: the scale (RIA_SCALE when --scale is not given), then the
    # Config options, then the device.
    first = {"env": args.envs[0], "method": args.methods[0], "seed": args.seeds[0]}
    try:
        Config.for_scale(args.scale, **first)
        config = Config.for_scale(args.scale, **first, **overrides)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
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
        print(f"{row['status']:>9}  {row['run_dir']}")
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
    from ria_core.experiment.report import format_report, write_curves, write_return_curves

    try:
        text = format_report(args.folder, interval=args.interval)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    print(text)
    if args.robustness:
        from ria_core.experiment.results import load_results
        from ria_core.experiment.robustness import write_robustness

        for env in sorted(load_results(args.folder)["env"].unique()):
            table, path = write_robustness(args.folder, env, rerun_folder=args.rerun)
            if table.empty:
                continue
            print(f"\n=== {env}: the paper-ranked verdicts under other readings ===")
            print(table.to_string(index=False))
            print(f"fragile: {int(table['fragile'].sum())} of {len(table)}")
            print(f"wrote {path}")
    paths = write_curves(args.folder)
    for path in paths + write_return_curves(args.folder):
        print(f"wrote {path}")
    if not paths:
        print("no learning curves to plot (runs record them with curve_points > 0)")
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from ria_core.experiment.verify import verify

    try:
        table, text = verify(
            args.folder, args.sample, seed=args.seed, threads=args.threads, rtol=args.rtol
        )
    except (ValueError, FileNotFoundError) as err:
        raise SystemExit(f"error: {err}") from None
    print(text)
    if args.record is not None:
        from ria_core.experiment.verify import record
        from ria_core.files import write_json_atomic

        write_json_atomic(args.record, record(table, args.threads, args.rtol), default=float)
        print(f"wrote {args.record}")
    return 0 if bool(table["same"].all()) else 1


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def _positive_int_or_zero(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def _add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scale",
        default=None,
        choices=SCALES,
        help="the preset every Config option starts from (default: RIA_SCALE)",
    )
    p.add_argument("--out", type=_out_folder, required=True, help="run folder to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_config_options(p)


def _add_reload_device(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--device",
        type=_name("device", lambda: list(DEVICES)),
        default=None,
        help=f"where the reloaded model runs: {' | '.join(DEVICES)} (default: the run's device)",
    )


# ---------------------------------------------------------------------- options from Config
# Config fields whose options read their value with a type of their own, for a message that
# lists what is allowed; every other field is read by its type hint (_field_reader).
_FIELD_TYPES: dict[str, Callable[[str], Any]] = {
    "env": _name("env", _known_envs),
    "method": _name("method", _known_methods),
    "seed": _seed,
    "device": _name("device", lambda: list(DEVICES)),
}
# Config fields no option sets: --scale picks the preset instead of setting the field.
_NOT_OPTIONS = {"scale"}


@functools.cache
def _field_docs(cls: type) -> dict[str, str]:
    """The docstring of each field of the dataclass ``cls`` (the string under the field in its
    source), on one line; empty when the source cannot be read."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body
    docs = {}
    for node, after in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            text = " ".join(after.value.value.split())
            # Sphinx markup read in a terminal: ``x`` and :func:`x` as `x`.
            docs[node.target.id] = re.sub(r"(:\w+:)?``?([^`]+)``?", r"`\2`", text)
    return docs


def _read_value(text: str, hint: Any) -> Any:
    """A command-line value as the Python value a field of type ``hint`` may hold: a string
    field takes the text; else ``none`` is None, a tuple field takes ``64,64`` (or ``[64, 64]``),
    and anything else is read as JSON when it parses (``5``, ``0.3``, ``true``), else as text.
    Whether the value suits the field is :func:`ria_core.hints.field_value`'s to say."""
    if hint is str:
        return text
    if text.strip().lower() in ("none", "null"):
        return None
    if typing.get_origin(hint) is tuple and not text.lstrip().startswith("["):
        return [_json_or_text(part) for part in _split(text)]
    return _json_or_text(text)


def _json_or_text(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _field_reader(cls: type, name: str, prefix: str) -> Callable[[str], Any]:
    """An argument type for the field ``name`` of ``cls`` (at ``prefix`` in a Config)."""
    hint = typing.get_type_hints(cls)[name]

    def read(text: str) -> Any:
        try:
            return field_value(cls, name, _read_value(text, hint), prefix)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    return read


def _metavar(hint: Any) -> str:
    """How a value of ``hint`` is written on the command line, for ``--help``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        parts = [_metavar(h) for h in args if h is not type(None)]
        return "|".join(parts + (["none"] if type(None) in args else []))
    if origin is typing.Literal:
        return "|".join(str(a) for a in args)
    if origin is tuple:
        return f"{_metavar(args[0])},..."
    return {int: "N", float: "X", str: "TEXT"}.get(hint, "VALUE")


@functools.cache
def _presets() -> dict[str, Config]:
    return {scale: Config.for_scale(scale) for scale in SCALES}


def _preset_values(path: str) -> dict[str, Any]:
    """The value of the Config field at ``path`` (``model.z_dim``) in each scale's preset."""
    out = {}
    for scale, preset in _presets().items():
        value: Any = preset
        for part in path.split("."):
            value = getattr(value, part)
        out[scale] = value
    return out


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(str(v) for v in value)
    return "none" if value is None else str(value)


class _Given(argparse.Action):
    """Stores an option's value and notes that it was given, so that it overrides the preset
    (an option's default only shows the preset's value)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, values)
        _note_given(namespace, self.dest)


class _GivenFlag(argparse.BooleanOptionalAction):
    """``--flag`` / ``--no-flag``, noted as given like :class:`_Given`."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        super().__call__(parser, namespace, values, option_string)
        _note_given(namespace, self.dest)


def _note_given(namespace: argparse.Namespace, dest: str) -> None:
    namespace._given = {*getattr(namespace, "_given", ()), dest}


def _add_config_options(parser: argparse.ArgumentParser, exclude: Iterable[str] = ()) -> None:
    """Add an option for every field of :class:`Config` and of its nested configs
    (``--beta``, ``--model.z-dim``, ``--planner.cem.population``), except those in ``exclude``,
    each with the field's docstring as its help.

    An option given sets its field; one not given keeps the ``--scale`` preset's value (its
    default in the namespace is the presets' value where all presets agree, and absent where
    they differ). :func:`_option_overrides` collects the options given."""
    _add_fields(parser, Config, "", set(exclude) | _NOT_OPTIONS)


def _add_fields(parser: argparse.ArgumentParser, cls: type, prefix: str, exclude: set[str]) -> None:
    """Add the options of the fields of the dataclass ``cls`` (at ``prefix`` in a Config) as
    one group of ``--help``; the fields that are dataclasses themselves get groups after it."""
    title = prefix.rstrip(".") or "config"
    summary = (cls.__doc__ or "").strip().splitlines()[0]
    group = parser.add_argument_group(
        f"{title} ({cls.__name__})",
        f"{summary} An option not given keeps the --scale preset's value."
        if not prefix
        else summary,
    )
    docs, hints = _field_docs(cls), typing.get_type_hints(cls)
    nested = []
    for f in dataclasses.fields(cls):
        path = prefix + f.name
        if path in exclude:
            continue
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            nested.append((hint, path))
            continue
        values = _preset_values(path)
        common = len({json.dumps(v, default=str) for v in values.values()}) == 1
        shown = (
            f"default {_show(values[SCALES[0]])}"
            if common
            else "presets: " + ", ".join(f"{s} {_show(v)}" for s, v in values.items())
        )
        doc = docs.get(f.name, "").replace("%", "%%")
        kwargs: dict[str, Any] = {
            "dest": path,
            "default": values[SCALES[0]] if common else argparse.SUPPRESS,
            "help": f"{doc} [{shown}]",
        }
        if hint is bool:
            kwargs["action"] = _GivenFlag
        elif path in _FIELD_TYPES:
            kwargs |= {"action": _Given, "type": _FIELD_TYPES[path], "metavar": f.name.upper()}
        else:
            kwargs |= {"action": _Given, "type": _field_reader(cls, f.name, prefix)}
            kwargs["metavar"] = _metavar(hint)
        group.add_argument("--" + path.replace("_", "-"), **kwargs)
    for hint, path in nested:
        _add_fields(parser, hint, path + ".", exclude)


def _option_overrides(args: argparse.Namespace) -> dict:
    """The Config options given in ``args`` as :meth:`Config.for_scale` keywords, nested
    fields as dicts: ``{"beta": 0.3, "model": {"z_dim": 5}}``."""
    out: dict = {}
    for dest in sorted(getattr(args, "_given", ())):
        *parents, leaf = dest.split(".")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = getattr(args, dest)
    return out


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
    _add_reload_device(p)
    p.set_defaults(func=_cmd_evaluate)
    p = sub.add_parser("analyse", help="clustering scores, probes and figures of a run's z_hat")
    p.add_argument("run_dir", type=_run_folder)
    _add_reload_device(p)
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
    _add_config_options(p, exclude=set(_SWEEP_SETS))
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("report", help="tables beside the paper's, paired comparisons, curves")
    p.add_argument(
        "folder",
        type=_results_folder,
        help="results folder of `ria sweep` (ENV/METHOD/seedN/ runs)",
    )
    p.add_argument(
        "--interval",
        choices=["t", "bootstrap"],
        default="t",
        help="the paired comparisons' 95%% interval: Student's t (default) or the percentile "
        "bootstrap (too narrow at a few seeds)",
    )
    p.add_argument(
        "--robustness",
        action="store_true",
        help="also read the paper-ranked verdicts at the final step, one curve point earlier "
        "and with K-means refitted, and name those that change (balanced studies)",
    )
    p.add_argument(
        "--rerun",
        type=_results_folder,
        default=None,
        help="with --robustness: a folder of the same configs rerun with other float rounding "
        "(another thread count), read in place of their originals",
    )
    p.set_defaults(func=_cmd_report)
    p = sub.add_parser(
        "verify", help="re-run stored runs at the current code; which figures reproduce"
    )
    p.add_argument(
        "folder", type=_results_folder, help="results folder of `ria sweep` (ENV/METHOD/seedN/)"
    )
    p.add_argument(
        "--sample", type=_positive_int, default=3, help="how many stored runs to re-run (3)"
    )
    p.add_argument(
        "--seed", type=_positive_int_or_zero, default=0, help="seed of the sample's draw (0)"
    )
    p.add_argument(
        "--threads",
        type=_positive_int,
        default=None,
        help="re-run with this torch thread count instead of the stored one (other float "
        "rounding: measures drift, not reproduction)",
    )
    p.add_argument(
        "--rtol",
        type=_tolerance,
        default=0.0,
        help="relative difference a number may have and still count as reproduced (0: bit for bit)",
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write what was found (per run: figures reproduced, headline figures, the "
        "processor and code) to this JSON file",
    )
    p.set_defaults(func=_cmd_verify)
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
