"""``ria`` processes with every file write stretched and logged, for tests/test_trust.py.

    python tests/sweep_child.py SECONDS LOG ria-arguments...   one ``ria`` command
    python tests/sweep_child.py --serve                         many, forked (see serve())

Why stretch: writing one file of a run folder takes well under a millisecond, so a kill at a
random instant would almost never land inside a write. Here every atomic write
(``ria_core.files``) pauses half-way: its temporary file is cut back to half its bytes for
SECONDS, then completed and moved into place. A kill during the pause leaves on disk what a
crash in the middle of writing that file leaves. LOG gets one line as each write begins and
one as it ends, ``<time.monotonic()> <pid> begin|end <path>``, so the test knows what a kill
interrupted.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
import traceback
from pathlib import Path

import ria_core.files
from ria_core.experiment.cli import main


def stretch_writes(seconds: float, log: str) -> None:
    """Make every atomic write of this process pause half-way for ``seconds``, logged."""
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    move = ria_core.files._move_into_place

    def note(event: str, path: Path) -> None:
        # One write(2) per line on an O_APPEND file: lines of two processes never interleave.
        os.write(fd, f"{time.monotonic():.6f} {os.getpid()} {event} {path}\n".encode())

    def move_slowly(tmp: Path, path: Path) -> None:
        note("begin", path)
        data = tmp.read_bytes()
        half = len(data) // 2
        os.truncate(tmp, half)
        time.sleep(seconds)
        with open(tmp, "ab") as fh:
            fh.write(data[half:])
        move(tmp, path)
        note("end", path)

    ria_core.files._move_into_place = move_slowly


def _wait_for_first_write(log: Path, pid: int) -> tuple[float | None, int | None]:
    """When the first write logged to ``log`` began, or (if child ``pid`` exited without one)
    None and its wait status."""
    while True:
        text = log.read_text() if log.exists() else ""
        if text:
            return float(text.split()[0]), None
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return None, status
        time.sleep(0.002)


def _child(request: dict) -> None:
    """The forked process: ``ria`` with stretched writes, output to ``request["output"]``."""
    code = 1
    try:
        out = os.open(request["output"], os.O_WRONLY | os.O_CREAT | os.O_APPEND)
        os.dup2(out, 1)
        os.dup2(out, 2)
        stretch_writes(request["stretch"], request["log"])
        code = main(request["argv"])
    except SystemExit as exit_:  # ria's own "error: ..." exits
        print(exit_.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def serve() -> None:
    """Run ``ria`` commands read from stdin, one JSON request a line, each in a process forked
    from this one; print one JSON line back per request.

    Request: ``{"argv": [...], "stretch": SECONDS, "log": PATH, "output": PATH, "kill_after":
    SECONDS or null}``. With ``kill_after``, the process is killed with SIGKILL that many
    seconds after it began its first write. Reply: ``{"status": EXIT_STATUS, "killed": BOOL}``
    (status -9 when killed).

    Why fork: a fresh ``python -m ria_core.experiment.cli`` spends seconds importing torch before
    its first write, and the fault-injection test needs two processes per trial. A forked process
    runs ``ria_core.experiment.cli.main`` as ``ria`` does, in a process of its own that SIGKILL
    kills like any other; it skips only the imports (done once, here, before any thread exists, so
    forking is safe) and the interpreter's teardown. The killing is done here, by the parent: only
    while the child is not yet reaped is its pid sure to be the child's.
    """
    import joblib  # noqa: F401 (the imports a sweep makes, done once for every child)
    import torch

    import ria_core.experiment.evaluation  # noqa: F401
    import ria_core.experiment.sweep  # noqa: F401

    # Optimizers import torch._dynamo on first use: do it once here, not in every child.
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])
    for line in sys.stdin:
        request = json.loads(line)
        pid = os.fork()
        if pid == 0:
            _child(request)
        killed, status = False, None
        if request["kill_after"] is not None:
            first, status = _wait_for_first_write(Path(request["log"]), pid)
            if status is None:
                time.sleep(max(0.0, first + request["kill_after"] - time.monotonic()))
                done, status = os.waitpid(pid, os.WNOHANG)
                if not done:  # still running
                    os.kill(pid, signal.SIGKILL)
                    killed, status = True, None
        if status is None:
            _, status = os.waitpid(pid, 0)
        reply = {"status": os.waitstatus_to_exitcode(status), "killed": killed}
        print(json.dumps(reply), flush=True)


if __name__ == "__main__":
    if sys.argv[1:] == ["--serve"]:
        serve()
    else:
        stretch_writes(float(sys.argv[1]), sys.argv[2])
        sys.exit(main(sys.argv[3:]))
