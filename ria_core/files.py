"""Files a user can trust: atomic writes, and reads that fail with one clear line.

**Writes.** Every file of a run folder goes through :func:`atomic_write`: the bytes are written
to a temporary file in the same folder (``.NAME.<random>.tmp``), flushed to disk, and only then
renamed onto ``NAME`` with :func:`os.replace`, which is atomic on a POSIX file system. A reader
sees the old file or the new one, never part of one; a crash at any instant leaves at worst a
stray ``.tmp`` file, which no reader opens. The file's data is fsynced before the rename, so
after a power cut too the name points at whole contents (the folder itself is not fsynced: a
rename lost to a power cut only makes the run look unfinished, which is safe).

**Reads.** A file that is truncated or corrupted (a disk fault, a copy cut short, an edit by
hand) raises :class:`DamagedRunError`, whose message is one line: the file, what is wrong, and
what to do. The readers here (:func:`read_json`, :func:`check_zip`) and the loaders of
``model.pt`` (:meth:`ria_core.method.dynamics.ContextualDynamics.load`) and ``data.npz``
(:meth:`ria_core.method.data.TransitionDataset.load`) raise nothing else for a damaged file.
"""

from __future__ import annotations

import csv
import json
import os
import secrets
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

REMEDY = (
    "delete its run folder, or rerun it (ria sweep redoes such a run; ria run --force "
    "overwrites it)"
)
"""What a :class:`DamagedRunError` tells the user to do."""


class DamagedRunError(ValueError):
    """A file of a run folder (or a checkpoint or data file) is truncated, corrupted, or holds
    something ``ria_core`` never writes, such as pickled code.

    The message is one line: ``PATH: PROBLEM; REMEDY``.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = one_line(problem)
        super().__init__(f"{self.path}: {self.problem}; {REMEDY}")


def one_line(text: object, limit: int = 300) -> str:
    """``text`` as one line (newlines and runs of blanks collapsed) of at most ``limit``
    characters, for error messages that quote a library's own (sometimes pages-long) error."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


# ---------------------------------------------------------------------- atomic writes
TEMPORARY_SUFFIX = ".tmp"
"""How the temporary of an atomic write ends: ``.NAME.RANDOM.tmp`` beside ``NAME``."""


def _move_into_place(tmp: Path, path: Path) -> None:
    """The last step of every atomic write (a separate function so tests can stretch it)."""
    os.replace(tmp, path)


@contextmanager
def atomic_write(path: str | Path, mode: str = "w", newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; on a clean exit, move it onto ``path``.

    ``mode`` is ``"w"`` (text, UTF-8) or ``"wb"``. If the block raises, ``path`` is left as it
    was and the temporary file is removed.

    Example::

        with atomic_write(run_dir / "pca.png", "wb") as fh:
            fig.savefig(fh, format="png")
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    # A name of its own per writer: two processes writing the same file never share a temporary.
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}{TEMPORARY_SUFFIX}")
    binary = mode == "wb"
    fh = open(  # noqa: SIM115 (closed below, before the rename)
        tmp, "xb" if binary else "x", encoding=None if binary else "utf-8", newline=newline
    )
    try:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
        fh.close()
        _move_into_place(tmp, path)
    except BaseException:
        fh.close()
        tmp.unlink(missing_ok=True)
        raise


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporaries that writers killed mid-write left in ``folder`` (an
    :func:`atomic_write` cleans up after itself only when it is not killed); return them.

    Only for a folder whose writers are all stopped, or held off by a lock: a live writer's
    temporary would be taken from under it."""
    stray = sorted(Path(folder).glob(f".*{TEMPORARY_SUFFIX}"))
    for path in stray:
        path.unlink(missing_ok=True)
    return stray


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path) as fh:
        fh.write(text)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def write_json_atomic(path: str | Path, obj: Any, **dumps_kwargs: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically (``dumps_kwargs`` go to
    :func:`json.dumps`, e.g. ``default=float``)."""
    write_text_atomic(path, json.dumps(obj, indent=2, **dumps_kwargs))


# ---------------------------------------------------------------------- reads
def read_json(path: str | Path) -> Any:
    """The JSON document at ``path``; :class:`DamagedRunError` when it is not whole JSON.

    A missing file raises :class:`FileNotFoundError` as usual: callers decide what absence means.
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise DamagedRunError(path, "corrupted: not UTF-8 text") from None
    except json.JSONDecodeError as err:
        raise DamagedRunError(path, f"truncated or corrupted JSON ({err})") from None


def check_zip(path: str | Path) -> None:
    """Check that ``path`` is a whole zip archive whose members all match their CRC-32.

    ``model.pt`` (``torch.save``) and ``data.npz`` are zip archives. ``torch.load`` does not
    check the checksums, so a corrupted tensor would load as silently different weights; this
    check reads every member once and raises :class:`DamagedRunError` on any mismatch.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except (zipfile.BadZipFile, zlib.error, EOFError) as err:
        raise DamagedRunError(
            path, f"truncated or corrupted: not a whole zip archive ({err})"
        ) from None
    except OSError as err:
        if isinstance(err, FileNotFoundError):
            raise
        raise DamagedRunError(path, f"unreadable ({err})") from None
    if bad is not None:
        raise DamagedRunError(path, f"corrupted: member {bad!r} fails its CRC-32 check")


def read_table(path: str | Path) -> list[dict[str, float]]:
    """The rows of a CSV table of numbers (``losses.csv``, ``curve.csv``); [] when there is no
    such file, :class:`DamagedRunError` when a row does not parse."""
    path = Path(path)
    if not path.exists():
        return []
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]
    except (ValueError, TypeError, UnicodeDecodeError, csv.Error) as err:
        # TypeError: a row cut short leaves None where its last values were.
        raise DamagedRunError(path, f"truncated or corrupted table ({err})") from None
