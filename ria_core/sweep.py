"""``ria sweep``: methods x seeds x families, resumable, parallel, safe to kill at any instant.

Each run lives in ``OUT/ENV/METHOD/seedN``. A run whose folder already holds a complete run of
the same config is skipped, so a stopped sweep resumes where it left off with nothing lost; a
half-written folder (a run that died) or one with a damaged file is started again; a folder
that holds a complete run of a different config is an error unless ``force``. What "complete"
means, and why a kill can never leave a folder that looks complete but is not, is in
:mod:`ria_core.runs`.

Two sweeps may share one output folder: each run is written under its folder's lock
(:func:`ria_core.runs.run_lock`), so it is trained once, by whichever sweep gets there first.
A sweep first does the runs nobody else holds, then waits for the others and checks that they
were finished (doing them itself if their holder died), so that when ``sweep`` returns every
run is complete.
"""

from __future__ import annotations

from pathlib import Path

from joblib import Parallel, delayed

from ria_core.config import Config


def run_dir_for(out: Path, env: str, method: str, seed: int) -> Path:
    """Where ``ria sweep`` puts one run."""
    return out / env / method / f"seed{seed}"


def _one(config: Config, run_dir: Path, threads: int | None, analyse: bool, wait: bool) -> str:
    """Do one run of a sweep under its folder's lock; return what happened to it.

    ``"ran"``: trained, evaluated (and analysed) here. ``"skipped"``: found complete once the
    lock was held (another sweep did it). ``"analysed"``: complete but for its analysis, which
    was added. ``"busy"``: another process holds the lock and ``wait`` is False.
    """
    from ria_core.methods import get_method
    from ria_core.runs import analyse_folder, complete_but_for_analysis, is_complete, run, run_lock

    needs_analysis = analyse and get_method(config.method).uses_context
    with run_lock(run_dir, wait=wait) as held:
        if not held:
            return "busy"
        # Checked again under the lock: another sweep may have finished this run meanwhile.
        if is_complete(run_dir, config, analysis=needs_analysis):
            return "skipped"
        if needs_analysis and complete_but_for_analysis(run_dir, config):
            # Evaluated by a sweep without analysis (or its analysis.json was damaged): add the
            # analysis rather than train again.
            analyse_folder(run_dir)
            return "analysed"
        if threads is not None:
            config = config.replace(threads=threads)
        run(config, run_dir, force=True, progress=False, analyse=needs_analysis)
        return "ran"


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

    Each row has ``run_dir``, ``status`` (``"ran"``, ``"skipped"`` or ``"analysed"``, see
    :func:`_one`) and, for a run redone because a file of it was damaged, ``damaged``: the
    one-line message that names the file.

    With ``analyse``, runs of methods that learn a context also get ``ria analyse``'s files.
    ``overrides`` are applied to every run's config (``Config.replace`` keywords, e.g.
    ``{"future_length": 1}`` for an ablation of the whole sweep).
    """
    from ria_core.methods import get_method
    from ria_core.runs import find_damage, is_complete, stored_config_matches

    todo, rows = [], []
    for env in envs:
        for method in methods:
            for seed in seeds:
                config = Config.for_scale(
                    scale, env=env, method=method, seed=seed, **(overrides or {})
                )
                run_dir = run_dir_for(out, env, method, seed)
                row = {"run_dir": str(run_dir), "status": "skipped"}
                rows.append(row)
                needs_analysis = analyse and get_method(method).uses_context
                if is_complete(run_dir, config, analysis=needs_analysis):
                    continue
                damage = find_damage(run_dir)
                if damage is not None:
                    row["damaged"] = str(damage)
                elif (
                    is_complete(run_dir)
                    and not stored_config_matches(run_dir / "config.json", config)
                    and not force
                ):
                    raise FileExistsError(
                        f"{run_dir} holds a complete run of a different config; "
                        "pass --force to redo it"
                    )
                todo.append((row, config, run_dir))
    # With several jobs on few cores, one torch thread per job avoids oversubscription.
    threads = 1 if jobs > 1 else None
    # First the runs no other process holds, then (waiting for their locks) the rest.
    for wait in (False, True):
        statuses = Parallel(n_jobs=jobs)(
            delayed(_one)(config, run_dir, threads, analyse, wait) for _, config, run_dir in todo
        )
        for (row, _, _), status in zip(todo, statuses, strict=True):
            row["status"] = status
        todo = [item for item in todo if item[0]["status"] == "busy"]
        if not todo:
            break
    return rows
