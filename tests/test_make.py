"""``make tables`` (the paper's Tables 2 and 3 in one command) runs its real command lines end
to end in a reduced setting: one training episode per model, one trial per model and path."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_tables_trains_three_models_and_cross_validates(tmp_path):
    stamp = tmp_path / "installed"  # newer than pyproject.toml: the install step is a no-op
    stamp.touch()
    tables = tmp_path / "sweeps" / "paper_tables"
    done = subprocess.run(
        ["make", "-s", "tables", f"VENV={Path(sys.executable).parent.parent}", f"STAMP={stamp}",
         "TABLES_EPISODES=1", "TABLES_TRIALS=1", f"TABLES_DIR={tables}"],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    with open(tables / "tables.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["model"], r["path"], r["trials"]) for r in rows] == [
        (f"Model {i} (trained on path{i})", f"path{j}", "1") for i in (1, 2, 3) for j in (1, 2, 3)]
    text = (tables / "tables.md").read_text()
    assert all(f"| Model {i} (trained on path{i}) |" in text for i in (1, 2, 3)), text
