"""Run folders a user can trust: loading runs no code, a crash at any instant leaves nothing
that looks complete, damaged files get a one-line message, two sweeps share a folder.

The sweeps here are two tiny smoke runs (``pets`` and ``ria``, seed 0: two iterations of one
epoch of two gradient steps, no planner) so that a fresh process does one in a few seconds.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tiny_sweep import METHODS, SWEEP, TINY

from ria_core.experiment.cli import main
from ria_core.experiment.run_folder import load_run
from ria_core.experiment.runs import find_damage, is_complete, run_lock
from ria_core.experiment.sweep import run_dir_for
from ria_core.files import REMEDY, DamagedRunError
from ria_core.method.config import Config
from ria_core.method.data import TransitionDataset
from ria_core.method.dynamics import ContextualDynamics
from ria_core.method.factory import build_model

ROOT = Path(__file__).resolve().parents[1]
CHILD = ROOT / "tests" / "sweep_child.py"
STRETCH = 0.04
"""Seconds every write of a killed sweep pauses half-way (see tests/sweep_child.py)."""
TRIALS = 20
"""Sweeps killed (and resumed) by the fault-injection test."""
KILL_SEED = 2022

# make unit (pytest -n, --dist loadgroup): the module's tests share one worker, so each sweep of
# its module fixtures runs once.
pytestmark = pytest.mark.xdist_group("test_trust")


def _configs() -> dict[str, Config]:
    # threads=1: what a sweep stores in every run's config, whatever its --jobs.
    return {m: Config.for_scale("smoke", method=m, seed=0, threads=1, **TINY) for m in METHODS}


def _run_dirs(out: Path) -> dict[str, Path]:
    return {m: run_dir_for(out, "pendulum", m, 0) for m in METHODS}


def _metrics(run_dir: Path) -> dict:
    """``metrics.json`` without what legitimately differs between two runs: wall times, and
    the code version and the provenance's commit and tree state (a dirty tree in one, a
    commit in another); the digest of the data stays."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    metrics.pop("wall_time")
    metrics.pop("code_version")
    metrics["provenance"].pop("commit")
    metrics["provenance"].pop("clean")
    return metrics


def _env() -> dict[str, str]:
    """Children import this worktree's ria_core, with one torch thread (as fast, at this size,
    and the same arithmetic in every child)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    return env


def _ria(args: list[str], stretch: float | None = None, log: Path | None = None) -> list[str]:
    """The command line of a ``ria`` child: the real CLI, or with ``stretch`` its writes
    stretched and logged to ``log``."""
    if stretch is None:
        return [sys.executable, "-m", "ria_core.experiment.cli", *args]
    return [sys.executable, str(CHILD), str(stretch), str(log), *args]


def _damage_message_ok(message: str, path: Path) -> bool:
    return "\n" not in message and str(path) in message and REMEDY in message


# ---------------------------------------------------------------------- 1. loading runs no code
class _WritesAFile:
    """Unpickling this calls ``exec``, which writes ``marker``: what a hostile file could do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def _hostile_checkpoint(path: Path, marker: Path) -> None:
    model = build_model(Config.for_scale("smoke"))
    blob = {"args": model.constructor_args(), "state": model.state_dict()}
    torch.save({**blob, "payload": _WritesAFile(marker)}, path)


def test_loading_a_checkpoint_runs_none_of_its_code(tmp_path):
    # The payload is live: the unsafe mode that load used to call runs it.
    _hostile_checkpoint(tmp_path / "proof.pt", tmp_path / "proof-marker")
    torch.load(tmp_path / "proof.pt", weights_only=False)
    assert (tmp_path / "proof-marker").read_text() == "ran"

    path, marker = tmp_path / "model.pt", tmp_path / "marker"
    _hostile_checkpoint(path, marker)
    with pytest.raises(DamagedRunError, match=r"refused: its pickle holds code .*exec") as err:
        ContextualDynamics.load(path)
    assert _damage_message_ok(str(err.value), path)
    assert not marker.exists()


def test_loading_a_data_file_runs_none_of_its_code(tmp_path):
    import numpy as np

    path, marker = tmp_path / "data.npz", tmp_path / "marker"
    payload = np.empty(1, dtype=object)
    payload[0] = _WritesAFile(marker)
    np.savez(path, meta=payload, history_len=np.array(10))  # an object array: a pickle
    with pytest.raises(DamagedRunError, match="data.npz") as err:
        TransitionDataset.load(path)
    assert _damage_message_ok(str(err.value), path)
    assert not marker.exists()


