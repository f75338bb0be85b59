"""``ria sweep``: methods x seeds x families, resumable, parallel, safe to kill at any instant.

Each run lives in ``OUT/ENV/METHOD/seedN``. A run whose folder already holds a complete run of
the same config is skipped, so a stopped sweep resumes where it left off with nothing lost; a
half-written folder (a run that died) or one with a damaged file is started again; a folder
that holds a complete run of a different config is an error unless ``force``. What "complete"
means, and why a kill can never leave a folder that looks complete but is not, is in
:mod:`ria_core.experiment.runs`.

Two sweeps may share one output folder: each run is written under its folder's lock
(:func:`ria_core.experiment.runs.run_lock`), so it is trained once, by whichever sweep gets there
first. A sweep first does the runs nobody else holds, then waits for the others and checks that they
were finished (doing them itself if their holder died), so that when ``sweep`` returns every
run is complete (on a cluster, every run but those Dask gave up on, which it reports ``lost``).

Where the runs run: in this process and ``jobs - 1`` more on this machine (joblib), or on a
Dask cluster (``cluster``, see :func:`parse_cluster`): a ``LocalCluster`` of worker processes
started for the sweep, or the scheduler of an existing cluster (a Slurm one through
dask-jobqueue, say). The guarantees above hold there too, because they live in the run folders
and their locks, not in the engine: a worker killed mid-run dies holding its folder's lock,
which the operating system releases, and leaves a folder without ``metrics.json``, which Dask
gives to another worker (up to its ``distributed.scheduler.allowed-failures`` retries) or the
next sweep redoes. The workers and this process must share the output folder's file system
(one where ``fcntl`` locks hold across its clients, see :mod:`ria_core.experiment.runs`) and run the
same ``ria_core`` code, which the sweep checks before it submits a run.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from joblib import Parallel, delayed

from ria_core.experiment.run_folder import CONFIG, run_dir_for
from ria_core.experiment.runs import (
    analyse_folder,
    code_digest,
    complete_but_for_analysis,
    find_damage,
    finish_trained,
    is_complete,
    run,
    run_lock,
    stored_config_matches,
    trained_not_evaluated,
)
from ria_core.method.config import Config
from ria_core.method.methods import get_method

if TYPE_CHECKING:
    from distributed import Client

CLUSTER_INSTALL = 'pip install -e ".[cluster]"'
"""How to install the optional dependencies of ``cluster`` (dask and distributed)."""

_SCHEDULER_SCHEMES = ("tcp", "tls")
"""Address schemes of a Dask scheduler that ``cluster`` accepts (distributed's own comms)."""


class ClusterError(RuntimeError):
    """The Dask cluster of a sweep cannot be used: the extra is not installed, the scheduler
    cannot be reached, or its workers run other code. The message is one line that says what
    to do."""


@dataclass(frozen=True)
class ClusterSpec:
    """Where a sweep's runs go: a scheduler's ``address``, or (``address`` None) a
    ``LocalCluster`` of ``workers`` processes of one thread each."""

    address: str | None = None
    """The scheduler's address, ``tcp://HOST:PORT``; None: a LocalCluster."""
    workers: int | None = None
    """Processes of the LocalCluster; None: one per core of this machine."""


def parse_cluster(text: str) -> ClusterSpec:
    """Read ``ria sweep --cluster``'s value: ``local`` (a LocalCluster, one worker process per
    core), ``local:N`` (N worker processes) or a scheduler address ``tcp://HOST:PORT`` (or
    ``tls://``). Raises ValueError naming the value and what is allowed."""
    allowed = (
        "allowed: local, local:N (N worker processes, N >= 1) or a Dask scheduler address "
        "tcp://HOST:PORT"
    )
    name, sep, rest = text.strip().partition(":")
    if name == "local":
        if not sep:
            return ClusterSpec()
        if rest.isdigit() and int(rest) >= 1:
            return ClusterSpec(workers=int(rest))
        raise ValueError(f"{text!r} is not a cluster; {allowed}")
    if name in _SCHEDULER_SCHEMES and rest.startswith("//"):
        host, colon, port = rest[2:].rpartition(":")
        if colon and host and port.isdigit() and 0 < int(port) < 65536:
            return ClusterSpec(address=text.strip())
    raise ValueError(f"{text!r} is not a cluster; {allowed}")


def _one(config: Config, run_dir: Path, threads: int | None, analyse: bool, wait: bool) -> str:
    """Do one run of a sweep under its folder's lock; return what happened to it.

    ``"ran"``: trained, evaluated (and analysed) here. ``"skipped"``: found complete once the
    lock was held (another sweep did it). ``"analysed"``: complete but for its analysis, which
    was added. ``"evaluated"``: trained but stopped before its ``metrics.json``, so evaluated
    (and analysed) from its checkpoint. ``"busy"``: another process holds the lock and
    ``wait`` is False.
    """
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
        if trained_not_evaluated(run_dir, config):
            # Stopped between the end of training and metrics.json: evaluate, do not retrain.
            finish_trained(run_dir, analyse=needs_analysis, progress=False)
            return "evaluated"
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
    cluster: str | None = None,
) -> list[dict]:
    """Run every (env, method, seed) not yet complete; return one status row per run.

    Each row has ``run_dir``, ``status`` (``"ran"``, ``"skipped"``, ``"evaluated"`` or
    ``"analysed"``, see
    :func:`_one`; on a cluster also ``"lost"``: Dask gave up on the run because the workers
    that ran it died, and its folder is left for the next sweep to redo) and, for a run redone
    because a file of it was damaged, ``damaged``: the one-line message that names the file.

    With ``analyse``, runs of methods that learn a context also get ``ria analyse``'s files.
    ``overrides`` are applied to every run's config (``Config.replace`` keywords, e.g.
    ``{"future_length": 1}`` for an ablation of the whole sweep). ``jobs`` runs that many at
    once on this machine; ``cluster`` (see :func:`parse_cluster`) runs them on a Dask cluster
    instead, and raises :class:`ClusterError` before any run when it cannot.
    """
    spec = None if cluster is None else parse_cluster(cluster)
    if spec is not None:
        _import_distributed()  # a missing extra is named before any work
    todo, rows = [], []
    for env in envs:
        for method in methods:
            for seed in seeds:
                config = Config.for_scale(
                    scale, env=env, method=method, seed=seed, **(overrides or {})
                )
                if config.threads is None:
                    # The thread count changes float sums, so it is part of what a run is: one
                    # thread whatever --jobs or the cluster's workers, so `--jobs 1` and
                    # `--jobs 2` give the same numbers (and several jobs don't oversubscribe).
                    config = config.replace(threads=1)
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
                    and not stored_config_matches(run_dir / CONFIG, config)
                    and not force
                ):
                    raise FileExistsError(
                        f"{run_dir} holds a complete run of a different config; "
                        "pass --force to redo it"
                    )
                todo.append((row, config, run_dir))
    if not todo:
        return rows  # nothing to do: no cluster to start
    if spec is None:
        threads = None  # the config's own (above)

        def do(batch: list, wait: bool) -> list[str]:
            return Parallel(n_jobs=jobs)(
                delayed(_one)(config, run_dir, threads, analyse, wait)
                for _, config, run_dir in batch
            )

        _in_two_rounds(todo, do)
    else:
        with _dask_client(spec) as client:
            _check_workers(client)
            _in_two_rounds(todo, lambda batch, wait: _on_cluster(client, batch, analyse, wait))
    return rows


