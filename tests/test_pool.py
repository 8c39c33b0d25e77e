"""lsacpid.experiments.pool and the local backend of lsacpid.experiments.jobs: each job in its own
process, so a killed worker costs only its own job, which is started again; test jobs
(``testing.test_runs``) get the same treatment as sweep trials."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

from lsacpid.errors import LsacpidError
from lsacpid.experiments import testing
from lsacpid.experiments.jobs import JobDied, job_runner
from lsacpid.experiments.pool import WorkerDied, each_in_own_process

sys.path.insert(0, str(Path(__file__).parent))
from conftest import job_processes  # noqa: E402
from test_sweep import TINY  # noqa: E402


def die_once(marker: str, value: int) -> int:
    """A job whose first worker is killed (SIGKILL of itself) and whose second returns."""
    if not Path(marker).exists():
        Path(marker).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return value * 10


def always_die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_killed_worker_costs_only_its_job_which_is_started_again(tmp_path):
    retried = []
    jobs = [(str(tmp_path / "a"), 1), (str(tmp_path / "b.never"), 2)]
    (tmp_path / "b.never").touch()  # job 1 never dies
    out = {i: (r, n) for i, r, n in each_in_own_process(die_once, jobs, 2, retries=1,
                                                          on_retry=lambda *a: retried.append(a))}
    assert out == {0: (10, 2), 1: (20, 1)}
    assert [(i, str(d), attempt) for i, d, attempt in retried] == [
        (0, "worker process died (killed by SIGKILL: a crash, the out-of-memory killer or a kill)", 2)]


def test_a_job_whose_workers_keep_dying_comes_back_as_died_and_the_others_finish():
    out = {i: (r, n) for i, r, n in each_in_own_process(pow, [(2, 3), (3, 2)], 2)}
    assert out == {0: (8, 1), 1: (9, 1)}
    [(index, result, attempts)] = list(each_in_own_process(always_die, [()], 1, retries=1))
    assert (index, attempts) == (0, 2) and result == WorkerDied(-signal.SIGKILL)
    with job_runner("local", 1) as runner:
        [(_, died, n)] = list(runner.run(always_die, [()], retries=0))
    assert isinstance(died, JobDied) and died.attempts == n == 1 and "killed by SIGKILL" in str(died)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    from lsacpid.config import compose
    from lsacpid.training import runner

    run_dir = tmp_path_factory.mktemp("runs") / "tiny"
    runner.train(compose(TINY), run_dir, progress=False)
    return run_dir


def test_test_jobs_run_each_in_its_own_process_and_a_killed_one_is_retried(trained, tmp_path):
    """cross-validate --workers shared one process pool, so one killed worker ended the whole
    command: now the killed test is started again and the summaries equal the serial ones."""
    short = TINY[0].split("=", 1)[1]
    copies = []
    for name in ("a", "b"):
        copy = tmp_path / name
        copy.mkdir()
        for f in trained.iterdir():
            if f.is_file():
                (copy / f.name).write_bytes(f.read_bytes())
        (copy / "checkpoints").mkdir()
        for f in (trained / "checkpoints").iterdir():
            (copy / "checkpoints" / f.name).write_bytes(f.read_bytes())
        copies.append(copy)
    serial = list(testing.test_runs([(trained, short)] * 2, 3, 0))
    killed: list[int] = []

    def kill_one() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            workers = job_processes(os.getpid())
            if len(workers) >= 1:
                time.sleep(1.0)  # mid-job: the worker has started
                os.kill(workers[0], signal.SIGKILL)
                killed.append(workers[0])
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one, daemon=True)
    killer.start()
    parallel = list(testing.test_runs([(c, short) for c in copies], 3, 0, workers=2))
    killer.join(timeout=1)
    assert killed, "no worker was killed: nothing tested"
    assert parallel == serial


def test_a_test_whose_worker_died_is_one_error_once_the_others_finished(trained, tmp_path):
    """With no retries left, the lost test is named in one line; the other test finished first
    (its CSV is cached, so a rerun runs only the lost one)."""
    short = TINY[0].split("=", 1)[1]
    killed: list[int] = []

    def kill_first() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            workers = job_processes(os.getpid())
            if workers:
                os.kill(workers[0], signal.SIGKILL)
                killed.append(workers[0])
            time.sleep(0.02)

    killer = threading.Thread(target=kill_first, daemon=True)
    killer.start()
    with pytest.raises(LsacpidError, match=r"^the worker of 1 test\(s\) died: .* on (path1|short_path): worker process "
                                           r"died \(killed by SIGKILL"):
        list(testing.test_runs([(trained, "path1"), (trained, short)], 1, 0, workers=2, retries=0))
    killer.join(timeout=1)
    assert killed
    tested = {p.name for p in trained.glob("test_*__trials=1.csv")}
    assert len(tested) == 1  # the test whose worker lived wrote its CSV
