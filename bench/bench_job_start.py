"""What a local job costs to start (``lsacpid.experiments.pool.each_in_own_process``): the
wall time per job of a no-op job, forked from the preloading fork server (what the local
backend does) against spawned (a fresh interpreter per job, the yardstick: what it did before),
measured in the same run.

A job's process must get to the job's function: a spawned one starts Python, runs the driver's
main module again (here this script, which imports ``lsacpid.cli`` as the ``lsacpid`` command
does, and ``lsacpid.training.runner``, as a training or test job does: torch, PyBullet) and
unpickles the function; a forked one finds all of that
imported by the server. The job itself is ``os.getpid``, so the time is the start alone. The
fork server's own start (once per driver) is timed apart.

    .venv/bin/python bench/bench_job_start.py [--jobs 10] [--workers 1]
"""

from __future__ import annotations

import argparse
import os
import time
from multiprocessing import get_context

import lsacpid.cli  # noqa: F401 - the driver's imports, as the lsacpid command has them
import lsacpid.training.runner  # noqa: F401 - what a job imports
from lsacpid.experiments import pool


def per_job(jobs: int, workers: int) -> float:
    """Wall seconds per no-op job through ``each_in_own_process``."""
    start = time.perf_counter()
    done = list(pool.each_in_own_process(os.getpid, [()] * jobs, workers))
    assert len(done) == jobs
    return (time.perf_counter() - start) * workers / jobs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=10)
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args()
    server_start = time.perf_counter()
    per_job(1, 1)  # starts the fork server (it preloads pool.PRELOAD) and runs one job
    server_s = time.perf_counter() - server_start
    forked = per_job(a.jobs, a.workers)
    original = pool._context
    pool._context = lambda fn: get_context("spawn")  # the yardstick: a fresh interpreter per job
    try:
        spawned = per_job(a.jobs, a.workers)
    finally:
        pool._context = original
    print(f"fork server start (once per driver) and its first job: {server_s:.2f} s")
    print(f"{a.jobs} no-op jobs on {a.workers} worker(s), load average {os.getloadavg()[0]:.1f}")
    print(f"spawned: {spawned:.3f} s/job")
    print(f"forked from the fork server: {forked:.3f} s/job")
    print(f"spawned / forked: {spawned / forked:.1f}")


if __name__ == "__main__":
    main()
