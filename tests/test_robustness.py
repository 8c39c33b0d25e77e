"""``lsacpid robustness`` / ``make robustness``: a shipped model and a gains file on a small grid
write every table and the heat map, a rerun reads every test back, and bad input is one line
with nothing written."""

from __future__ import annotations

import csv
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import CLI_MAIN, PATIENCE_S, job_processes
from typer.testing import CliRunner

from lsacpid.cli import app
from lsacpid.experiments import robustness

ROOT = Path(__file__).resolve().parent.parent
GAINS = {"short_path": {"gains": {"kmp": 1.0, "kmi": 0.1, "kmd": 0.0, "kcp": 0.0, "kci": 0.0, "kcd": 0.0}}}


@pytest.fixture()
def controllers(tmp_path) -> list[Path]:
    """A copy of shipped Model 2 (tests add CSVs to it) and a gains file for the short path."""
    model = tmp_path / "model2"
    shutil.copytree(ROOT / "models" / "model2", model)
    gains = tmp_path / "gains.yaml"
    gains.write_text(yaml.safe_dump(GAINS))
    return [model, gains]


def snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_robustness_writes_every_table_and_the_heat_map_and_a_rerun_reads_tests_back(
        tmp_path, controllers, short_path):
    stamp = tmp_path / "installed"  # newer than pyproject.toml: the install step is a no-op
    stamp.touch()
    out = tmp_path / "robustness"
    args = ["make", "-s", "robustness", f"VENV={Path(sys.executable).parent.parent}", f"STAMP={stamp}",
            f"ROBUST_CONTROLLERS={' '.join(map(str, controllers))}", "ROBUST_GRID=smoke",
            f"ROBUST_PATHS={short_path}", "ROBUST_TRIALS=1", "ROBUST_WORKERS=2", f"ROBUST_OUT={out}"]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    with open(out / "robustness.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == robustness.COLUMNS
    assert [(r["controller"], r["kind"], r["condition"], r["path"], r["trials"]) for r in rows] == [
        (c, k, n, "short_path", "1") for c, k in (("model2", "run"), ("gains", "gains"))
        for n in ("nominal", "rated_payload_wet_tile")]
    assert {(r["condition"], r["cond_payload_kg"], r["cond_floor_friction"]) for r in rows} == {
        ("nominal", "", ""), ("rated_payload_wet_tile", "12.0", "0.3")}
    text = (out / "robustness.md").read_text()
    for part in ("## Success rate (all paths)", "## Mean |e_m| (all paths)", "## Successes per path",
                 "| Condition | model2 | gains |", "| rated_payload_wet_tile | gains | "):
        assert part in text, text
    assert (out / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the model's tests are its test CSVs (as `lsacpid test` writes them), the gains file's in OUT
    assert (controllers[0] / "test_short_path__trials=1.csv").is_file()
    assert (controllers[0] / "test_short_path__robot.payload_kg=12.0__robot.wheel_friction=0.3__trials=1.csv").is_file()
    assert len(list((out / robustness.GAINS_TESTS).rglob("test_short_path*.csv"))) == 2
    tests = {**snapshot(controllers[0]), **snapshot(out / robustness.GAINS_TESTS)}
    serial = [a if not a.startswith("ROBUST_WORKERS=") else "ROBUST_WORKERS=1" for a in args]
    again = subprocess.run(serial, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    assert {**snapshot(controllers[0]), **snapshot(out / robustness.GAINS_TESTS)} == tests  # read back
    with open(out / "robustness.csv", newline="") as f:
        assert list(csv.DictReader(f)) == rows


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, controllers, short_path):
    typo = tmp_path / "typo.yaml"
    typo.write_text("grid:\n  - nominal\n  - {name: heavy, payload_kg: 20}\n")
    axis = tmp_path / "axis.yaml"
    axis.write_text("grid:\n  - {name: slippery, floor_fricton: 0.3}\n")
    not_ours = tmp_path / "not_ours"
    not_ours.mkdir()
    (not_ours / "robustness.csv").write_text("a,b\n1,2\n")
    out = tmp_path / "out"
    base = [*map(str, controllers), "--paths", str(short_path), "--episodes", "1"]
    cases = {
        "unknown grid": (["--grid", "nosuch", "--out", out], "unknown condition preset 'nosuch'"),
        "payload above the rating": (["--grid", typo, "--out", out],
                                     "condition 'heavy' on"),
        "typo in an axis": (["--grid", axis, "--out", out], "did you mean 'floor_friction'?"),
        "unknown path": (["--grid", "smoke", "--paths", "nowhere", "--out", out], "unknown path 'nowhere'"),
        "not a controller": (["--grid", "smoke", "--out", out, str(tmp_path / "nothing")],
                             "expected a run folder or a gains file"),
        "an output of something else": (["--grid", "smoke", "--out", not_ours], "is not a robustness table"),
    }
    before = snapshot(tmp_path)
    for name, (extra, needle) in cases.items():
        args = [*base, *map(str, extra)]
        if name == "unknown path":
            args = [*map(str, controllers), "--episodes", "1", *map(str, extra)]
        result = CliRunner().invoke(app, ["robustness", *args])
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1 and needle in lines[0], (name, result.output)
    assert snapshot(tmp_path) == before and not out.exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_worker_costs_only_its_own_test_which_is_started_again(tmp_path, controllers, short_path):
    out = tmp_path / "out"
    args = [sys.executable, "-c", CLI_MAIN, "robustness", str(controllers[1]), "--grid", "smoke",
            "--paths", str(short_path), "--episodes", "1", "--workers", "2", "--out", str(out)]
    driver = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + PATIENCE_S
        while not (victims := job_processes(driver.pid)):
            assert driver.poll() is None and time.monotonic() < deadline, "no job process started"
            time.sleep(0.05)
        os.kill(victims[0], signal.SIGKILL)  # as the out-of-memory killer does
        _, err = driver.communicate(timeout=PATIENCE_S)
    finally:
        driver.kill()
    assert driver.returncode == 0, err
    assert "worker process died (killed by SIGKILL" in err and "starting it again (attempt 2)" in err, err
    with open(out / "robustness.csv", newline="") as f:
        assert [r["condition"] for r in csv.DictReader(f)] == ["nominal", "rated_payload_wet_tile"]
