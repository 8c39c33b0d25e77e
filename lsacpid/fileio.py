"""Atomic file writes and CSV cells, shared by the runner, the sweep and the agent's checkpoints.

A write goes to a temporary file beside the target, is fsynced, then ``os.replace``d over it,
so a kill leaves the old file or the new one, never a torn one; on any error the temporary
file is removed. Torch-free, so the sweep driver and the plots can use it without loading torch.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

import numpy as np

from lsacpid.errors import LsacpidError

_UMASK = os.umask(0)
os.umask(_UMASK)


def flush_to_disk(f: IO) -> None:
    """Flush Python's buffer and fsync, so what was written survives a kill or a crash."""
    f.flush()
    os.fsync(f.fileno())


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path`` (with the permissions a plain ``open`` would give;
    mkstemp makes it private); on a clean exit fsync it and move it over ``path``."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:  # name the file being written, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)
        with os.fdopen(fd, mode, newline=newline) as f:
            yield f
            flush_to_disk(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Replace ``path``'s content with ``text`` atomically."""
    with atomic_open(path) as f:
        f.write(text)


def read_text(path: str | os.PathLike, newline: str | None = None) -> str:
    """The text of ``path``; ``LsacpidError`` naming the file if it is not text (a binary or
    damaged file would otherwise be a ``UnicodeDecodeError`` from whichever reader met it)."""
    try:
        with open(path, newline=newline) as f:
            return f.read()
    except UnicodeDecodeError as exc:
        raise LsacpidError(f"{path}: not a text file ({exc.reason} at byte {exc.start})") from None


def csv_reader(path: str | os.PathLike) -> csv.DictReader:
    """A ``csv.DictReader`` over the text of ``path`` (read at once, as :func:`read_text`)."""
    return csv.DictReader(io.StringIO(read_text(path, newline=""), newline=""))


def csv_cells(row: dict) -> dict:
    """CSV cells: None/NaN as empty (read back as NaN), bools as 0/1, floats with repr precision."""
    out = {}
    for k, v in row.items():
        if v is None or (isinstance(v, float) and math.isnan(v)):
            out[k] = ""
        elif isinstance(v, (bool, np.bool_)):
            out[k] = int(v)
        else:
            out[k] = v
    return out


def write_csv(path: str | os.PathLike, columns: Iterable[str], rows: Iterable[dict]) -> None:
    """Write a header and ``rows`` (as :func:`csv_cells`) atomically; extra keys are ignored."""
    with atomic_open(path, newline="") as f:
        w = csv.DictWriter(f, list(columns), extrasaction="ignore")
        w.writeheader()
        w.writerows(csv_cells(r) for r in rows)
