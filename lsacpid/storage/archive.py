"""A study folder's finished results, without training state, in a folder git can hold.

A long study (``make paper``: about a day of CPU) outlives a working session whose untracked
files do not survive it. ``save`` copies what the study has finished into an archive folder
that is committed; ``restore`` copies it back into a fresh checkout's study folder, where every
step of ``make paper`` skips what is finished (sweep trials by their ``DONE.json``, tests by
their cached CSVs) and goes on with the rest.

What a save leaves out:

- the training state of a finished trial, ``checkpoints/latest.pt`` (``sb3_latest.pt``), which
  holds the replay buffer (tens of MB) and serves only to resume training. It is left out only
  where the trial has the checkpoint its tests load (``best.pt``, ``sb3_best.zip``), so that
  every test and figure reads the same model from the archive as from the study folder;
- a sweep trial that has not finished (no ``DONE.json``): without its training state it could
  not resume, so the next session trains it again from its start;
- lock files.

``save`` mirrors: it copies new files and files the study rewrote since the last save.
``restore`` never changes a file of the study folder: a study file with other contents than the
archive's is a one-line ``LsacpidError`` naming it, before anything is copied.

    python -m lsacpid.storage.archive save runs/paper archive/paper
    python -m lsacpid.storage.archive restore archive/paper runs/paper
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

from lsacpid.errors import LsacpidError
from lsacpid.storage import rundir
from lsacpid.storage.lock import LOCK_FILE


def _training_state(run_dir: Path) -> set[Path]:
    """The training-state checkpoints of a finished run that its tests do not load."""
    left_out = set()
    if rundir.best_checkpoint(run_dir).is_file():
        left_out.add(rundir.latest_checkpoint(run_dir))
    if rundir.sb3_best(run_dir).is_file():
        left_out.add(rundir.sb3_checkpoint(run_dir))
    return left_out


def finished_files(study: Path) -> Iterator[Path]:
    """Every file of ``study`` a save copies, in a stable order."""
    skip_dirs, skip_files = set(), set()
    for marker in study.rglob(rundir.CONFIG_FILE):
        run_dir = marker.parent
        if rundir.is_sweep_dir(run_dir.parent) and not rundir.is_done(run_dir):
            skip_dirs.add(run_dir)
        else:
            skip_files |= _training_state(run_dir)
    for path in sorted(study.rglob("*")):
        if (path.is_file() and path.name != LOCK_FILE and path not in skip_files
                and not any(d in path.parents for d in skip_dirs)):
            yield path


def _differs(src: Path, dst: Path) -> bool:
    return not (dst.is_file() and filecmp.cmp(src, dst, shallow=False))


def _copy(pairs: list[tuple[Path, Path]]) -> None:
    for src, dst in pairs:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def save(study: Path, archive: Path) -> tuple[int, int]:
    """Mirror ``study``'s finished results into ``archive``: new files and files the study has
    rewritten since (a sweep's ``trials.csv``, a report) are copied. Returns (files copied,
    files already there)."""
    if not study.is_dir():
        raise LsacpidError(f"no study folder {study}")
    pairs = [(p, archive / p.relative_to(study)) for p in finished_files(study)]
    todo = [(src, dst) for src, dst in pairs if not dst.exists() or _differs(src, dst)]
    _copy(todo)
    return len(todo), len(pairs) - len(todo)


def restore(archive: Path, study: Path) -> tuple[int, int]:
    """Copy ``archive`` into ``study``, file by file where the study lacks it; a study file with
    other contents is a ``LsacpidError`` before anything is copied (the study folder is never
    changed). Returns (files copied, files already there)."""
    if not archive.is_dir():
        raise LsacpidError(f"no archive folder {archive}")
    pairs = [(p, study / p.relative_to(archive)) for p in sorted(archive.rglob("*")) if p.is_file()]
    for src, dst in pairs:
        if dst.exists() and _differs(src, dst):
            raise LsacpidError(f"{dst} exists with other contents than {src}; nothing was restored")
    todo = [(src, dst) for src, dst in pairs if not dst.exists()]
    _copy(todo)
    return len(todo), len(pairs) - len(todo)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("save", "restore"))
    parser.add_argument("source", type=Path)
    parser.add_argument("destination", type=Path)
    a = parser.parse_args(argv)
    try:
        copied, there = (save if a.action == "save" else restore)(a.source, a.destination)
    except LsacpidError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{a.action}: {copied} files copied into {a.destination}, {there} already there")
    return 0


if __name__ == "__main__":
    sys.exit(main())
