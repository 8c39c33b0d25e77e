"""``lsacpid search-gains`` (the fixed-PID study): searches and tests as jobs, a resumable folder,
the best sampler by the stated rule, the learners' budget, bad input, the report's section, and
``baseline``'s paths as jobs. Reduced: the short path, 30-step episodes, budgets of a few
candidates, one test trial."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parent))
from test_plots import write_run, write_sweep  # noqa: E402

from lsacpid.cli import app  # noqa: E402
from lsacpid.experiments import fixed_pid, report, report_fixed_pid, seed_stats  # noqa: E402
from lsacpid.task.control import GAIN_NAMES, load_gains  # noqa: E402

runner = CliRunner()


def rows_of(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def search(out: Path, short_path: Path, *extra: str):
    return runner.invoke(app, ["search-gains", str(short_path), "env.max_steps=30", "--budget-steps", "100",
                               "--trials", "1", "--out", str(out), *extra])


def test_searches_and_tests_every_sampler_and_seed_and_a_rerun_searches_nothing(tmp_path, short_path):
    out = tmp_path / "fixed"
    done = search(out, short_path, "--samplers", "random,tpe", "--seeds", "2", "--save", str(tmp_path / "gains.yaml"))
    assert done.exit_code == 0, done.output
    lines = done.output.splitlines()
    assert sum(line.startswith("search short_path sampler=") for line in lines) == 4  # one line per finished job
    assert sum(line.startswith("test short_path sampler=") for line in lines) == 4
    rows = rows_of(out / fixed_pid.SEARCHES_CSV)
    assert [(r["sampler"], r["seed"]) for r in rows] == [("random", "0"), ("random", "1"), ("tpe", "0"), ("tpe", "1")]
    for r in rows:
        folder = out / r["folder"]
        assert int(r["env_steps"]) >= 100 and int(r["budget_steps"]) == 100 and r["trials"] == "1"
        assert {"study.db", "search.csv", "search.yaml", "gains.yaml", "test_short_path__trials=1__seed=0.csv"} <= \
            {f.name for f in folder.iterdir()}
        assert len(rows_of(folder / "search.csv")) == int(r["candidates"])
        entry = yaml.safe_load((folder / "gains.yaml").read_text())["short_path"]  # the baseline --save format
        assert entry["search"]["sampler"] == r["sampler"] and entry["test"]["trials"] == 1
        assert [float(r[n]) for n in GAIN_NAMES] == pytest.approx(list(entry["gains"].values()))
    best = yaml.safe_load((out / fixed_pid.BEST_FILE).read_text())["short_path"]
    sampler, row = fixed_pid.best_search(rows)
    assert (best["sampler"], best["seed"]) == (sampler, int(row["seed"])) and set(best["samplers"]) == {"random", "tpe"}
    assert fixed_pid.sampler_from(out) == sampler  # --sampler-from: the one path that compared samplers
    for k in (0, 1):  # the best sampler's seed-K gains, for the robustness contenders
        seed_file = yaml.safe_load((out / f"seed={k}.yaml").read_text())
        assert seed_file["short_path"]["search"] == {**seed_file["short_path"]["search"], "sampler": sampler, "seed": k}
    from lsacpid.config import compose

    control = compose([f"path={short_path}"]).control
    assert list(load_gains(tmp_path / "gains.yaml", "short_path", control)) == pytest.approx([float(row[n]) for n in GAIN_NAMES])
    studies = {r["folder"]: (out / r["folder"] / "study.db").stat().st_mtime_ns for r in rows}
    again = search(out, short_path, "--samplers", "random,tpe", "--seeds", "2", "--save", str(tmp_path / "gains.yaml"))
    assert again.exit_code == 0, again.output
    assert "4 searches (4 finished before)" in again.output and "search short_path" not in again.output
    assert "test short_path" not in again.output and rows_of(out / fixed_pid.SEARCHES_CSV) == rows
    assert {f: (out / f / "study.db").stat().st_mtime_ns for f in studies} == studies  # no study opened


def test_an_interrupted_search_resumes_its_study(tmp_path, short_path):
    out = tmp_path / "fixed"
    assert search(out, short_path, "--samplers", "cmaes", "--seeds", "1").exit_code == 0
    folder = out / "path=short_path__sampler=cmaes__seed=0"
    first = rows_of(folder / "search.csv")
    (folder / "search.yaml").unlink()  # as if killed after its last candidate, before its result
    (folder / "test_short_path__trials=1__seed=0.csv").unlink()
    again = search(out, short_path, "--samplers", "cmaes", "--seeds", "1")
    assert again.exit_code == 0 and "1 searches (0 finished before)" in again.output, again.output
    assert rows_of(folder / "search.csv") == first  # the study had spent its budget: no candidate rescored


def test_a_budget_from_the_learners_is_the_median_of_their_lambda_1_env_steps(tmp_path, short_path):
    sweep = write_sweep(tmp_path / "lambda", seeds=3, episodes=None)  # λ 0 and 1, 100 + 10 x seed episodes
    budget, source = fixed_pid.learners_budget([sweep])
    assert budget == 110 * 300 and "median of 3 λ = 1 trainings" in source  # env_steps = 300 per episode
    run = write_run(tmp_path / "runs" / "one", lam=1.0, n=400)
    assert fixed_pid.learners_budget([run])[0] == 400 * 300
    with pytest.raises(fixed_pid.ConfigError, match="not a λ = 1 training"):
        fixed_pid.learners_budget([write_run(tmp_path / "runs" / "sac", lam=0.0, n=400)])
    with pytest.raises(fixed_pid.ConfigError, match="not finished"):
        fixed_pid.learners_budget([write_run(tmp_path / "runs" / "short", lam=1.0, n=50)])  # 400 episodes planned
    tiny = write_run(tmp_path / "runs" / "tiny", lam=1.0, n=1)  # one 300-step episode of a 1-episode budget
    (tiny / "config.yaml").write_text(yaml.safe_dump({"algo": {"lam": 1.0}, "run": {"episodes": 1}}))
    done = runner.invoke(app, ["search-gains", str(short_path), "env.max_steps=30", "--samplers", "random",
                               "--seeds", "1", "--budget-from", str(tiny), "--trials", "1", "--out", str(tmp_path / "f")])
    assert done.exit_code == 0, done.output
    assert done.output.startswith("budget: 300 env steps per search (the median of 1 λ = 1 trainings' env steps in "
                                  "their 1 training episodes")
    assert rows_of(tmp_path / "f" / fixed_pid.SEARCHES_CSV)[0]["budget_steps"] == "300"


@pytest.mark.parametrize("args, message", [
    (["--samplers", "random,bogus"], "unknown sampler 'bogus'"),
    (["--samplers", "random,,tpe"], "--samplers has an empty entry"),
    (["--budget-steps", "10"], "below one episode on short_path (30 steps)"),
    (["--budget-from", "nowhere"], "give --budget-steps S (> 0) or --budget-from"),
    (["--sampler-from", "nowhere"], "--sampler-from nowhere: no readable best.yaml"),
    (["--trials", "0"], "--trials must be >= 1"),
    (["--backend", "slurm"], "--backend must be one of local, ray"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, short_path, args, message):
    out = tmp_path / "fixed"
    done = search(out, short_path, *args)
    assert done.exit_code == 2 and done.output.count("\n") == 1 and message in done.output, done.output
    assert not out.exists()


def test_other_settings_or_foreign_files_are_refused_and_save_merges_paths(tmp_path, short_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "mine.txt").write_text("not a search")
    done = search(foreign, short_path)
    assert done.exit_code == 2 and "not a search-gains folder" in done.output
    out = tmp_path / "fixed"
    assert search(out, short_path, "--samplers", "random", "--seeds", "1").exit_code == 0
    other = search(out, short_path, "--samplers", "random", "--seeds", "1", "--search-episodes", "2")
    assert other.exit_code == 2 and "holds searches with other settings" in other.output
    (tmp_path / "theirs.yaml").write_text("path2: {}\n")
    save = search(out, short_path, "--samplers", "random", "--seeds", "1", "--save", str(tmp_path / "theirs.yaml"))
    assert save.exit_code == 2 and "not written by search-gains" in save.output
    assert (tmp_path / "theirs.yaml").read_text() == "path2: {}\n"
    gains = tmp_path / "gains.yaml"  # two folders' paths in one file, as make paper's paths 1-3
    assert search(out, short_path, "--samplers", "random", "--seeds", "1", "--save", str(gains)).exit_code == 0
    other = tmp_path / "other.yaml"
    other.write_text(short_path.read_text())
    done = runner.invoke(app, ["search-gains", str(other), "env.max_steps=30", "--budget-steps", "100", "--trials", "1",
                               "--samplers", "random", "--seeds", "1", "--out", str(tmp_path / "o"), "--save", str(gains)])
    assert done.exit_code == 0, done.output
    assert list(yaml.safe_load(gains.read_text())) == ["other", "short_path"]


def searches_rows(path: str = "path2") -> list[dict]:
    """A searches.csv of 3 samplers x 3 seeds: tpe laps most, random and cmaes tie on success
    (cmaes tracks better), so tpe is best; its seed 1 laps 20/20 in the test, but its seed 2 scored
    best in its own search."""
    success = {"random": (0.9, 0.8, 0.85), "tpe": (0.95, 1.0, 0.9), "cmaes": (0.9, 0.8, 0.85)}
    em = {"random": 0.08, "tpe": 0.07, "cmaes": 0.06}
    rows = []
    for s, rates in success.items():
        for k, rate in enumerate(rates):
            rows.append({"path": path, "sampler": s, "seed": k, "budget_steps": 132000, "env_steps": 132500 + k,
                         "cpu_s": 250.0 + k, "candidates": 140, "best_objective": 3.0 + k / 100, "trials": 20,
                         "successes": int(rate * 20), "success_rate": rate, "mean_abs_em": em[s] + k / 1000,
                         "mean_steps": 820, **{n: 1.0 + k + 0.5 * (s == "tpe") for n in GAIN_NAMES},
                         "overrides": "", "folder": f"path={path}__sampler={s}__seed={k}"})
    return rows


def test_the_rule_picks_the_highest_iqm_success_then_the_lowest_iqm_error():
    rows = searches_rows()
    sampler, best = fixed_pid.best_search(rows)
    assert (sampler, best["seed"]) == ("tpe", 2)  # the search's own score picks the seed, not the test
    tie = [r for r in rows if r["sampler"] != "tpe"]  # random and cmaes: equal success, cmaes's |e_m| lower
    assert fixed_pid.best_search(tie)[0] == "cmaes"


def test_report_section_gives_each_samplers_iqm_the_best_one_and_the_tables_gains(tmp_path, monkeypatch):
    monkeypatch.setattr(seed_stats, "REPS", 300)
    from lsacpid.baselines.fixed_gains import CSV_COLUMNS as BASELINE_COLUMNS
    from lsacpid.storage.fileio import write_csv

    searches = tmp_path / "searches.csv"
    write_csv(searches, fixed_pid.COLUMNS, searches_rows())
    baseline = tmp_path / "baseline.csv"
    tpe2 = {n: 3.5 for n in GAIN_NAMES}  # the best search's gains (tpe, seed 2: the best search objective)
    write_csv(baseline, BASELINE_COLUMNS, [{"path": "path2", "policy": "constant", "trials": 20, "successes": 20,
                                            "success_rate": 1.0, "mean_abs_em": 0.07, "mean_steps": 820, **tpe2}])
    out = tmp_path / "RESULTS.md"
    report.write_report([searches, baseline], out)
    text = out.read_text()
    section = text.split(report_fixed_pid.TITLE)[1].split("\n## ")[0]
    iqm = seed_stats.format_estimate(seed_stats.iqm(np.array([[0.95], [1.0], [0.9]])))
    table = {line.split(" | ")[0]: line for line in section.splitlines() if line.startswith("| ")}
    assert table["| tpe"].startswith(f"| tpe | 3 | {iqm} |") and table["| tpe"].endswith("| best |")
    assert table["| random"].endswith("|  |") and table["| cmaes"].endswith("|  |")
    assert "Best sampler on path2: tpe (of 3); its best search: seed 2, 18/20 test laps" in section
    assert "has on path2 the gains of this best search (tpe, seed 2)" in section
    assert "budget 132000 env steps per search" in section and "search-gains table" in text


def test_baseline_runs_each_path_as_a_job_with_the_same_table(tmp_path, short_path):
    args = ["baseline", str(short_path), "env.max_steps=30", "--episodes", "1"]
    one = runner.invoke(app, [*args, "--csv", str(tmp_path / "one.csv")])
    jobs = runner.invoke(app, [*args, "--csv", str(tmp_path / "jobs.csv"), "--workers", "2"])
    assert one.exit_code == 0 and jobs.exit_code == 0, one.output + jobs.output
    assert (tmp_path / "one.csv").read_text() == (tmp_path / "jobs.csv").read_text()