# ---------------------------------------------------------------------- 2. atomic run folders
@pytest.fixture(scope="module")
def analysed_sweep(tmp_path_factory):
    """A sweep with analysis, in this process, recording every file moved into place."""
    import ria_core.files

    out = tmp_path_factory.mktemp("analysed")
    moved: list[Path] = []
    real_move = ria_core.files._move_into_place

    def record(tmp: Path, path: Path) -> None:
        moved.append(path)
        real_move(tmp, path)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ria_core.files, "_move_into_place", record)
        assert main([*SWEEP, "--out", str(out)]) == 0
    return out, moved


def test_every_file_is_written_atomically_and_metrics_json_last(analysed_sweep):
    out, moved = analysed_sweep
    for method, run_dir in _run_dirs(out).items():
        written = [p.name for p in moved if p.parent == run_dir]
        assert set(written) == {p.name for p in run_dir.iterdir()}, method
        assert written[-1] == "metrics.json" and written.count("metrics.json") == 1
        if method == "ria":  # the analysis goes in before the run is marked complete
            assert written[-2] == "analysis.json"
            assert {"pca.png", "tsne.png", "similarity.png"} <= set(written)
        assert is_complete(run_dir, _configs()[method], analysis=method == "ria")


def test_a_folder_without_metrics_json_is_incomplete(analysed_sweep, tmp_path):
    run_dir = tmp_path / "ria"
    shutil.copytree(_run_dirs(analysed_sweep[0])["ria"], run_dir)
    (run_dir / "metrics.json").unlink()  # as a kill before the last write leaves it
    assert not is_complete(run_dir)
    assert find_damage(run_dir) is None  # every file there is whole


@pytest.mark.parametrize(
    "folder",
    [
        "study",
        "study_m1",
        "study_t2",
        "earlier/study",
        "earlier/study_m1",
        "returns",
        "returns_pilot",
    ],
)
def test_committed_results_without_checkpoints_stay_complete_and_readable(folder):
    """The committed result folders (metrics.json and analysis.json, the checkpoints not
    committed) count as complete and read back whole."""
    from ria_core.experiment.results import load_results

    runs = sorted((ROOT / "results" / folder).glob("*/*/seed*"))
    if not runs:
        pytest.skip(f"no committed results in results/{folder}")
    assert all(is_complete(d, analysis=(d / "analysis.json").exists()) for d in runs)
    assert len(load_results(ROOT / "results" / folder)) == len(runs)


