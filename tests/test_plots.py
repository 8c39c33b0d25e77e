"""Tests of lsacpid.plots and ``lsacpid plot``: figures from synthetic metrics.csv files, a sweep
folder, bad input, and (in test_sweep.py's real runs) a real tiny training run."""

import csv
import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from lsacpid.cli import app
from lsacpid.errors import LsacpidError
from lsacpid.metrics import METRICS_COLUMNS
import lsacpid.plots as plots
import lsacpid.sweep as sweep_module
from lsacpid.plots import load_run, plot_paths, run_label
from lsacpid.sweep import DONE_FILE, SWEEP_FILE, trial_stats


def write_run(run_dir, lam, n=120, seed=0, learn_at=40):
    """A synthetic run folder: metrics.csv with a success curve that switches on at
    ``learn_at``, and a config.yaml holding λ."""
    rng = np.random.default_rng(seed)
    run_dir.mkdir(parents=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"algo": {"lam": lam}, "seed": seed}))
    with (run_dir / "metrics.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=METRICS_COLUMNS)
        w.writeheader()
        for ep in range(1, n + 1):
            ok = ep > learn_at or rng.random() < 0.1
            steps = 300 if ok else int(rng.integers(20, 200))
            w.writerow(
                {
                    "episode": ep, "env_steps": ep * 300, "wall_s": ep * 0.5, "success": int(ok),
                    "fail_reason": "" if ok else "line_lost", "steps": steps, "distance_m": 3.0,
                    "mean_speed": 0.3, "mean_abs_em": 0.3 / ep + 0.02 * rng.random(),
                    "return_shaped": 0.5 * steps, "return_raw": steps * (0.5 + 0.4 * ok),
                    "success_rate": "", "loss_q": "" if ep < 3 else 0.1, "loss_v": 0.1,
                    "loss_pi": -1, "entropy": 1.0, "alpha": 1.0,
                }
            )
    return run_dir


def assert_figures(paths, stems, out_dir):
    for stem in stems:
        for ext in ("png", "pdf"):
            f = out_dir / f"{stem}.{ext}"
            assert f in paths and f.stat().st_size > 1000, f


def test_load_run_curves_and_label(tmp_path):
    run = load_run(write_run(tmp_path / "model2", lam=1.0, learn_at=40))
    assert run.label == "model2 (LSAC-PID, λ=1)"
    assert run_label(write_run(tmp_path / "sac", lam=0.0)) == "sac (SAC-PID, λ=0)"
    assert len(run.episode) == 120
    # reward = return_raw / steps: 0.9 per step once every episode succeeds
    np.testing.assert_allclose(run.reward[60:], 0.9)
    assert run.success_rate[-1] > 0.7
    assert 40 < run.convergence < 120


def test_plot_single_run_writes_png_and_pdf(tmp_path):
    run_dir = write_run(tmp_path / "model1", lam=1.0)
    written = plot_paths([run_dir])
    assert_figures(written, ["reward", "tracking_error", "success_rate"], run_dir / "plots")


def test_plot_comparison_into_out_dir(tmp_path):
    a = write_run(tmp_path / "lsac", lam=1.0, learn_at=30)
    b = write_run(tmp_path / "sac", lam=0.0, learn_at=60, seed=1)
    out = tmp_path / "figs"
    written = plot_paths([a, b], out_dir=out)
    assert_figures(written, ["comparison"], out)
    assert_figures(written, ["reward", "success_rate"], out / "lsac")
    assert_figures(written, ["reward", "success_rate"], out / "sac")


def write_sweep(sweep):
    """A synthetic finished sweep folder: λ in (0, 1) x 3 seeds."""
    trials = {}
    for lam in (0.0, 1.0):
        for seed in (0, 1, 2):
            tid = f"algo.lam={lam:g}__seed={seed}"
            run_dir = write_run(sweep / tid, lam=lam, seed=seed, n=100 + 10 * seed, learn_at=50 - 20 * lam)
            (run_dir / DONE_FILE).write_text(json.dumps({"status": "done"}))
            trials[tid] = {"overrides": [f"algo.lam={lam:g}", f"seed={seed}"],
                           "swept": {"algo.lam": f"{lam:g}", "seed": str(seed)}}
    (sweep / SWEEP_FILE).write_text(yaml.safe_dump({"trials": trials}))
    return sweep


def test_plot_sweep_folder(tmp_path):
    sweep = write_sweep(tmp_path / "sweep")
    written = plot_paths([sweep])
    assert_figures(written, ["lambda_sensitivity", "lambda_convergence"], sweep / "plots")


def test_each_metrics_file_is_read_once(tmp_path, monkeypatch):
    runs = [write_run(tmp_path / "lsac", lam=1.0), write_run(tmp_path / "sac", lam=0.0, seed=1)]
    sweep = write_sweep(tmp_path / "sweep")
    reads = []

    def counting_read(path):
        reads.append(path)
        return read(path)

    read = plots.read_metrics_csv
    for module in (plots, sweep_module):  # the sweep's own statistics read metrics.csv too
        monkeypatch.setattr(module, "read_metrics_csv", counting_read)
    plot_paths([*runs, sweep], out_dir=tmp_path / "figs")
    assert len(reads) == len(set(reads)) == 2 + 6


def test_sweep_statistics_match_the_sweep_tables(tmp_path):
    # The λ-convergence figure takes its values from the one read of metrics.csv; they are the
    # ones the sweep's trials.csv holds (sweep.trial_stats).
    run_dir = write_run(tmp_path / "model", lam=1.0, n=150, learn_at=60)
    run, stats = load_run(run_dir), trial_stats(run_dir)
    assert run.convergence == stats["convergence_episode"]
    assert run.steps_per_lap == stats["steps_per_lap"]


def test_bad_input_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(LsacpidError, match="not a run folder"):
        plot_paths([tmp_path / "empty"])
    with pytest.raises(LsacpidError, match="no such folder"):
        plot_paths([tmp_path / "missing"])
    same = [write_run(tmp_path / "a" / "run", lam=1.0), write_run(tmp_path / "b" / "run", lam=0.0)]
    with pytest.raises(LsacpidError, match="two folders are named run"):
        plot_paths(same, out_dir=tmp_path / "figs")
    assert not (tmp_path / "figs").exists()


@pytest.mark.parametrize("entry", [5, {"swept": 5}, {"overrides": 5}])
def test_sweep_file_with_a_malformed_trial_is_an_error(tmp_path, entry):
    """A sweep.yaml trial that is not a mapping (or whose swept values are not) was an
    AttributeError traceback."""
    sweep = write_sweep(tmp_path / "sweep")
    trials = yaml.safe_load((sweep / SWEEP_FILE).read_text())["trials"]
    trials[next(iter(trials))] = entry
    (sweep / SWEEP_FILE).write_text(yaml.safe_dump({"trials": trials}))
    with pytest.raises(LsacpidError, match="is not a mapping with an 'overrides' list"):
        plot_paths([sweep])


def test_cli_plot_bad_input_exits_2_with_one_line(tmp_path):
    (tmp_path / "empty").mkdir()
    result = CliRunner().invoke(app, ["plot", str(tmp_path / "empty")])
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "metrics.csv" in lines[0]


def test_cli_plot_writes_figures(tmp_path):
    run_dir = write_run(tmp_path / "model1", lam=0.35)
    result = CliRunner().invoke(app, ["plot", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert (run_dir / "plots" / "success_rate.pdf").stat().st_size > 1000
    assert "success_rate.png" in result.output