def _in_two_rounds(todo: list, do) -> None:
    """Run ``todo`` (``(row, config, run_dir)`` items) with ``do(items, wait)``, which returns
    one status per item: first the runs no other process holds, then, waiting for their locks,
    the rest. Each row's status is set to what happened to its run."""
    for wait in (False, True):
        statuses = do(todo, wait)
        for (row, _, _), status in zip(todo, statuses, strict=True):
            row["status"] = status
        todo = [item for item in todo if item[0]["status"] == "busy"]
        if not todo:
            break


# ---------------------------------------------------------------------- Dask
def _import_distributed():
    """The ``distributed`` module, or ClusterError naming the extra that installs it."""
    try:
        import distributed
    except ImportError as err:
        raise ClusterError(
            f"--cluster needs dask.distributed, which is not installed ({err}); install the "
            f"cluster extra: {CLUSTER_INSTALL}"
        ) from None
    return distributed


@contextmanager
def _dask_client(spec: ClusterSpec) -> Iterator[Client]:
    """A Dask client of the cluster ``spec`` names, closed (and a LocalCluster stopped) when
    the block ends.

    A LocalCluster's workers are processes of one thread each: a run is single-threaded
    Python and torch work, so processes, not threads, run several at once. Dask starts its
    worker processes with one OpenMP thread (``distributed.nanny.pre-spawn-environ``), so
    each run uses one torch thread there.
    """
    distributed = _import_distributed()
    if spec.address is None:
        workers = spec.workers or os.cpu_count() or 1
        with (
            distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            ) as local,
            distributed.Client(local) as client,
        ):
            yield client
        return
    try:
        client = distributed.Client(spec.address)
    except OSError as err:
        raise ClusterError(
            f"cannot reach the Dask scheduler at {spec.address} ({err}); start it "
            "(dask scheduler) or check the address"
        ) from None
    with client:
        yield client


def _worker_code() -> str:
    """This process's :func:`ria_core.experiment.runs.code_digest` (run on each worker)."""
    return code_digest()


def _check_workers(client: Client) -> None:
    """ClusterError unless every worker now connected runs the training and evaluation code
    this process has: runs done with other code would not be the runs this sweep describes."""
    try:
        theirs = client.run(_worker_code)
    except ImportError as err:
        raise ClusterError(
            f"a Dask worker cannot import ria_core ({err}); install the same ria_core on "
            "every worker"
        ) from None
    mine = _worker_code()
    for address, digest in sorted(theirs.items()):
        if digest != mine:
            raise ClusterError(
                f"the Dask worker at {address} runs other ria_core code (digest {digest}, "
                f"here {mine}); install the same ria_core on every worker"
            )


def _on_cluster(client: Client, todo: list, analyse: bool, wait: bool) -> list[str]:
    """:func:`_one` of every ``(row, config, run_dir)`` of ``todo`` on the cluster; the
    statuses, ``"lost"`` for a run whose workers died more often than Dask retries."""
    from distributed import KilledWorker

    futures = []
    for _, config, run_dir in todo:
        # Unique keys: two sweeps on one scheduler must not share a task (Dask merges tasks
        # of equal keys); the run's place in the key names it on the dashboard.
        key = f"ria-run-{'-'.join(run_dir.parts[-3:])}-{uuid.uuid4().hex}"
        # An absolute folder: a worker's working directory need not be this process's.
        futures.append(
            client.submit(_one, config, run_dir.absolute(), None, analyse, wait, key=key)
        )
    statuses = []
    for future in futures:
        try:
            statuses.append(future.result())
        except KilledWorker:
            statuses.append("lost")
    return statuses