# ---------------------------------------------------------------------- 4. damaged files
def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _corrupt(path: Path) -> None:
    """Flip the bits of 16 bytes in the middle of the file, as a disk fault might."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 16] = bytes(b ^ 0xFF for b in data[mid : mid + 16])
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [_truncate, _corrupt], ids=["truncated", "corrupted"])
@pytest.mark.parametrize("name", ["config.json", "metrics.json", "model.pt", "data.npz"])
def test_a_damaged_file_gives_one_line_and_the_sweep_redoes_the_run(
    analysed_sweep, tmp_path, capsys, name, damage
):
    original = _run_dirs(analysed_sweep[0])["pets"]
    run_dir = _run_dirs(tmp_path)["pets"]
    shutil.copytree(original, run_dir)
    damage(run_dir / name)

    # Reading it: one line naming the file and the remedy, from the library and the CLI.
    if name == "metrics.json":
        from ria_core.experiment.results import load_results

        reader, argv = (lambda: load_results(tmp_path)), ["report", str(tmp_path)]
    else:
        reader, argv = (lambda: load_run(run_dir)), ["evaluate", str(run_dir), "--quiet"]
    with pytest.raises(DamagedRunError) as err:
        reader()
    assert _damage_message_ok(str(err.value), run_dir / name)
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert str(exit_.value) == f"error: {err.value}"

    # The sweep: not complete, so done again, with the damage named; then whole and the same.
    assert not is_complete(run_dir)
    capsys.readouterr()
    assert main([*SWEEP, "--methods", "pets", "--out", str(tmp_path), "--no-analyse"]) == 0
    printed = capsys.readouterr().out
    assert printed.split()[0] == "ran" and f"redone: {run_dir / name}" in printed
    assert is_complete(run_dir, _configs()["pets"])
    assert _metrics(run_dir) == _metrics(original)


def test_a_damaged_analysis_is_redone_without_retraining(analysed_sweep, tmp_path, capsys):
    original = _run_dirs(analysed_sweep[0])["ria"]
    run_dir = _run_dirs(tmp_path)["ria"]
    shutil.copytree(original, run_dir)
    _truncate(run_dir / "analysis.json")
    stamp = (run_dir / "model.pt").stat().st_mtime_ns
    capsys.readouterr()
    assert main([*SWEEP, "--methods", "ria", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.split()[0] == "analysed"
    assert (run_dir / "model.pt").stat().st_mtime_ns == stamp
    assert json.loads((run_dir / "analysis.json").read_text()) == json.loads(
        (original / "analysis.json").read_text()
    )


@pytest.mark.parametrize("method", ["ria", "pets"])
def test_a_run_stopped_after_training_is_evaluated_not_retrained(
    analysed_sweep, tmp_path, capsys, method
):
    """A sweep stopped between a run's train.json and its metrics.json (hours of TMCL training
    on the study's scale) resumes with the evaluation only, and writes the metrics (and the
    analysis) an uninterrupted sweep wrote."""
    original = _run_dirs(analysed_sweep[0])[method]
    run_dir = _run_dirs(tmp_path)[method]
    shutil.copytree(original, run_dir)
    for name in ("metrics.json", "analysis.json"):
        (run_dir / name).unlink(missing_ok=True)  # as a kill after training leaves the folder
    (run_dir / ".metrics.json.0123abcd.tmp").write_text("{")  # killed while writing it
    stamps = {n: (run_dir / n).stat().st_mtime_ns for n in ("model.pt", "data.npz", "train.json")}
    capsys.readouterr()
    assert main([*SWEEP, "--methods", method, "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.split()[0] == "evaluated"
    assert {n: (run_dir / n).stat().st_mtime_ns for n in stamps} == stamps
    assert is_complete(run_dir, _configs()[method], analysis=method == "ria")
    assert _metrics(run_dir) == _metrics(original)
    assert not list(run_dir.glob("*.tmp")), "a killed write's temporary was left behind"
    if method == "ria":
        assert json.loads((run_dir / "analysis.json").read_text()) == json.loads(
            (original / "analysis.json").read_text()
        )


# ---------------------------------------------------------------------- 3. fault injection
class _Forker:
    """``ria`` processes forked from a warm interpreter (``tests/sweep_child.py --serve``)."""

    def __init__(self) -> None:
        self.server = subprocess.Popen(
            [sys.executable, str(CHILD), "--serve"],
            cwd=ROOT,
            env=_env(),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def ria(self, args: list[str], log: Path, stretch: float = 0.0, kill_after=None) -> dict:
        """Run ``ria ARGS`` to its end, or kill it ``kill_after`` seconds after its first write;
        returns ``{"status": EXIT_STATUS, "killed": BOOL}``."""
        request = {"argv": args, "stretch": stretch, "log": str(log), "kill_after": kill_after}
        request["output"] = str(log.with_suffix(".out"))
        self.server.stdin.write(json.dumps(request) + "\n")
        self.server.stdin.flush()
        reply = self.server.stdout.readline()
        assert reply, f"the fork server died; see {request['output']}"
        return json.loads(reply)

    def close(self) -> None:
        self.server.stdin.close()
        self.server.wait(timeout=60)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted sweep, run by the real CLI in a fresh process: its metrics."""
    out = tmp_path_factory.mktemp("reference")
    subprocess.run(
        _ria([*SWEEP, "--out", str(out), "--no-analyse"]),
        cwd=ROOT,
        env=_env(),
        check=True,
        capture_output=True,
    )
    return {m: _metrics(d) for m, d in _run_dirs(out).items()}


def _interrupted_write(log: Path) -> str | None:
    """The file whose write was in progress when the process logging to ``log`` died."""
    last = log.read_text().splitlines()[-1].split()
    return Path(last[3]).name if last[2] == "begin" else None


