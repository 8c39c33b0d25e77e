"""lsacpid report: one document from sweep folders, run folders and table CSVs, with the
paper's numbers beside ours, the statistics over seeds, linked figures, the compute and the
commit; bad input and an existing --out are refused before anything is written."""

from __future__ import annotations

import csv
import os
import re
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).parent))
from test_plots import write_run, write_sweep  # noqa: E402

from lsacpid.baselines.fixed_gains import CSV_COLUMNS as BASELINE_COLUMNS  # noqa: E402
from lsacpid.cli import app  # noqa: E402
from lsacpid.experiments import paper, report, seed_stats  # noqa: E402
from lsacpid.storage.rundir import XV_COLUMNS, write_sb3_marker  # noqa: E402


@pytest.fixture(autouse=True)
def few_reps(monkeypatch):
    monkeypatch.setattr(seed_stats, "REPS", 300)
    monkeypatch.setattr(seed_stats, "PROFILE_REPS", 100)


def write_table(path, columns, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, columns)
        w.writeheader()
        w.writerows(rows)
    return path


def links(text):
    return re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)


def test_report_tables_statistics_figures_and_compute(tmp_path):
    sweep = write_sweep(tmp_path / "lambda", seeds=3)
    for tid in os.listdir(sweep):  # the trained path, as a real run's config.yaml states it
        if (sweep / tid / "config.yaml").is_file():
            (sweep / tid / "config.yaml").write_text(f"algo: {{lam: {tid.split('=')[1].split('_')[0]}}}\npath: path2\n")
    extra = tmp_path / "sb3"
    for seed in range(2):
        write_run(extra / f"seed={seed}", lam=0.0, seed=seed)
    xv = write_table(tmp_path / "tables.csv", XV_COLUMNS, [
        {"model": f"Model 3 [path=path3__seed={s}] (trained on path3)", "run_dir": "x", "path": "path3", "trials": 20,
         "successes": 17 + s, "success_rate": (17 + s) / 20, "mean_abs_em": 0.05, "mean_steps": 700, "robot": "p3at",
         "overrides": ""} for s in range(2)])
    base = write_table(tmp_path / "baseline.csv", BASELINE_COLUMNS, [
        {"path": "path3", "policy": "constant", "trials": 20, "successes": 20, "success_rate": 1.0,
         "mean_abs_em": 0.04, "mean_steps": 650, "kmp": 1, "kmi": 0, "kmd": 0, "kcp": 0, "kci": 0, "kcd": 0}])
    out = tmp_path / "docs" / "RESULTS.md"
    out.parent.mkdir()
    res = CliRunner().invoke(app, ["report", str(sweep), str(extra), str(xv), str(base), "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    # the training table: each λ of the sweep (3 seeds: intervals) and the two-seed group (no interval)
    row = next(line for line in text.splitlines() if line.startswith("| lambda: λ=1 |"))
    assert "| path2 | 3 | 3 |" in row and "(n=3)" in row and "stable from 1059, 89% success, 1023 steps" in row
    assert "(n=2 < 3: no CI)" in next(line for line in text.splitlines() if line.startswith("| sb3 |"))
    assert "## Our agent vs SB3's SAC" not in text  # no SB3 runs among the inputs
    # LSAC vs SAC: the test per score, stated, and the paper's one-run numbers
    assert "## LSAC-PID vs SAC-PID (lambda)" in text
    assert re.search(r"- convergence episode: (LSAC-PID is better|no difference is shown|LSAC-PID is worse)", text)
    assert "stable from episode 1058 at 89%, SAC-PID from 1220 at 84%" in text
    # Table 2: Model 3 over two seeds against the paper's 18/20, and the fixed-gain PID row
    assert "| Model 3 (trained on path3) | path3 | 2 | 17, 18 | 35/40 (88%) |" in text
    assert f"| {paper.SIM_TABLES['2'][(3, 'path3')]}/20 (Table 2) |" in text
    assert "| fixed-gain PID (constant) | path3 | - | - | 20/20 (100%) |" in text
    # every figure exists, relative to the document
    found = links(text)
    names = {Path(f).name for f in found}
    assert names >= {"lambda_sensitivity.png", "lambda_convergence.png"}
    # one IQM and one profiles figure per training path and budget: the sweep's runs (path 2, budgets
    # of 100-120 episodes) and the two runs of no stated path (120 episodes) share no axis
    assert sorted(n for n in names if n.startswith(("iqm", "profiles"))) == [
        "iqm_path2_mixed_budgets.png", "iqm_unknown_path_120_episodes.png",
        "profiles_path2_mixed_budgets.png", "profiles_unknown_path_120_episodes.png"]
    for f in found:
        assert not Path(f).is_absolute() and (out.parent / f).stat().st_size > 1000, f
    # compute: 6 sweep trials + 2 runs, their wall_s summed (write_run: 0.5 s per episode)
    assert "- trainings: 8 (distinct run folders read)" in text
    assert "- lsacpid commit: `" in text and "unknown" not in text.split("lsacpid commit: `")[1].split("`")[0]


def test_report_compares_our_agent_with_sb3_on_the_same_lambda_path_and_budget(tmp_path):
    sweep = write_sweep(tmp_path / "lambda", seeds=3, episodes=120)
    sb3 = tmp_path / "sb3"
    for seed in range(3):
        write_sb3_marker(write_run(sb3 / f"seed{seed}", lam=1.0, seed=seed, learn_at=60), {"sb3": "2.x"})
    out = tmp_path / "R.md"
    assert CliRunner().invoke(app, ["report", str(sweep), str(sb3), "--out", str(out)]).exit_code == 0
    text = out.read_text()
    assert "| sb3 (SB3's SAC) |" in text
    section = text.split("## Our agent vs SB3's SAC (lambda, λ=1, 120 episodes)")[1].split("\n## ")[0]
    assert "ours (lambda: λ=1) against SB3 (sb3 (SB3's SAC))" in section
    # both IQMs of the five scores write_run's metrics have, and none of gain_tv and omega_smoothness (empty there)
    assert section.count("(n=3) | ") == 10 and section.count("- (no runs) | ") == 4
    assert re.search(r"- convergence episode: (ours is better|no difference is shown|ours is worse)", section)
    # a sweep of another setting (the ablation: r_{t-1} observed) is not compared with SB3's runs
    ablation = write_sweep(tmp_path / "obs_prev_reward", seeds=3, episodes=120)
    for cfg in ablation.glob("*/config.yaml"):
        cfg.write_text(cfg.read_text() + "env: {obs_prev_reward: true}\n")
    args = ["report", str(sweep), str(ablation), str(sb3), "--out", str(out), "--force"]
    assert CliRunner().invoke(app, args).exit_code == 0
    assert out.read_text().count("## Our agent vs SB3's SAC") == 1
    # a budget that differs (SB3 stopped early) is no like-for-like comparison: none is made
    write_sb3_marker(write_run(sb3 / "seed3", lam=1.0, seed=3, n=60), {"sb3": "2.x"})
    assert CliRunner().invoke(app, ["report", str(sweep), str(sb3), "--out", str(out), "--force"]).exit_code == 0
    assert "## Our agent vs SB3's SAC" not in out.read_text()


def test_report_refuses_an_existing_out_and_unknown_inputs_writing_nothing(tmp_path):
    sweep = write_sweep(tmp_path / "lambda", seeds=1)
    out = tmp_path / "RESULTS.md"
    out.write_text("mine\n")
    runner = CliRunner()
    res = runner.invoke(app, ["report", str(sweep), "--out", str(out)])
    assert res.exit_code == 2 and "exists; pass --force" in res.output and out.read_text() == "mine\n"
    (tmp_path / "notes.csv").write_text("a,b\n1,2\n")
    fresh = tmp_path / "NEW.md"
    for bad, message in ((tmp_path / "notes.csv", "not a sweep folder"), (tmp_path / "none", "no such file")):
        res = runner.invoke(app, ["report", str(sweep), str(bad), "--out", str(fresh)])
        assert res.exit_code == 2 and message in res.output and res.output.count("\n") == 1, res.output
        assert not fresh.exists() and not report.figures_dir(fresh).exists()
    res = runner.invoke(app, ["report", str(sweep), "--out", str(tmp_path / "R.txt")])
    assert res.exit_code == 2 and "expected a .md file" in res.output
    res = runner.invoke(app, ["report", str(sweep), "--out", str(out), "--force"])  # one seed: said plainly
    assert res.exit_code == 0, res.output
    assert "too few seeds to test (1 and 1; at least 3 each needed)" in out.read_text()


def test_report_marks_runs_trained_with_other_code_and_names_copies(tmp_path):
    """A report read runs of any code as if of its own, and said nowhere that the seed-0 runs
    were copied in: now each input's training commit, a bold mark for other result-making code,
    "unknown" for runs without a record, and the copies named."""
    import json

    import yaml

    from lsacpid.training import provenance

    sweep = write_sweep(tmp_path / "lambda", seeds=3)
    now = provenance.current()
    trials = sorted(p for p in sweep.iterdir() if p.is_dir())
    for i, run in enumerate(trials):
        sha = "0123456789abcdef" if i == 0 else now["code_sha"]  # one trial trained with other code
        (run / provenance.CODE_FILE).write_text(json.dumps({"trained_with": [
            {"from_episode": 0, "commit": "abc123" if i == 0 else now["commit"], "code_sha": sha}]}))
        cfg = yaml.safe_load((run / "config.yaml").read_text())
        trained_in = tmp_path / "elsewhere" if i == 1 else sweep  # trial 1 was copied in from elsewhere
        cfg["run"] = {"out_dir": str(trained_in), "name": run.name}
        (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    old = write_run(tmp_path / "old_run", lam=1.0)  # no code.json: trained before it was recorded
    out = tmp_path / "R.md"
    report.write_report([sweep, old], out)
    text = out.read_text()
    top = text.split("## Summary")[0]
    assert f"**Trained with other code: runs of `{sweep}` (1 of 6) were trained with result-making code" in top
    assert f"Runs of `{old}` (1 of 1) record no training code" in top
    inputs = text.split("## Inputs")[1]
    line = next(x for x in inputs.splitlines() if x.startswith(f"- `{sweep}`"))
    assert f"trained at `abc123`, `{now['commit']}` (5 same, 1 differs)" in line or \
        f"trained at `{now['commit']}`, `abc123` (5 same, 1 differs)" in line
    assert f"copied or moved in: `{trials[1].name}` (trained as `{tmp_path / 'elsewhere' / trials[1].name}`)" in line
    assert f"- `{old}`: run folder; trained at unknown commits (1 unknown)" in inputs
    # all the same code: said so, no bold mark
    (trials[0] / provenance.CODE_FILE).write_text(json.dumps({"trained_with": [{"from_episode": 0, **now}]}))
    report.write_report([sweep], out, force=True)
    assert "All 6 input runs were trained with this report's result-making code" in out.read_text()
    assert "**" not in out.read_text().split("## Summary")[0]


def test_a_training_records_its_code_and_a_resume_with_other_code(tmp_path, tiny):
    from lsacpid.training import provenance

    res = CliRunner().invoke(app, ["train", *tiny, "run.episodes=1", f"run.out_dir={tmp_path}", "run.name=r",
                                   "--no-progress"])
    assert res.exit_code == 0, res.output
    records = provenance.recorded(tmp_path / "r")
    assert records == [{"from_episode": 0, **provenance.current()}]
    provenance.record(tmp_path / "r", 1)  # a resume with the same code: nothing added
    assert provenance.recorded(tmp_path / "r") == records


def test_summary_sentences_state_each_verdict_with_its_numbers(tmp_path):
    """The Summary: generated verdicts with IQMs, CIs and p; a comparison with fewer than 3
    seeds a side gets no verdict and no PoI table, only its values."""
    sweep = write_sweep(tmp_path / "lambda", seeds=3, episodes=120)
    sb3 = tmp_path / "sb3"
    for seed in range(3):
        write_sb3_marker(write_run(sb3 / f"seed{seed}", lam=1.0, seed=seed, learn_at=60), {"sb3": "2.x"})
    xv = write_table(tmp_path / "tables.csv", XV_COLUMNS, [
        {"model": f"Model 2 [path=path2__seed={s}] (trained on path2)", "run_dir": "x", "path": "path2", "trials": 20,
         "successes": 18 + s % 2, "success_rate": 0.9, "mean_abs_em": 0.10 + 0.01 * s, "mean_steps": 800,
         "robot": "p3at", "overrides": ""} for s in range(3)])
    base = write_table(tmp_path / "baseline.csv", BASELINE_COLUMNS, [
        {"path": "path2", "policy": "constant", "trials": 20, "successes": 20, "success_rate": 1.0,
         "mean_abs_em": 0.06, "mean_steps": 790, "kmp": 1, "kmi": 0, "kmd": 0, "kcp": 0, "kci": 0, "kcd": 0}])
    found = report.read_inputs([sweep, sb3, xv, base])
    sentences = report.summary_sentences(found)
    assert 5 <= len(sentences) <= 8, sentences
    lam, lsac, ours, laps, errors = sentences
    assert lam.startswith("λ study (lambda, λ = 0, 1, 3 seeds each): the final success rate's IQM ranges from ")
    assert lsac.startswith("LSAC-PID (λ = 1) against SAC-PID (λ = 0), lambda (3 vs 3 seeds, IQM [95 % CI] of "
                           "LSAC-PID vs SAC-PID): ")
    assert re.search(r"final success rate \(\d\.\d+ \[\d\.\d+, \d\.\d+\] vs \d\.\d+ \[\d\.\d+, \d\.\d+\], p = ", lsac)
    assert ours.startswith("Our agent vs SB3's SAC (lambda, λ=1, 120 episodes) (3 vs 3 seeds")
    assert "path2 55/60 (92% [82%, 97%]) vs 20/20 (100% [83%, 100%]) (Fisher p = " in laps
    assert "path2 0.110 [0.100, 0.120] vs 0.060; the fixed PID's lies below the models' interval on 1 of 1 paths." in errors
    # one seed a side: no verdict in the Summary, and the section shows values only
    one = write_sweep(tmp_path / "one", seeds=1)
    found = report.read_inputs([one])
    assert report.summary_sentences(found) == []
    section = report.lsac_vs_sac(found.groups)
    assert "too few seeds to test (1 and 1; at least 3 each needed), so the values only" in section
    assert "PoI" not in section.split("no PoI or test.")[1] and "Mann-Whitney" not in section


def test_transfer_sentence_gives_the_papers_laps_over_its_own_trials():
    """Tables 4 and 5's Summary line: our laps over our trials, the paper's over its 10 per path."""
    rows = [{"table": "5", "path": f"real{i}", "controller": c, "successes": 3, "trials": 3}
            for i in (1, 2) for c in ("LSAC-PID", "fixed-gain PID (P3-AT gains)")]
    [line] = report.transfer_sentences(rows)
    ours_paper = sum(paper.REAL_TABLES[("5", f"real{i}", "LSAC-PID")] for i in (1, 2))
    assert "LSAC-PID 6/6 " in line and f"(the paper: {ours_paper}/20)" in line, line
    assert line.count("the paper:") == 1  # the fixed PID is not in the paper


def set_columns(run_dir, **values):
    """Overwrite metrics.csv columns of a synthetic run: each a constant or a function of the row."""
    with open(run_dir / "metrics.csv", newline="") as f:
        reader = csv.DictReader(f)
        columns, rows = reader.fieldnames, list(reader)
    for row in rows:
        row.update({k: v(row) if callable(v) else v for k, v in values.items()})
    write_table(run_dir / "metrics.csv", columns, rows)


def write_variant_sweep(sweep, seeds, config, **columns):
    """A finished sweep of one setting (no swept key but the seed) at λ = 1 on path 2, whose
    config adds ``config`` to plain LSAC's, its runs' ``columns`` set (functions of the seed)."""
    import yaml

    from lsacpid.storage.rundir import DONE_FILE, SWEEP_FILE

    trials = {}
    for seed in range(seeds):
        run = write_run(sweep / f"seed={seed}", lam=1.0, seed=seed, n=120, learn_at=30)
        (run / "config.yaml").write_text(yaml.safe_dump({**config, "algo": {"lam": 1.0, **config.get("algo", {})},
                                                         "path": "path2", "seed": seed}))
        set_columns(run, **{k: f(seed) for k, f in columns.items()})
        (run / DONE_FILE).write_text("{}")
        trials[f"seed={seed}"] = {"overrides": [f"seed={seed}"], "swept": {"seed": str(seed)}}
    (sweep / SWEEP_FILE).write_text(yaml.safe_dump({"trials": trials}))
    return sweep


def test_smooth_gains_section_sets_each_variant_beside_plain_lsac_and_the_fixed_pid(tmp_path, monkeypatch):
    """make paper's study rows: CAPS, residual gains and a learned temperature, each beside the
    λ study's λ = 1 group (matched by setting) and the fixed-gain PID; IQMs, PoI over plain LSAC,
    and which beat the fixed PID on |e_m| at equal-or-better success, all from the numbers."""
    monkeypatch.setattr(seed_stats, "REPS", 100)  # 20 IQMs and 12 PoIs: within the time of a test
    sweep = write_sweep(tmp_path / "lambda", seeds=4, episodes=120)
    for run in sweep.glob("*/config.yaml"):
        run.write_text(run.read_text() + "path: path2\n")
        set_columns(run.parent, gain_tv=3.0, omega_smoothness=0.009)
    caps = write_variant_sweep(tmp_path / "caps", 4, {"algo": {"name": "lsac_caps", "caps_temporal": 7.5,
                                                               "caps_spatial": 7.5, "caps_sigma": 0.025}},
                               gain_tv=lambda s: 1.0 + 0.1 * s, omega_smoothness=lambda s: 0.005)
    residual = write_variant_sweep(tmp_path / "residual", 4, {"control": {"centre": [2.0, 0.3, 3.0, 2.0, 0.5, 3.0]}},
                                   gain_tv=lambda s: 2.0, mean_abs_em=lambda s: (lambda row: 0.5))
    auto = write_variant_sweep(tmp_path / "auto_alpha", 2, {"algo": {"auto_alpha": True}}, gain_tv=lambda s: 3.0)
    ablation = write_variant_sweep(tmp_path / "obs_prev_reward", 1, {"env": {"obs_prev_reward": True}})  # no variant
    base = write_table(tmp_path / "baseline.csv", BASELINE_COLUMNS, [
        {"path": "path2", "policy": "constant", "trials": 20, "successes": 18, "success_rate": 0.9,
         "mean_abs_em": 0.05, "mean_steps": 790, "kmp": 2, "kmi": 0.3, "kmd": 3, "kcp": 2, "kci": 0.5, "kcd": 3}])
    found = report.read_inputs([sweep, ablation, caps, residual, auto, base])
    [(plain, variants)] = report.smooth_gain_sets(found.sweeps, found.groups)
    assert plain.label == "lambda: λ=1" and [v.label for v in variants] == ["caps", "residual", "auto_alpha"]
    text = report.smooth_gains_text(plain, variants, found.baseline)
    lines = text.splitlines()
    assert lines[2] == ("| runs | adds | seeds | final success rate | convergence episode | final mean abs e_m | "
                        "final return | final gain_tv | final omega_smoothness |")
    rows = {line.split(" | ")[0][2:]: line.split(" | ")[1:] for line in lines[4:9]}
    assert rows["lambda: λ=1"][:2] == ["plain LSAC", "4"] and rows["lambda: λ=1"][6].startswith("3 [3, 3] (n=4)")
    assert rows["caps"][:2] == ["CAPS (λ_T 7.5, λ_S 7.5, σ 0.025)", "4"]
    assert rows["caps"][6].startswith("1.15 [")  # IQM of 1.0, 1.1, 1.2, 1.3: the middle two's mean
    assert rows["residual"][:2] == ["residual gains (±0.25 of each range)", "4"] and rows["residual"][4] == "0.5 [0.5, 0.5] (n=4)"
    assert rows["auto_alpha"][:3] == ["learned temperature", "2", "0.91 (n=2 < 3: no CI)"]
    assert lines[8] == ("| fixed-gain PID (constant) | - | - | 0.9 (18/20 tests) | - | 0.05 | - | 0 (constant gains) "
                        "| - |")
    # PoI over plain LSAC, with 4 seeds a side: complete separation on both smoothness scores
    assert re.search(r"^\| caps \| (.*, p = .* \| ){4}1\.00 \[1\.00, 1\.00\], p = 0\.0\d+ \| 1\.00 \[1\.00, 1\.00\], "
                     r"p = 0\.0\d+ \|$", text, re.M)
    assert re.search(r"^\| residual \| (.* \| ){2}0\.00 \[0\.00, 0\.00\], p = 0\.0\d+ \| .* \| - \|$", text, re.M)
    assert "- caps against plain LSAC: better on final gain_tv, final omega_smoothness (4 vs 4 seeds)." in text
    assert "- residual against plain LSAC: better on final gain_tv; worse on final mean abs e_m (4 vs 4 seeds)." in text
    assert "- auto_alpha: too few seeds to test (at least 3 a side needed), so the values only, no PoI or test." in text
    assert ("- Groups beating the fixed-gain PID on path2 (mean |e_m| 0.05 at success 0.9) on mean |e_m| at "
            "equal-or-better success: lambda: λ=1, caps, auto_alpha of 4 groups (") in text
    summary = report.smooth_gains_sentence(plain, variants, found.baseline)  # the Summary's line (test_make: its place)
    assert summary.startswith("Smooth gains and residual learning against plain LSAC (lambda: λ=1, 4 seeds), final "
                              "gain_tv IQM [95 % CI]: lambda: λ=1 3 [3, 3], caps 1.15 [")
    assert summary.endswith(", auto_alpha 3, fixed-gain PID 0; beating the fixed-gain PID on path2 (mean |e_m| 0.05 "
                            "at success 0.9) on mean |e_m| at equal-or-better success: lambda: λ=1, caps, auto_alpha "
                            "of 4 groups.")
    # a variant of another budget has no plain LSAC to stand beside: no section
    found = report.read_inputs([write_sweep(tmp_path / "short", seeds=1, episodes=100), caps])
    assert report.smooth_gain_sets(found.sweeps, found.groups) == []


def test_the_smooth_gains_contender_is_the_sweep_of_highest_final_success_then_lowest_e_m(tmp_path, capsys):
    """make paper's robustness step tests one smooth-gains sweep beside the others: the rule reads
    the training scores alone (IQM final success, then IQM |e_m|), and writes the chosen runs."""
    from lsacpid.experiments import smooth_contender

    ok, em = (lambda s: (lambda row: 1)), (lambda v: (lambda s: (lambda row: v)))
    caps = write_variant_sweep(tmp_path / "caps", 3, {"algo": {"caps_temporal": 7.5}}, success=lambda s: (lambda row: 0),
                               mean_abs_em=em(0.01))  # the lowest |e_m|, but never a success
    residual = write_variant_sweep(tmp_path / "residual", 3, {"control": {"centre": [2.0, 0.3, 3.0, 2.0, 0.5, 3.0]}},
                                   success=ok, mean_abs_em=em(0.2))
    auto = write_variant_sweep(tmp_path / "auto_alpha", 3, {"algo": {"auto_alpha": True}}, success=ok,
                               mean_abs_em=em(0.1))  # residual's success, lower |e_m|: chosen
    ranked = smooth_contender.rank([caps, residual, auto])
    assert [s.name for s, _, _ in ranked] == ["auto_alpha", "residual", "caps"]
    assert ranked[0][2] == pytest.approx((1.0, 0.1)) and ranked[2][2][0] == 0.0
    out = tmp_path / "contender.txt"
    assert smooth_contender.main([str(caps), str(residual), str(auto), "--out", str(out)]) == 0
    assert out.read_text().splitlines() == [str(auto / f"seed={s}") for s in range(3)]
    assert capsys.readouterr().out.startswith("smooth-gains contender for robustness: auto_alpha (IQM final success / "
                                              "mean |e_m|: auto_alpha 1 / 0.1 (3 seeds); residual 1 / 0.2 (3 seeds); "
                                              "caps 0 / 0.01 (3 seeds)) -> ")
    # bad input: one line, exit 2, nothing written
    out.unlink()
    for args in ([str(caps), str(tmp_path / "nosuch")], [str(caps / "seed=0")], [str(caps), "--out", str(tmp_path)]):
        args = args if "--out" in args else [*args, "--out", str(out)]
        assert smooth_contender.main(args) == 2 and not out.exists()
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1, err
