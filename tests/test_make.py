"""``make paper`` (the whole study and its report) runs its real command lines end to end in a
reduced setting: one seed, one training episode per model, one trial per model and path. Its
steps 4 and 5 are ``make tables`` (the paper's Tables 2 and 3 in one command) and ``make
real-tables`` (Tables 4 and 5 on the mecanum robot), so one run checks all three targets."""

from __future__ import annotations

import csv
import os
import re
import shutil
import socket
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest
from conftest import PATIENCE_S

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_paper_runs_every_step_and_writes_a_report_linking_every_table_and_figure(tmp_path, monkeypatch):
    stamp = tmp_path / "installed"
    stamp.touch()
    paper = tmp_path / "paper"
    setup = [f"VENV={Path(sys.executable).parent.parent}", f"STAMP={stamp}"]
    args = ["make", "-s", "paper", *setup, "PAPER_SEEDS=1", "PAPER_MODEL_SEEDS=1", "PAPER_EPISODES=1",
            "PAPER_MODEL_EPISODES=1", "PAPER_TRIALS=1", "PAPER_REAL_TRIALS=1", "PAPER_ROBUST_GRID=smoke",
            "PAPER_ROBUST_TRIALS=1", f"PAPER_DIR={paper}"]
    # the same study with every training and test job a Ray task, on a two-node Ray cluster of one CPU each
    # (scripts/ray_two_node.py's; joined by each command, where a local instance per command cost some 20 s each
    # at load 6), run beside the local one: with one seed most steps have one job, so the two runs fill each
    # other's idle core; the two must write the same files (checked at the end)
    sys.path.insert(0, str(ROOT / "scripts"))
    from ray_two_node import cluster_auth, differing_files, start_cluster, stop_cluster

    for name, value in cluster_auth().items():  # the cluster's, the Ray study's and (ignored) the local one's
        monkeypatch.setenv(name, value)

    ray_dir, temp, nodes = tmp_path / "paper_ray", Path(f"/tmp/ray_make_{os.getpid()}"), {}  # short: socket paths
    try:
        address, _ = start_cluster(str(Path(sys.executable).with_name("ray")), free_port(), temp, nodes)
        on_ray = subprocess.Popen([*args[:-1], f"PAPER_DIR={ray_dir}", "PAPER_BACKEND=ray", f"PAPER_ADDRESS={address}"],
                                  cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env={**os.environ, "LSACPID_RAY_PROBE_S": str(PATIENCE_S)})  # a loaded CI
        try:
            done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=3600)
            ray_out, ray_err = on_ray.communicate(timeout=3600)
        finally:
            on_ray.kill()
        # a driver without the cluster's token: one error line before any job (Ray >= 2.52 authenticates)
        stranger = subprocess.run([str(Path(sys.executable).with_name("lsacpid")), "baseline", "path2", "--episodes", "1",
                                   "--backend", "ray", "--address", address], cwd=ROOT, capture_output=True, text=True,
                                  env={k: v for k, v in os.environ.items() if not k.startswith("RAY_AUTH_")},
                                  timeout=PATIENCE_S)
    finally:
        stop_cluster(temp, nodes)
        shutil.rmtree(temp, ignore_errors=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert on_ray.returncode == 0, ray_out[-3000:] + ray_err[-3000:]
    if tuple(int(x) for x in version("ray").split(".")[:2]) >= (2, 52):
        assert stranger.returncode == 2 and "Traceback" not in stranger.stderr, stranger.stderr
        assert re.match(rf"error: cannot start/connect Ray at {re.escape(address)}: .*InvalidAuthToken",
                        stranger.stderr.splitlines()[-1]), stranger.stderr
    assert done.stdout.startswith("plan of make paper") and "total: 17 trainings, 6 searches, 66 test jobs" in done.stdout
    assert "study: 1/12 steps done (λ study last)" in done.stdout and "study: 2/12 steps done (fixed PID searches last)" \
        in done.stdout and "study: 5/12 steps done (smooth gains last)" in done.stdout \
        and "study: 7/12 steps done (robustness tests last)" in done.stdout and "study: 12/12 steps done" in done.stdout
    check_fixed_pid(paper / "fixed_pid", paper / "lambda" / "algo.lam=1__seed=0")
    smooth = {"caps": "CAPS (λ_T 7.5, λ_S 7.5, σ 0.025)", "residual": "residual gains (±0.25 of each range)",
              "residual_caps": "CAPS (λ_T 7.5, λ_S 7.5, σ 0.025) + residual gains (±0.25 of each range)",
              "auto_alpha": "learned temperature"}
    sweeps = {"lambda": [f"algo.lam={lam}__seed=0" for lam in ("0", "0.35", "1", "1.5")],
              "obs_prev_reward": ["seed=0"], "sb3": ["seed=0"], **{name: ["seed=0"] for name in smooth},
              "tables": [f"path=path{i}__seed=0" for i in (1, 2, 3)], "real": ["algo.lam=1__seed=0", "algo.lam=0__seed=0"]}
    for name, trials in {**sweeps, "randomized": ["algo.lam=1__seed=0", "algo.lam=0__seed=0"]}.items():
        for trial in trials:
            assert (paper / name / trial / "DONE.json").is_file(), (name, trial)
    for table in ("tables/tables.csv", "real_tables.csv", "baseline.csv", "real_tables_tracking_error.png", "gains.png",
                  "gains.csv"):
        assert (paper / table).stat().st_size > 0, table
    check_residual_sweep(paper)
    check_tables(paper / "tables")
    check_real_tables(paper / "real", paper / "real_tables")
    check_robustness(paper)
    text = (paper / "RESULTS.md").read_text()
    assert (paper / "sb3" / "seed=0" / "sb3.json").is_file()  # SB3's SAC (a sweep trial), the same seed and budget
    for heading in ("## Training over seeds", "## LSAC-PID vs SAC-PID (lambda)", "## The fixed PID by sampler",
                    "## Tables 2 and 3",
                    "## Tables 4 and 5", "## Smooth gains and residual learning (against lambda: λ=1)", "## Compute",
                    "## Robustness: learned gain schedules against fixed gains under operating conditions (robustness)",
                    "- Robustness (2 conditions, 1 of them held out, x paths path1, path2, path3, 1 trials each): not tested",
                    "- trainings: 15 "):
        assert heading in text, heading
    # the study rows beside plain LSAC (the λ study's λ = 1) and the fixed PID, and their line in the Summary
    section = text.split("## Smooth gains and residual learning")[1].split("\n## ")[0]
    assert "| lambda: λ=1 | plain LSAC | 1 |" in section and "| fixed-gain PID (constant) | - | - |" in section
    assert all(f"| {name} | {adds} | 1 |" in section for name, adds in smooth.items())
    assert "caps, residual, residual_caps, auto_alpha: too few seeds to test" in section \
        and "Probability of improvement" not in section
    assert "- Smooth gains and residual learning against plain LSAC (lambda: λ=1, 1 seeds)" in text.split("## Summary")[1]
    assert "| lambda: λ=1 | path2 | 1 | " in text and "| obs_prev_reward | path2 | 1 |" in text
    assert "| sb3 (SB3's SAC) | path2 | 1 |" in text
    # train-sb3's config is the λ = 1 trial's but for seed and folder: our agent against SB3's, like for like
    assert "## Our agent vs SB3's SAC (lambda, λ=1, 1 episodes)" in text
    assert "| Model 2 (trained on path2) | path3 | 1 |" in text and "| fixed-gain PID (constant) | path2 |" in text
    assert "| 5 | real4 | LSAC-PID |" in text and "too few seeds to test (1 and 1" in text
    figures = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
    assert {f.split("/", 1)[1] for f in figures} == {
        *(f"{kind}_path{i}_1_episodes.png" for kind in ("iqm", "profiles") for i in (1, 2, 3)), "ours_vs_sb3.png",
        "inputs/real_tables_tracking_error.png", "inputs/gains.png", "robustness.png",
        *(f"{name}/lambda_{kind}.png" for name in sweeps for kind in ("sensitivity", "convergence"))}
    assert all((paper / f).stat().st_size > 1000 for f in figures)
    # the Ray run's files are the local run's
    n_csv, n_png, problems = differing_files(paper, ray_dir)
    assert n_csv > 40 and n_png > 10 and problems == []


def free_port() -> int:
    """A TCP port nothing listens on now (for the Ray head)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def check_fixed_pid(fixed: Path, lsac: Path) -> None:
    """The fixed-PID step: the three samplers on path 2 at the learners' budget (the λ = 1 training's
    env steps, or one episode's step limit above them), each tested; the best sampler's searches on
    paths 1 and 3 and, randomised, on path 2; the study's gains file for paths 1-3 and the
    robustness contenders' seed files."""
    import yaml

    with open(lsac / "metrics.csv", newline="") as f:
        learners = int(list(csv.DictReader(f))[-1]["env_steps"])
    rows = {}
    for kind in ("nominal", "paths13", "randomized"):
        with open(fixed / kind / "searches.csv", newline="") as f:
            rows[kind] = list(csv.DictReader(f))
    sampler = yaml.safe_load((fixed / "nominal" / "best.yaml").read_text())["path2"]["sampler"]
    assert [(r["path"], r["sampler"]) for r in rows["nominal"]] == [("path2", s) for s in ("random", "tpe", "cmaes")]
    assert [(r["path"], r["sampler"]) for r in rows["paths13"]] == [("path1", sampler), ("path3", sampler)]
    assert [(r["path"], r["sampler"]) for r in rows["randomized"]] == [("path2", sampler)]
    assert all(int(r["budget_steps"]) >= learners and r["trials"] == "1" for kind in rows for r in rows[kind])
    assert list(yaml.safe_load((fixed / "gains.yaml").read_text())) == ["path1", "path2", "path3"]
    for kind in ("nominal", "randomized"):  # the robustness contenders: tuned on path 2 alone
        [(path, entry)] = yaml.safe_load((fixed / kind / "seed=0.yaml").read_text()).items()
        assert path == "path2" and entry["search"]["sampler"] == sampler and entry["test"]["trials"] == 1
    assert yaml.safe_load((fixed / "randomized" / "search-gains.yaml").read_text())["overrides"] == ["sim=randomized"]


def check_robustness(paper: Path) -> None:
    """The robustness step: the seven contenders of seed 0 (LSAC and SAC trained nominal and
    randomised, the two fixed PIDs, the smooth-gains sweep the rule chose) on the grid x paths
    1-3, and every table and the heat map."""
    with open(paper / "robustness" / "robustness.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    [smooth] = (paper / "smooth_contender.txt").read_text().splitlines()
    assert Path(smooth).parent.parent == paper and Path(smooth).parent.name in ("caps", "residual", "residual_caps",
                                                                                 "auto_alpha")
    assert [r["source"] for r in rows[::6]] == [
        *(str(paper / d / f"algo.lam={lam}__seed=0") for d in ("lambda", "randomized") for lam in (1, 0)),
        *(str(paper / "fixed_pid" / t / "seed=0.yaml") for t in ("nominal", "randomized")), smooth]
    assert {(r["condition"], r["path"], r["trials"]) for r in rows} == {
        (c, f"path{i}", "1") for c in ("nominal", "rated_payload_wet_tile") for i in (1, 2, 3)}
    assert "## Successes per path" in (paper / "robustness" / "robustness.md").read_text()
    assert (paper / "robustness" / "robustness.png").stat().st_size > 1000


def check_residual_sweep(paper: Path) -> None:
    """The residual sweep records its centre file, inside the study, relative to the sweep folder
    (the record travels with paper-save / paper-restore; a rerun naming it either way is the same
    sweep: it skips the finished trial) and its run the six gains of path 2."""
    import yaml

    gains = paper / "fixed_pid" / "gains.yaml"  # PAPER_GAINS' default: the study's own fixed PID
    [trial] = yaml.safe_load((paper / "residual" / "sweep.yaml").read_text())["trials"].values()
    assert "control.centre=../fixed_pid/gains.yaml" in trial["overrides"]
    centre = yaml.safe_load((paper / "residual" / "seed=0" / "config.yaml").read_text())["control"]["centre"]
    assert centre == pytest.approx(list(yaml.safe_load(gains.read_text())["path2"]["gains"].values()), rel=1e-9)
    rerun = subprocess.run([str(Path(sys.executable).parent / "lsacpid"), "sweep-lambda", "algo.lam=1", "path=path2",
                            f"control.centre={gains}", "run.episodes=1", "--seeds", "1", "--workers", "1", "--root",
                            str(paper), "--name", "residual"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0 and "1/1 trials done (1 skipped, 0 failed)" in rerun.stdout, rerun.stdout + rerun.stderr


def check_tables(tables: Path) -> None:
    """make tables' output: Models 1-3 each tested on paths 1-3 (tables.csv and tables.md)."""
    with open(tables / "tables.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["model"], r["path"], r["trials"]) for r in rows] == [
        (f"Model {i} (trained on path{i})", f"path{j}", "1") for i in (1, 2, 3) for j in (1, 2, 3)]
    text = (tables / "tables.md").read_text()
    assert all(f"| Model {i} (trained on path{i}) |" in text for i in (1, 2, 3)), text


def check_real_tables(real: Path, out: Path) -> None:
    """make real-tables' output: Tables 4 and 5 (LSAC-PID, SAC-PID and the fixed-gain PID tested on
    the mecanum robot), the traces of the tracking-error figure and the figure."""
    with open(out.with_suffix(".csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    baseline = "fixed-gain PID (P3-AT gains)"
    assert [(r["table"], r["path"], r["controller"]) for r in rows] == [
        *[("4", p, c) for p in ("real1", "real2") for c in ("SAC-PID", "LSAC-PID", baseline)],
        *[("5", f"real{i}", c) for i in (1, 2, 3, 4) for c in ("LSAC-PID", baseline)]]
    assert {r["trials"] for r in rows} == {"1"}
    assert [r["paper_successes"] for r in rows if r["controller"] == "LSAC-PID"] == ["10", "9", "10", "9", "10", "8"]
    text = out.with_suffix(".md").read_text()
    assert "| real1 | SAC-PID | 1 |" in text and "| Model 2 (LSAC-PID) | real4 | 1 |" in text and "8 of 10" in text
    for name in ("algo.lam=0__seed=0", "algo.lam=1__seed=0"):  # the tests ran on the mecanum robot
        assert (real / name / "test_real1__robot=mecanum__trials=1.csv").is_file()
    with open(f"{out}_traces.csv", newline="") as f:
        traces = list(csv.DictReader(f))
    assert {(r["path"], r["controller"]) for r in traces} == {(p, c) for p in ("real1", "real2")
                                                              for c in ("SAC-PID", "LSAC-PID", baseline)}
    assert {r["outcome"] for r in traces} <= {"success", "line_lost", "off_track", "step_limit"}
    assert Path(f"{out}_tracking_error.png").stat().st_size > 0