def test_sigkill_at_random_instants_never_leaves_a_wrong_run(reference, tmp_path):
    """TRIALS sweeps with stretched writes, killed with SIGKILL at instants drawn (fixed seed)
    over the working span of an uninterrupted one: from the start of its first write to the
    end of its last (before, a kill leaves nothing on disk; after, everything), counted from
    each sweep's own first write (start-up times vary too much under load to aim by them).
    Each is then resumed: the same sweep again, to its end.

    After each kill: every file there is whole, and a run that looks complete has the
    reference's metrics. After each resume: both runs complete with metrics identical to the
    reference's (a fresh process's uninterrupted sweep), no temporary file left. Prints the
    figures.
    """
    forker = _Forker()
    try:
        # The working span, from an uninterrupted sweep (as forked, and with stretched writes).
        out, log = tmp_path / "uninterrupted", tmp_path / "uninterrupted.log"
        assert forker.ria([*SWEEP, "--out", str(out), "--no-analyse"], log, STRETCH)["status"] == 0
        assert {m: _metrics(d) for m, d in _run_dirs(out).items()} == reference
        times = [float(line.split()[0]) for line in log.read_text().splitlines()]
        span = times[-1] - times[0]

        # Draws until TRIALS sweeps were killed: a sweep a little faster than the measured one
        # may finish before a late kill instant (it is checked all the same).
        rng = random.Random(KILL_SEED)
        offsets, mid_write, between_writes, finished = [], [], 0, 0
        complete_after_kill = [0, 0, 0]  # kills that left 0, 1 or 2 runs complete
        compared = differences = 0
        trial = 0
        while len(mid_write) + between_writes < TRIALS:
            assert trial < 2 * TRIALS, "most sweeps finished before their kill instant"
            offset = rng.uniform(0, span)
            out, log = tmp_path / f"trial{trial}", tmp_path / f"trial{trial}.log"
            args = [*SWEEP, "--out", str(out), "--no-analyse"]
            reply = forker.ria(args, log, STRETCH, kill_after=offset)
            if not reply["killed"]:
                assert reply["status"] == 0
                finished += 1
            else:
                offsets.append(offset)
                if (name := _interrupted_write(log)) is not None:
                    mid_write.append(name)
                else:
                    between_writes += 1

            done = 0
            for method, run_dir in _run_dirs(out).items():
                assert find_damage(run_dir) is None, (trial, method)
                if is_complete(run_dir, _configs()[method]):
                    done += 1
                    compared += 1
                    differences += _metrics(run_dir) != reference[method]
            if reply["killed"]:
                complete_after_kill[done] += 1

            resumed = forker.ria(args, tmp_path / f"trial{trial}-resume.log")
            assert resumed["status"] == 0, (tmp_path / f"trial{trial}-resume.out").read_text()
            for method, run_dir in _run_dirs(out).items():
                assert is_complete(run_dir, _configs()[method]), (trial, method)
                compared += 1
                differences += _metrics(run_dir) != reference[method]
            assert not list(out.rglob("*.tmp")), trial
            trial += 1
    finally:
        forker.close()

    figures = {
        "trials": trial,
        "killed": len(offsets),
        "working_span_s": round(span, 3),
        "kill_offsets_s": [round(t, 3) for t in sorted(offsets)],
        "killed_mid_write": len(mid_write),
        "files_interrupted": sorted(mid_write),
        "killed_between_writes": between_writes,
        "finished_before_the_kill": finished,
        "kills_leaving_0_1_2_runs_complete": complete_after_kill,
        "runs_compared": compared,
        "differences": differences,
    }
    print("\nfault injection:", json.dumps(figures))
    assert differences == 0
    assert mid_write, "no kill landed in a write: the test lost its point"


# ---------------------------------------------------------------------- 5. two sweeps, one folder
def test_two_sweeps_into_one_folder_train_each_run_once(reference, tmp_path):
    log = tmp_path / "writes.log"
    argv = _ria([*SWEEP, "--out", str(tmp_path / "out"), "--no-analyse"], 0.1, log)
    children = [
        subprocess.Popen(argv, cwd=ROOT, env=_env(), stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outputs = [child.communicate()[0] for child in children]
    assert [child.returncode for child in children] == [0, 0]
    for method, run_dir in _run_dirs(tmp_path / "out").items():
        statuses = sorted(
            line.split()[0]
            for text in outputs
            for line in text.splitlines()
            if str(run_dir) in line
        )
        assert statuses == ["ran", "skipped"], (method, outputs)
        # Independent of what the sweeps say: one process wrote this run's files, once.
        writes = [line.split() for line in log.read_text().splitlines()]
        config_writes = [
            w for w in writes if w[2] == "end" and w[3] == str(run_dir / "config.json")
        ]
        assert len(config_writes) == 1, method
        assert len({w[1] for w in writes if Path(w[3]).parent == run_dir}) == 1, method
        assert is_complete(run_dir, _configs()[method])
        assert _metrics(run_dir) == reference[method]


def test_ria_run_refuses_a_folder_another_process_writes(tmp_path):
    out = tmp_path / "run"
    with run_lock(out) as held:
        assert held
        with pytest.raises(SystemExit, match="another process is writing"):
            main(["run", "--scale", "smoke", "--out", str(out), "--quiet"])
