"""``ria sweep``: methods x seeds x families, resumable and parallel.

Each run lives in ``OUT/ENV/METHOD/seedN``. A run whose folder already holds a complete run of
the same config is skipped, so a stopped sweep resumes where it left off with nothing lost; a
half-written folder (a run that died) is started again; a folder that holds a different config
is an error unless ``force``.
"""

from __future__ import annotations

from pathlib import Path

from joblib import Parallel, delayed

from ria_core.config import Config


def run_dir_for(out: Path, env: str, method: str, seed: int) -> Path:
    """Where ``ria sweep`` puts one run."""
    return out / env / method / f"seed{seed}"


def _one(config: Config, run_dir: Path, threads: int | None, analyse: bool) -> None:
    from ria_core.methods import get_method
    from ria_core.runs import run

    if threads is not None:
        config = config.replace(threads=threads)
    run(config, run_dir, force=True, progress=False)
    if analyse and get_method(config.method).uses_context:
        from ria_core.analysis.report import analyse_run
        from ria_core.training import load_run

        analyse_run(load_run(run_dir))


def sweep(
    envs: list[str],
    methods: list[str],
    seeds: list[int],
    out: Path,
    scale: str | None = None,
    jobs: int = 1,
    force: bool = False,
    analyse: bool = True,
    overrides: dict | None = None,
) -> list[dict]:
    """Run every (env, method, seed) not yet complete; return one status row per run.

    With ``analyse``, runs of methods that learn a context also get ``ria analyse``'s files.
    ``overrides`` are applied to every run's config (``Config.replace`` keywords, e.g.
    ``{"future_length": 1}`` for an ablation of the whole sweep).
    """
    from ria_core.runs import is_complete, stored_config_matches

    todo, rows = [], []
    for env in envs:
        for method in methods:
            for seed in seeds:
                config = Config.for_scale(
                    scale, env=env, method=method, seed=seed, **(overrides or {})
                )
                run_dir = run_dir_for(out, env, method, seed)
                if is_complete(run_dir, config):
                    rows.append({"run_dir": str(run_dir), "status": "skipped"})
                    continue
                old = run_dir / "config.json"
                if (
                    (run_dir / "metrics.json").exists()
                    and old.exists()
                    and not stored_config_matches(old, config)
                    and not force
                ):
                    raise FileExistsError(
                        f"{run_dir} holds a complete run of a different config; "
                        "pass --force to redo it"
                    )
                todo.append((config, run_dir))
                rows.append({"run_dir": str(run_dir), "status": "ran"})
    # With several jobs on few cores, one torch thread per job avoids oversubscription.
    threads = 1 if jobs > 1 else None
    Parallel(n_jobs=jobs)(delayed(_one)(c, d, threads, analyse) for c, d in todo)
    return rows
