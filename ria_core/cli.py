"""The ``ria`` command line.

    ria envs                                   list the dynamics families
    ria train --env pendulum --method ria --scale book --seed 0 --out runs/NAME

Every command prints ``--help``. Output folders are never overwritten without ``--force``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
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
    """Refuse to mix a new run into a folder that holds another one (unless --force)."""
    if out.exists() and any(out.iterdir()):
        old = out / "config.json"
        if not force:
            if old.exists() and json.loads(old.read_text()) != config.to_dict():
                raise SystemExit(
                    f"error: {out} holds a run with a different config; "
                    "choose another --out or pass --force to overwrite it"
                )
            raise SystemExit(f"error: {out} already holds a run; pass --force to overwrite it")
        shutil.rmtree(out)


def _config_from_args(args: argparse.Namespace) -> Config:
    overrides = {"env": args.env, "method": args.method, "seed": args.seed}
    if getattr(args, "device", None):
        overrides["device"] = args.device
    try:
        return Config.for_scale(args.scale, **overrides)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None


def _cmd_train(args: argparse.Namespace) -> int:
    from ria_core.training import train

    config = _config_from_args(args)
    out = Path(args.out)
    _prepare_out(out, config, args.force)
    result = train(config, run_dir=out, progress=not args.quiet)
    print(f"trained {config.method} on {config.env} in {result.wall_time:.1f} s -> {out}")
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
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
