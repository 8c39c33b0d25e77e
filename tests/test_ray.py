"""The Ray backend of ``lsacpid sweep-lambda``: a 2-trial sweep on a local Ray instance."""

import csv
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e .[ray])")

from lsacpid.experiments.sweep import run_sweep  # noqa: E402
from lsacpid.storage.rundir import AGGREGATE_CSV, DONE_FILE  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from test_sweep import TINY  # noqa: E402


def test_ray_backend_runs_a_two_trial_sweep(tmp_path):
    sweep_dir = tmp_path / "ray"
    report = run_sweep(["algo.lam=0,1", *TINY], seeds=1, sweep_dir=sweep_dir, workers=2, backend="ray", address="local")
    assert [r["status"] for r in report.results] == ["done", "done"], [r.get("error") for r in report.results]
    assert all((sweep_dir / r["trial_id"] / DONE_FILE).is_file() for r in report.results)
    with open(sweep_dir / AGGREGATE_CSV, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["algo.lam"], r["n_trials"], r["n_failed"]) for r in rows] == [("0", "1", "0"), ("1", "1", "0")]


def test_ray_retries_a_trial_whose_worker_was_killed_from_its_checkpoint(tmp_path):
    """kill -9 of one Ray worker mid-trial: Ray's own task retry (max_retries=1) starts it
    again, the trial resumes from its last checkpoint, the other trial is untouched."""
    import os
    import signal
    import threading
    import time

    from lsacpid.storage.lock import LOCK_FILE

    sweep_dir = tmp_path / "ray"
    victim = sweep_dir / "algo.lam=1__seed=0"
    overrides = [o for o in TINY if not o.startswith("run.episodes")] + ["run.episodes=6", "env.max_steps=60"]
    killed: list[int] = []

    def kill_victim() -> None:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            try:
                rows = (victim / "metrics.csv").read_text().count("\n") - 1
                pid = int((victim / LOCK_FILE).read_text().split("pid: ", 1)[1].split()[0])
            except (OSError, IndexError, ValueError):
                rows = 0
            if rows >= 2:
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_victim, daemon=True)
    killer.start()
    report = run_sweep(["algo.lam=0,1", *overrides], seeds=1, sweep_dir=sweep_dir, workers=2, backend="ray",
                       address="local", retries=1)
    killer.join(timeout=1)
    assert killed, "the victim was never killed: nothing tested"
    by_id = {r["trial_id"]: r for r in report.results}
    assert [r["status"] for r in report.results] == ["done", "done"], [r.get("error") for r in report.results]
    assert by_id[victim.name]["attempts"] == 2 and by_id["algo.lam=0__seed=0"]["attempts"] == 1
    assert by_id[victim.name]["episodes"] == 6


def test_test_jobs_on_ray_give_the_local_tables(tmp_path):
    """cross-validate --backend ray: every test a Ray task; the same table as the local backend's."""
    from typer.testing import CliRunner

    from lsacpid.cli import app
    from lsacpid.config import compose
    from lsacpid.training import runner

    trained = tmp_path / "tiny"
    runner.train(compose(TINY), trained, progress=False)
    short = TINY[0].split("=", 1)[1]
    tables = {}
    for backend in ("local", "ray"):
        run_dir = tmp_path / backend
        run_dir.mkdir()
        for f in trained.rglob("*"):
            if f.is_file() and not f.name.startswith("test_"):
                (run_dir / f.relative_to(trained)).parent.mkdir(parents=True, exist_ok=True)
                (run_dir / f.relative_to(trained)).write_bytes(f.read_bytes())
        result = CliRunner().invoke(app, ["cross-validate", str(run_dir), "--paths", f"{short},path1", "--episodes", "2",
                                          "--workers", "2", "--backend", backend, "--out", str(tmp_path / f"xv_{backend}")])
        assert result.exit_code == 0, result.output
        with open(tmp_path / f"xv_{backend}.csv", newline="") as fh:
            tables[backend] = [{k: v for k, v in r.items() if k != "run_dir"} for r in csv.DictReader(fh)]
    assert len(tables["ray"]) == 2 and tables["ray"] == tables["local"]


def test_every_node_must_run_the_drivers_lsacpid(monkeypatch):
    """The version probe runs on every node of a started cluster: this code passes; a node that
    cannot import lsacpid (the probe's answer replaced) is one line, before any job."""
    import ray

    from lsacpid.errors import LsacpidError
    from lsacpid.experiments import sweep_ray

    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False, logging_level="warning")
    try:
        sweep_ray.check_cluster(ray)
        monkeypatch.setenv("LSACPID_RAY_PROBE_S", "soon")
        with pytest.raises(LsacpidError, match=r"^LSACPID_RAY_PROBE_S='soon' is not a number of seconds$"):
            sweep_ray.check_cluster(ray)
        monkeypatch.setenv("LSACPID_RAY_PROBE_S", "120")  # a loaded cluster's nodes given longer

        def without_lsacpid():
            def probe():
                return {"host": "n2", "error": "ModuleNotFoundError: No module named 'lsacpid'"}
            return probe

        monkeypatch.setattr(sweep_ray, "_version_probe", without_lsacpid)
        with pytest.raises(LsacpidError, match=r"^node \S+ cannot import lsacpid \(ModuleNotFoundError: No module "
                                               r"named 'lsacpid'\): install it on every node"):
            sweep_ray.check_cluster(ray)
    finally:
        ray.shutdown()
