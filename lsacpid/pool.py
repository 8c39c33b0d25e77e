"""Local process pools for fan-out work (sweep trials, cross-validation tests).

Workers are spawned (a fresh interpreter: no forked PyBullet or torch state) and, on Linux,
die with the process that started them: after a ``kill -9`` of the driver they would otherwise
go on writing the run folders that a rerun resumes or reads.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context


@contextlib.contextmanager
def local_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn-context pool of ``workers`` processes that die with this one. Leaving the block
    by an exception (Ctrl-C, an error, a consumer closing a generator) cancels the jobs not yet
    started, then waits for the running ones."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                               initializer=_die_with_parent, initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        pool.shutdown(cancel_futures=True)
        raise
    pool.shutdown()


def _die_with_parent(parent_pid: int) -> None:
    """Pool-worker initializer: on Linux, have the kernel SIGTERM this worker when its driver
    dies. Elsewhere nothing is done."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    if os.getppid() != parent_pid:  # the driver died before the request was in place
        os._exit(1)
