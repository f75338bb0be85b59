"""``ria sweep --cluster``: the runs of a sweep on a Dask cluster are the runs of ``--jobs 1``,
and a worker killed mid-run loses nothing that the next sweep does not redo.

Two tiny smoke runs (``pets`` and ``ria``, seed 0, as in ``tests/test_trust.py``) on clusters of
2 worker processes. Needs the ``cluster`` extra (part of ``dev``); skipped without it.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest
import torch
from tiny_sweep import METHODS, SWEEP, TINY

from ria_core.experiment.cli import main
from ria_core.experiment.runs import is_complete
from ria_core.experiment.sweep import run_dir_for, sweep
from ria_core.method.config import Config

dask = pytest.importorskip("dask")
distributed = pytest.importorskip("distributed")

SWEEP = [*SWEEP, "--no-analyse"]


def _run_dirs(out: Path) -> dict[str, Path]:
    return {m: run_dir_for(out, "pendulum", m, 0) for m in METHODS}


def _outcome(run_dir: Path) -> tuple[dict, str]:
    """What a run produced: ``metrics.json`` without what legitimately differs between two runs
    (wall times; the code version, a dirty tree or a commit), and the loss log as written."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    metrics.pop("wall_time")
    metrics.pop("code_version")
    # The commit and cleanliness each process read when it imported ria_core: equal only when
    # nothing was committed or edited while the test ran. The data digest must agree.
    metrics["provenance"].pop("commit")
    metrics["provenance"].pop("clean")
    return metrics, (run_dir / "losses.csv").read_text()


def _statuses(text: str) -> dict[str, str]:
    """``{run_dir: status}`` from what ``ria sweep`` printed."""
    return {line.split()[1]: line.split()[0] for line in text.splitlines() if "seed" in line}


# make unit (pytest -n, --dist loadgroup): the module's tests share one worker, so the reference
# sweep below runs once and the Dask clusters of two tests never compete.
pytestmark = pytest.mark.xdist_group("test_sweep_dask")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, tuple[dict, str]]:
    """A ``--jobs 1`` sweep in this process, with one torch thread, as Dask's worker processes
    have (``distributed.nanny.pre-spawn-environ`` sets ``OMP_NUM_THREADS=1``): the same
    arithmetic, so the outcomes must be equal to the bit."""
    out = tmp_path_factory.mktemp("reference")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        assert main([*SWEEP, "--out", str(out), "--jobs", "1"]) == 0
    finally:
        torch.set_num_threads(threads)
    return {m: _outcome(d) for m, d in _run_dirs(out).items()}


def test_a_local_cluster_sweep_equals_a_jobs_1_sweep(reference, tmp_path, capsys):
    out = tmp_path / "out"
    capsys.readouterr()
    assert main([*SWEEP, "--out", str(out), "--cluster", "local:2"]) == 0
    dirs = _run_dirs(out)
    assert _statuses(capsys.readouterr().out) == {str(d): "ran" for d in dirs.values()}
    assert {m: _outcome(d) for m, d in dirs.items()} == reference
    # Resumed with nothing left to do: every run skipped (and no cluster started for it).
    assert main([*SWEEP, "--out", str(out), "--cluster", "local:2"]) == 0
    assert _statuses(capsys.readouterr().out) == {str(d): "skipped" for d in dirs.values()}


def _start_of_a_run(dirs: dict[str, Path], sweeping: threading.Thread) -> str:
    """The method of the first run seen training (its ``config.json`` written, its
    ``metrics.json`` not yet), polled while the sweep runs."""
    while sweeping.is_alive():
        for method, run_dir in dirs.items():
            if (run_dir / "config.json").exists() and not (run_dir / "metrics.json").exists():
                return method
        time.sleep(0.005)
    raise AssertionError("the sweep ended before a run was seen training")


def test_a_worker_killed_mid_run_leaves_a_run_the_next_sweep_redoes(reference, tmp_path):
    """SIGKILL to the worker process that is training a run. With no retries allowed
    (``allowed-failures`` 0), Dask gives the run up: the sweep reports it ``lost`` and leaves
    its folder incomplete, the other run is done; the next sweep redoes the lost one only.
    Both end equal to the reference. (With Dask's default retries, the same sweep would redo
    it on another worker.)"""
    out = tmp_path / "out"
    dirs = _run_dirs(out)
    kwargs = {"envs": ["pendulum"], "methods": list(METHODS), "seeds": [0], "out": out}
    kwargs |= {"scale": "smoke", "analyse": False, "overrides": TINY}
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
    address = cluster.scheduler_address
    try:
        with distributed.Client(address) as client:
            rows: list[dict] = []
            failures: list[BaseException] = []

            def sweep_in_background() -> None:
                try:
                    rows.extend(sweep(**kwargs, cluster=address))
                except BaseException as err:  # re-raised below, in the test's thread
                    failures.append(err)

            sweeping = threading.Thread(target=sweep_in_background, daemon=True)
            sweeping.start()
            killed = _start_of_a_run(dirs, sweeping)
            # The worker whose tasks include that run's (a task is on one worker at a time).
            fragment = f"-pendulum-{killed}-seed0-"
            (worker,) = [
                w for w, keys in client.processing().items() if any(fragment in k for k in keys)
            ]
            # Its process id, as that process tells it (scheduler_info() holds no pids).
            os.kill(client.run(os.getpid, workers=[worker])[worker], signal.SIGKILL)
            sweeping.join(timeout=600)
            assert not sweeping.is_alive()
            if failures:
                raise failures[0]

            statuses = {Path(row["run_dir"]).parts[-2]: row["status"] for row in rows}
            (survivor,) = set(METHODS) - {killed}
            assert statuses == {killed: "lost", survivor: "ran"}
            config = Config.for_scale("smoke", method=killed, seed=0, **TINY)
            assert not (dirs[killed] / "metrics.json").exists()
            assert not is_complete(dirs[killed], config)
            assert _outcome(dirs[survivor]) == reference[survivor]

            # The next sweep, on the same cluster (Dask's nanny restarted the killed worker).
            rows = sweep(**kwargs, cluster=address)
            statuses = {Path(row["run_dir"]).parts[-2]: row["status"] for row in rows}
            assert statuses == {killed: "ran", survivor: "skipped"}
            assert {m: _outcome(d) for m, d in dirs.items()} == reference
    finally:
        cluster.close()


def test_an_unreachable_scheduler_is_one_line_before_any_run(tmp_path, capsys):
    out = tmp_path / "out"
    with (
        dask.config.set({"distributed.comm.timeouts.connect": "1s"}),
        pytest.raises(SystemExit) as exit_,
    ):
        main([*SWEEP, "--out", str(out), "--cluster", "tcp://127.0.0.1:1"])
    assert exit_.value.code == 1
    line = capsys.readouterr().err.strip()
    assert line.startswith("error: cannot reach the Dask scheduler at tcp://127.0.0.1:1 (")
    assert "\n" not in line and not out.exists()
