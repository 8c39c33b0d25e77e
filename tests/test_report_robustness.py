"""The report's robustness section (``report_robustness``) from a small fake ``robustness.csv``:
contenders over seeds per condition, the PoI of the best learned contender over the robust
fixed PID, the held-out marking and a verdict that follows the numbers either way."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from lsacpid.cli import app
from lsacpid.config import compose, to_yaml
from lsacpid.experiments import report, robustness, seed_stats
from lsacpid.storage.fileio import write_csv

SEEDS = 4  # 4 against 4 seeds: an exact Mann-Whitney p of 0.029 when one side is always better
#: condition -> its grid values (wet_tile and pitch_down lie outside every trained/tuned range)
GRID = {"nominal": {}, "carpet": {"floor_friction": 0.8}, "wet_tile": {"floor_friction": 0.3},
        "pitch_down": {"pitch_error_deg": 3.0}}
#: (sweep, λ) -> (contender, the training's overrides); the residual sweep: make paper's smooth-gains contender
RUNS = {("lambda", 1): ("LSAC-PID, trained nominal", []), ("lambda", 0): ("SAC-PID, trained nominal", []),
        ("randomized", 1): ("LSAC-PID, trained randomised", ["sim=randomized"]),
        ("randomized", 0): ("SAC-PID, trained randomised", ["sim=randomized"]),
        ("residual", 1): ("LSAC-PID + residual gains, trained nominal", ["control.centre=[2,0.3,3,2,0.5,3]"])}


@pytest.fixture(autouse=True)
def fewer_bootstrap_reps(monkeypatch):
    monkeypatch.setattr(seed_stats, "REPS", 500)


@pytest.fixture(scope="module")
def controllers(tmp_path_factory) -> dict[str, list[Path]]:
    """make paper's layout: the λ study's and the randomised sweep's λ = 1 and 0 runs and the
    smooth-gains contender's (config only) and the fixed PIDs' gains files, seeds 0-3, by contender."""
    root = tmp_path_factory.mktemp("paper")
    found: dict[str, list[Path]] = {}
    for (sweep, lam), (name, extra) in RUNS.items():
        cfg = compose(["path=path2", f"algo.lam={lam}", *extra])
        for k in range(SEEDS):
            run = root / sweep / f"algo.lam={lam}__seed={k}"
            run.mkdir(parents=True)
            (run / "config.yaml").write_text(to_yaml(cfg).replace("\nseed: 0\n", f"\nseed: {k}\n"))
            found.setdefault(name, []).append(run)
    for tuned, name in (("nominal", "fixed PID, tuned nominal"), ("randomized", "fixed PID, tuned randomised")):
        (root / "fixed_pid" / tuned).mkdir(parents=True)
        found[name] = [root / "fixed_pid" / tuned / f"seed={k}.yaml" for k in range(SEEDS)]
    return found


def write_table(out: Path, controllers: dict[str, list[Path]], scores: dict[str, dict[str, tuple[int, float]]]) -> Path:
    """``OUT/robustness.csv`` (and a heat map stand-in) with per contender and condition the
    successes of 10 trials and the mean |e_m| of seed 0 on each of two paths (later seeds: one
    success less on odd seeds where below 10, |e_m| + 0.001 per seed); contenders not in
    ``scores`` get 5 successes at 0.2."""
    rows = []
    for name, sources in controllers.items():
        for k, source in enumerate(sources):
            for cond, values in GRID.items():
                ok, em = scores.get(name, {}).get(cond, (5, 0.2))
                ok = ok - k % 2 if ok < 10 else ok
                for path in ("path1", "path2"):
                    rows.append({"controller": str(source), "kind": "gains" if
                                 source.suffix == ".yaml" else "run", "source": str(source), "condition": cond,
                                 "path": path, "trials": 10, "successes": ok, "success_rate": ok / 10,
                                 "mean_abs_em": em + 0.001 * k, "mean_steps": 800.0,
                                 **{f"cond_{a}": v for a, v in values.items()}})
    out.mkdir()
    write_csv(out / robustness.CSV_NAME, robustness.COLUMNS, rows)
    (out / robustness.FIGURE_NAME).write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(2000))
    return out


LEARNED = "LSAC-PID, trained randomised"
FIXED = "fixed PID, tuned randomised"
#: the learned side laps wet tile, tracks tighter on nominal and pitch_down, ties on carpet
AHEAD = {cond: (10, 0.05) for cond in GRID}
BEHIND = {"nominal": (10, 0.08), "carpet": (10, 0.05), "wet_tile": (3, 0.1), "pitch_down": (10, 0.09)}


def section_of(text: str) -> str:
    return text.split("## Robustness")[1].split("\n## ")[0]


def test_the_section_tables_pois_held_out_conditions_and_a_verdict_that_follows_the_numbers(tmp_path, controllers):
    wins = write_table(tmp_path / "wins", controllers, {LEARNED: AHEAD, FIXED: BEHIND})
    out = tmp_path / "RESULTS.md"
    files = report.write_report([wins], out)
    text = out.read_text()
    section = section_of(text)
    names = ["fixed PID, tuned nominal", FIXED, "LSAC-PID + residual gains, trained nominal", "LSAC-PID, trained nominal",
             LEARNED, "SAC-PID, trained nominal", "SAC-PID, trained randomised"]
    assert section.count("| condition | " + " | ".join(names) + " |") == 2  # success and |e_m|
    assert "n per contender: " + ", ".join(f"{n} 4" for n in names) in section
    for held, cond in ((True, "wet_tile"), (True, "pitch_down"), (False, "carpet"), (False, "nominal")):
        assert (f"| {cond} (held out) |" in section) is held and (f"| {cond} |" in section) is not held, cond
    assert "| **all conditions** | " in section
    assert "| nominal | 0.45 [0.40, 0.50] (n=4) | 1.00 [1.00, 1.00] (n=4) | 0.45 " in section  # success IQMs
    # the PoI of the best learned contender (LSAC randomised) over the robust fixed PID, per condition
    pois = {line.split(" | ")[0][2:]: line for line in section.splitlines() if line.count("|") == 5}
    assert pois["wet_tile (held out)"].startswith("| wet_tile (held out) | 1.00 [1.00, 1.00], p = 0.019 |")
    assert pois["wet_tile (held out)"].endswith("| learned better |")
    assert pois["nominal"].endswith("| 1.00 [1.00, 1.00], p = 0.029 | learned better |")  # on |e_m|
    assert pois["carpet"].endswith("| not shown different |")
    assert "beats the fixed PID under 3 of 4 conditions (nominal, wet_tile, pitch_down), loses under 0 (none)" in section
    assert ("The answer on these tests: a learned gain schedule (LSAC-PID, trained randomised) beats the best fixed gains "
            "under nominal, wet_tile, pitch_down, 2 of them held out.") in section
    summary = text.split("## Summary")[1].split("\n## ")[0]
    assert (f"- Robustness (4 conditions, 2 of them held out, x paths path1, path2, 10 trials each), {LEARNED} "
            f"(4 seeds) against the {FIXED} (4 seeds): better under 3 (nominal, wet_tile, pitch_down), worse under 0 "
            "(none)") in summary
    figure = out.with_name("RESULTS_figures") / "robustness.png"
    assert figure in files and f"(RESULTS_figures/robustness.png)" in section

    # the same contenders with the numbers swapped: the fixed PID ahead, the answer the null
    loses = write_table(tmp_path / "loses", controllers, {LEARNED: BEHIND, FIXED: AHEAD})
    report.write_report([loses / robustness.CSV_NAME], out, force=True)  # the table itself is an input too
    section = section_of(out.read_text())
    assert "it beats the fixed PID under 0 of 4 conditions (none), loses under 3 (nominal, wet_tile, pitch_down)" in section
    assert "The answer on these tests: under none of the 4 conditions does a learned gain schedule beat the best " \
           "fixed gains (the null)." in section


def test_too_few_seeds_or_no_robust_fixed_pid_gives_no_verdict_and_bad_tables_are_one_line(tmp_path, controllers):
    few = {name: sources[:2] for name, sources in controllers.items()}
    study = write_table(tmp_path / "few", few, {LEARNED: AHEAD, FIXED: BEHIND})
    out = tmp_path / "few.md"
    report.write_report([study], out)
    section = section_of(out.read_text())
    assert "(n=2 < 3: no CI)" in section and "Not tested: LSAC-PID, trained randomised (the best learned contender, " \
        "2 seeds) and the fixed PID, tuned randomised (2 seeds) have too few seeds" in section
    assert "| wet_tile (held out) | 1.00 (no CI) | " in section
    no_fixed = {k: v for k, v in controllers.items() if k != FIXED}
    report.write_report([write_table(tmp_path / "no_fixed", no_fixed, {})], out, force=True)
    assert "Not answered: the table holds no fixed PID, tuned randomised" in out.read_text()
    # a table naming a run folder that is not there, and a seed twice: one line, exit 2, nothing written
    gone = dict(controllers, **{LEARNED: [tmp_path / "gone" / f"algo.lam=1__seed={k}" for k in range(SEEDS)]})
    twice = dict(controllers, **{FIXED: [controllers[FIXED][0], tmp_path / "other" / "randomized" / "seed=0.yaml"]})
    other = tmp_path / "budget" / "algo.lam=1__seed=9"  # LSAC randomised, another budget
    other.mkdir(parents=True)
    config = (controllers[LEARNED][0] / "config.yaml").read_text()
    assert "\n  episodes: 400\n" in config
    (other / "config.yaml").write_text(config.replace("\n  episodes: 400\n", "\n  episodes: 200\n"))
    budgets = dict(controllers, **{LEARNED: [*controllers[LEARNED], other]})
    for name, table, needle in (("gone", gone, "is not there"), ("twice", twice, "both fixed PID, tuned randomised, seed 0"),
                                ("budgets", budgets, "mixes training budgets (400 and 200 episodes")):
        folder = write_table(tmp_path / name, table, {})
        result = CliRunner().invoke(app, ["report", str(folder), "--out", str(tmp_path / f"{name}.md")])
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1 and needle in lines[0], result.output
        assert not (tmp_path / f"{name}.md").exists()
