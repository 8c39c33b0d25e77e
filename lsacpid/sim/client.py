"""PyBullet, imported and connected without its C library's chatter.

PyBullet prints its build time on stderr when imported and ``argv[0]=`` on stdout when a
client connects; either would break a one-line error message or a progress bar. Every module
of the package takes ``p`` from here, so the import is quiet whoever imports first (the CLI,
a sweep worker, a library user)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def silenced(fd: int) -> Iterator[None]:
    """Point file descriptor ``fd`` (1 or 2) at /dev/null for the duration (C-level output too)."""
    stream = sys.stdout if fd == 1 else sys.stderr
    if stream is not None:  # None: Python started with that descriptor closed
        stream.flush()
    saved, devnull = os.dup(fd), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


with silenced(2):
    import pybullet as p
    from pybullet_utils import bullet_client


def connect_direct() -> bullet_client.BulletClient:
    """A new ``DIRECT`` client of one's own, connected silently."""
    with silenced(1):
        return bullet_client.BulletClient(connection_mode=p.DIRECT)


__all__ = ["connect_direct", "p", "silenced"]
