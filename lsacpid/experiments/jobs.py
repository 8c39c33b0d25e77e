"""One way to run a study's jobs on either backend: a job is a picklable function and its
arguments (a sweep trial: ``sweep_trials.run_trial``; a test: ``testing.test_run``), run on
local processes or as Ray tasks of one CPU each.

- ``local``: each job in a fresh process of its own (``pool.each_in_own_process``), at
  most ``workers`` at a time; a process that dies (``kill -9``, the out-of-memory killer) costs
  only its job, which is started again up to ``retries`` times.
- ``ray``: each job a Ray task (``num_cpus=1``) on a started or joined cluster
  (``sweep_ray.ray_session``: the address is probed, and every node's lsacpid version and commit
  compared with the driver's, before any job starts); Ray starts a task again when its worker
  dies, up to ``retries`` times (``max_retries``; an exception raised by the job is not retried
  but raised in the driver, as on the local backend).

A job whose worker died ``retries + 1`` times comes back as a ``JobDied`` result, never as an
exception, so that the caller records it (a failed trial) and the other jobs go on.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from lsacpid.errors import ConfigError
from lsacpid.experiments import sweep_ray
from lsacpid.experiments.pool import JobDied, WorkerDied, each_in_own_process

BACKENDS = ("local", "ray")
__all__ = ["BACKENDS", "JobDied", "LocalJobs", "RayJobs", "check_backend", "job_runner"]


def check_backend(backend: str, address: str | None = None) -> None:
    """``ConfigError`` for an unknown backend; for ``ray``, ``LsacpidError`` at once if Ray is
    missing or nothing answers at ``address`` (before anything is written)."""
    if backend not in BACKENDS:
        raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "local" and address not in (None, ""):
        raise ConfigError("--address is for --backend ray")
    if backend == "ray":
        sweep_ray.import_ray()
        sweep_ray.check_ray_address(address)


class LocalJobs:
    """The local backend: each job in its own process, ``workers`` at a time."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(self, fn: Callable, jobs: Sequence[tuple], retries: int,
            on_retry: Callable[[int, str, int], None] | None = None) -> Iterator[tuple[int, Any, int]]:
        """Yield ``(index, fn(*jobs[index]) or JobDied, attempts)`` as jobs complete;
        ``on_retry(index, why, attempt)`` before a job whose worker died starts again."""
        told = None if on_retry is None else (lambda i, died, attempt: on_retry(i, str(died), attempt))
        for index, result, attempts in each_in_own_process(fn, jobs, self.workers, retries, told):
            yield index, JobDied(str(result), attempts) if isinstance(result, WorkerDied) else result, attempts


class RayJobs:
    """The Ray backend: each job a task of one CPU on the session's cluster."""

    def __init__(self, ray: Any) -> None:
        self.ray = ray

    def run(self, fn: Callable, jobs: Sequence[tuple], retries: int,
            on_retry: Callable[[int, str, int], None] | None = None) -> Iterator[tuple[int, Any, int]]:
        """As ``LocalJobs.run``; Ray retries dead workers itself (``on_retry`` is not told), so
        ``attempts`` is 1, or ``retries + 1`` for a ``JobDied``."""
        yield from sweep_ray.run_ray(self.ray, fn, jobs, retries)


@contextlib.contextmanager
def job_runner(backend: str, workers: int, address: str | None = None) -> Iterator[LocalJobs | RayJobs]:
    """The backend's runner, for as long as the block runs (a Ray session is started or joined
    on entry and shut down on exit: a failed connection raises before the block starts)."""
    check_backend(backend, address)
    if backend == "local":
        yield LocalJobs(workers)
        return
    with sweep_ray.ray_session(workers, address) as ray:
        yield RayJobs(ray)

