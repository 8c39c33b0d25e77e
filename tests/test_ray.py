"""The Ray backend of ``lsacpid sweep-lambda``: a 2-trial sweep on a local Ray instance."""

import csv
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e .[ray])")

from lsacpid.sweep import AGGREGATE_CSV, DONE_FILE, run_sweep  # noqa: E402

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
