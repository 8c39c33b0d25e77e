"""Every benchmark under bench/ runs to the end in a reduced setting and prints its figures.

The numbers themselves are machine-dependent and not asserted (docs/BENCHMARKS.md has them);
this keeps the scripts from breaking unnoticed when the code they time changes.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
NUMBER = r"-?\d+(?:\.\d+)?"

# script, reduced arguments, a regular expression its last line must match
CASES = [
    ("bench_sim.py", ["--steps", "30"], rf"^render speed-up warp/tiny \(CPU time\): {NUMBER}x"),
    ("bench_env.py", ["--steps", "30"], rf"^env steps/s: {NUMBER} wall"),
    ("bench_plant.py", ["--seconds", "1"], rf"^steady w/w_cmd at R 0.5 m, 0.35 m/s: p3at \(default\) {NUMBER}"),
    ("bench_perception.py", ["--frames", "5", "--repeat", "1"], rf"^160x120: wall median {NUMBER} ms/frame"),
    ("bench_train.py", ["--rounds", "1", "--per-round", "5"], rf"^ratio ours/sb3 in steps/s: {NUMBER} "),
    ("bench_update.py", ["--rounds", "1", "--per-round", "1"], rf"^ratio ours/sb3 at 2 x 256, batch 512: {NUMBER}$"),
    ("bench_agent_ab.py", ["--base", "HEAD", "--rounds", "1", "--steps", "5", "--updates", "1"],
     rf"^working tree / base: training step {NUMBER}, update alone {NUMBER}$"),
    ("compare_sb3.py", ["--steps", "300", "--seeds", "1", "--workers", "1", "--warmup", "100",
                        "--eval-episodes", "1", "--batch", "64", "--hidden", "32"],
     rf"^final mean return ours {NUMBER} vs sb3 {NUMBER}"),
    ("compare_samplers.py", ["env.max_steps=15", "--budget-steps", "15", "--seeds", "1", "--episodes", "1",
                             "--out", str(Path(tempfile.gettempdir()) / "lsacpid_compare_samplers")],
     rf"^median best objective at 15 env steps: random {NUMBER}, tpe {NUMBER}, cmaes {NUMBER}$"),
    ("bench_job_start.py", ["--jobs", "2"], rf"^spawned / forked: {NUMBER}$"),
    ("bench_caps.py", ["--rounds", "1", "--updates", "2"],
     rf"^CAPS off {NUMBER} ms/update, on {NUMBER} ms/update; on / off {NUMBER}$"),
    ("gain_chatter.py", [str(Path(__file__).resolve().parents[1] / "models" / "model2"), "--trials", "1"],
     rf"^\| \S+model2 \| path2 \| stochastic \| {NUMBER} \| {NUMBER} \| \d+% \| {NUMBER} \|$"),
]


def test_every_bench_script_is_covered():
    assert sorted(p.name for p in BENCH.glob("*.py")) == sorted(case[0] for case in CASES)


@pytest.mark.parametrize("script,args,last_line", CASES, ids=[case[0] for case in CASES])
def test_bench_runs(script: str, args: list[str], last_line: str):
    done = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert re.search(last_line, done.stdout.strip().splitlines()[-1]), done.stdout[-2000:]
