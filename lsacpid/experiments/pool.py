"""Local processes for fan-out work (sweep trials, tests).

Each job's process is forked from a fork server (``multiprocessing``'s ``forkserver``): a
clean interpreter, started once per driver, that has imported the job modules (torch, PyBullet,
lsacpid: :data:`PRELOAD` and the job function's module) but never run them, so no PyBullet client, tensor or torch thread pool is inherited and
a job starts in milliseconds instead of importing for seconds (a spawned job took 2-6 s before
its first step; the study runs some 1500 test jobs). Where there is no fork server, jobs are
spawned. On Linux, job processes stop (SIGTERM) when the driver dies: after a ``kill -9`` of
it they would otherwise go on writing the run folders that a rerun resumes or reads.

``each_in_own_process`` runs jobs (sweep trials, tests; ``lsacpid.experiments.jobs``) one process
each, so that a worker killed by the out-of-memory killer or a ``kill -9`` costs only its own
job, which may be started again (``retries``) while the others go on (a shared pool, whose one
dead worker breaks the whole pool, is not used for this reason).
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing import get_all_start_methods, get_context
from multiprocessing.connection import Connection, wait
from multiprocessing.context import BaseContext
from multiprocessing.process import BaseProcess
from typing import Any


#: Imported by the fork server before it forks any job (with the job function's own module):
#: the CLI, which a job of the ``lsacpid`` command runs again as its main module, and the
#: training runner, which imports torch, PyBullet, OpenCV, the environment and the agent.
PRELOAD = ("lsacpid.cli", "lsacpid.training.runner")


def _stop_with_driver(driver_pid: int) -> None:
    """Job-process start: SIGTERM this process once the driver is gone (a thread waits on a
    pidfd of the driver: the fork server is the job's parent, and it outlives a killed driver
    while its jobs run, so the kernel's parent-death signal would not come). Where there is no
    pidfd (not Linux 5.3+), nothing is done."""
    if not hasattr(os, "pidfd_open"):
        return
    try:
        fd = os.pidfd_open(driver_pid)
    except ProcessLookupError:  # the driver died before this job began
        os._exit(1)
    except OSError:  # pidfds refused (an old kernel, a sandbox)
        return

    def wait_for_exit() -> None:
        select.select([fd], [], [])  # readable once the driver has exited
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=wait_for_exit, name="stop-with-driver", daemon=True).start()


def _context(fn: Callable) -> BaseContext:
    """The fork server's context, preloading :data:`PRELOAD` and ``fn``'s module if it is
    lsacpid's; spawn where the platform has no fork server."""
    if "forkserver" not in get_all_start_methods():
        return get_context("spawn")
    ctx = get_context("forkserver")
    module = getattr(fn, "__module__", None) or ""
    # read when the server starts: once per driver, whose jobs are of one kind
    ctx.set_forkserver_preload([*PRELOAD, *([module] if module.startswith("lsacpid.") else [])])
    return ctx


@dataclass(frozen=True)
class WorkerDied:
    """A job's process that ended without returning: killed (a negative ``exitcode`` is the
    signal number), crashed, or out of memory."""

    exitcode: int | None

    def __str__(self) -> str:
        if self.exitcode is not None and self.exitcode < 0:
            cause = f"killed by {signal.Signals(-self.exitcode).name}"
        else:
            cause = f"exit code {self.exitcode}"
        return f"worker process died ({cause}: a crash, the out-of-memory killer or a kill)"


@dataclass(frozen=True)
class JobDied:
    """A job of either backend (``lsacpid.experiments.jobs``) whose every worker died before it
    returned: ``attempts`` workers started on it."""

    message: str
    attempts: int

    def __str__(self) -> str:
        return self.message


def _run_job(conn: Connection, driver_pid: int, fn: Callable, args: tuple) -> None:
    """Child side of ``each_in_own_process``: send ("ok", result) or ("raised", exception).
    SIGINT is ignored: Ctrl-C reaches the driver, which stops its jobs with SIGTERM. A job whose
    driver died (stopped by :func:`_stop_with_driver`) has no one to send to and ends quietly:
    its files (a training's checkpoint) hold what a rerun needs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _stop_with_driver(driver_pid)
    try:
        outcome = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, which raises it
        outcome = ("raised", exc)
    try:
        conn.send(outcome)
    except ConnectionError:  # a broken pipe: the driver is gone (killed), no one is left to tell
        pass
    except Exception as exc:  # an unpicklable result or exception
        with contextlib.suppress(ConnectionError):
            conn.send(("raised", RuntimeError(f"{type(exc).__name__}: {exc}")))
    conn.close()


def each_in_own_process(fn: Callable, jobs: Sequence[tuple], workers: int, retries: int = 0,
                        on_retry: Callable[[int, WorkerDied, int], None] | None = None,
                        ) -> Iterator[tuple[int, Any, int]]:
    """``fn(*job)`` for each job in a fresh process of its own (forked from the fork server),
    at most ``workers`` at a time; yield ``(index, result, attempts)`` as jobs complete.

    A process that dies without a result is started again up to ``retries`` times
    (``on_retry(index, died, attempt)`` is told first), then yields a ``WorkerDied`` as its
    result; the other jobs' processes are not touched. An exception raised by ``fn`` is raised
    here. Leaving early (an exception, Ctrl-C, the consumer closing the generator) starts no
    more jobs and sends the running ones SIGTERM, then waits for them: a training job then
    writes a checkpoint and ends (``runner.train``).
    """
    ctx = _context(fn)
    queue = deque(range(len(jobs)))
    attempts = [0] * len(jobs)
    running: dict[Connection, tuple[int, BaseProcess]] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                index = queue.popleft()
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_run_job, args=(send, os.getpid(), fn, tuple(jobs[index])))
                proc.start()
                send.close()  # the child's end: EOF here once the child is gone
                attempts[index] += 1
                running[recv] = (index, proc)
            for conn in wait(list(running)):
                index, proc = running.pop(conn)
                try:
                    outcome = conn.recv()
                except (EOFError, OSError):
                    outcome = None
                conn.close()
                proc.join()
                if outcome is None:
                    died = WorkerDied(proc.exitcode)
                    if attempts[index] <= retries:
                        if on_retry is not None:
                            on_retry(index, died, attempts[index] + 1)
                        queue.appendleft(index)
                        continue
                    outcome = ("ok", died)
                if outcome[0] == "raised":
                    raise outcome[1]
                yield index, outcome[1], attempts[index]
    finally:
        for conn, (_, proc) in running.items():
            if proc.is_alive():
                proc.terminate()
        for conn, (_, proc) in running.items():
            proc.join()
            conn.close()
