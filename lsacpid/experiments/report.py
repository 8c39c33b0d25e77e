"""``lsacpid report``: one results document (markdown) written from run folders, sweep folders
and the table CSVs other commands write, with the paper's numbers beside ours.

Inputs (each classified by what it is, all read before anything is written):

- a sweep folder (``sweep.yaml``): its finished trials, grouped by their swept values other than
  the seed (``plots.sweep_groups``), each group one row of the training table; its figures
  (``plots.plot_sweep``); where it sweeps ``algo.lam`` and holds λ = 1 and λ = 0, the LSAC vs
  SAC comparison, and of its group with the setting (config but seed and folder) and episode
  count of a group of SB3 runs, the comparison of our agent with SB3's SAC;
- a run folder (``metrics.csv``): a group of one; a folder of run folders (e.g. one per seed of
  another trainer): one group;
- a group of our agent's runs whose setting adds CAPS, residual gains or a learned temperature
  (``_variant``) and a λ sweep's group of plain LSAC with the same setting otherwise: the
  smooth-gains section (both beside the fixed-gain PID of ``baseline --csv`` on their path);
- ``cross-validate``'s ``OUT.csv``: Tables 2 and 3 (each model on each path, over seeds);
- ``real-tables``' ``OUT.csv``: Tables 4 and 5;
- ``baseline --csv``'s file: the fixed-gain PID row beside Tables 2 and 3;
- ``robustness``' folder (or its ``robustness.csv``): the robustness section, contenders over
  seeds per operating condition and its verdict (``report_robustness``);
- a PNG written by another command (e.g. ``real-tables``' tracking-error figure): copied and
  linked.

Per-seed scores come from ``sweep_trials.trial_stats`` and are summarised with
``seed_stats`` (rliable: IQM with stratified-bootstrap 95 % CIs, probability of improvement,
performance profiles). The paper's numbers come from ``lsacpid.experiments.paper``. Figures are written to
``OUT_figures/`` beside the document and linked relatively. The compute section counts the
trainings read (distinct run folders), their CPU hours (the sum of each run's final ``wall_s``:
each training runs on one core) and the wall time during which at least one of them trained
(the union of the intervals [end - wall_s, end], end = the time ``metrics.csv`` was last
written; tests are not counted). The document names the git commit of the lsacpid source it
was written with. It holds no date, so that the same inputs give the same file.

It opens with a **Summary**: one generated sentence per finding (the λ study, LSAC vs SAC, ours
vs SB3, learned vs fixed gains, the mecanum robot and the real paths, smooth gains and residual
learning, robustness), each a verdict with its
numbers and 95 % intervals; a comparison with fewer than ``seed_stats.MIN_SEEDS`` seeds a side
gets its values only, no test. Each input run's training code (``code.json``,
``lsacpid.training.provenance``) is compared with the code the report runs with: inputs trained
with other result-making code are named in bold at the top, runs that record none are "unknown",
and runs copied or moved in from another folder are named in the inputs list.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lsacpid.errors import LsacpidError
from lsacpid.experiments import paper, report_robustness, seed_stats
from lsacpid.experiments.sweep_trials import LAMBDA_KEY
from lsacpid.storage import rundir
from lsacpid.storage.fileio import csv_reader
from lsacpid.training import provenance

FIGURES_SUFFIX = "_figures"
HEADER = "# LSAC-PID reproduction: results"


@dataclass
class Group:
    """Training runs summarised together (one swept value of a sweep, or a folder of runs)."""

    label: str
    swept: dict[str, str]
    runs: list[Path]
    stats: list[dict] = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    lam: float = math.nan
    episodes: int = 0  # the runs' episode count, 0 when they differ
    setting: str = ""  # the runs' config but for seed and folder (``_setting``), "" when they differ
    sb3: bool = False  # every run was trained by ``lsacpid train-sb3`` (SB3's SAC)
    variant: str = ""  # what the setting adds to plain LSAC (``_variant``: CAPS, residual gains, ...), "" for none
    paper_row: bool = False  # a λ of the paper's λ study on path 2: its numbers go beside ours
    iqms: dict[str, seed_stats.Estimate] = field(default_factory=dict)  # ``estimate``'s, by score key


def estimate(g: Group, key: str) -> seed_stats.Estimate:
    """The IQM [95 % CI] of score ``key`` over ``g``'s runs, bootstrapped once per group and
    score (the training table, the smooth-gains section and the Summary show the same)."""
    if key not in g.iqms:
        g.iqms[key] = seed_stats.iqm(seed_stats.run_scores(g.stats, key))
    return g.iqms[key]


@dataclass
class Inputs:
    """Everything the report reads, classified."""

    sweeps: list[tuple[Path, list[Group]]] = field(default_factory=list)
    groups: list[Group] = field(default_factory=list)
    cross_validation: list[dict] = field(default_factory=list)
    real_tables: list[dict] = field(default_factory=list)
    baseline: list[dict] = field(default_factory=list)
    fixed_pid: list[dict] = field(default_factory=list)  # search-gains' searches.csv rows
    figures: list[Path] = field(default_factory=list)
    robustness: list[report_robustness.Study] = field(default_factory=list)
    sources: list[tuple[str, str, list[Path]]] = field(default_factory=list)  # (input, what it is, its runs)


# ---------------------------------------------------------------- reading the inputs


def _csv_kind(path: Path) -> str | None:
    from lsacpid.baselines.fixed_gains import CSV_COLUMNS as BASELINE_COLUMNS
    from lsacpid.experiments.fixed_pid import COLUMNS as SEARCH_COLUMNS
    from lsacpid.experiments.real_tables import COLUMNS as REAL_COLUMNS

    with open(path, errors="replace") as f:
        head = f.readline().strip()
    for kind, columns in (("cross_validation", rundir.XV_COLUMNS), ("real_tables", REAL_COLUMNS),
                          ("baseline", BASELINE_COLUMNS), ("fixed_pid", SEARCH_COLUMNS)):
        if head.startswith(",".join(columns)):
            return kind
    return None


def _setting(run_dir: Path) -> str:
    """The run's config with its seed and folder left out, as one comparable string: two runs of
    the same setting (env, plant, reward, agent, budget) differ only there. "" if unreadable."""
    from lsacpid.config import load_run_config

    try:
        cfg = dataclasses.asdict(load_run_config(run_dir))
    except (OSError, LsacpidError):
        return ""
    del cfg["seed"], cfg["run"]["name"], cfg["run"]["out_dir"]
    return json.dumps(cfg, sort_keys=True, default=str)


#: The (node, key) of the config that a smooth-gains or residual variant sets (``algo=lsac_caps``
#: names its algo), left out when its setting is matched with plain LSAC's.
VARIANT_KEYS = (("algo", "name"), ("algo", "caps_temporal"), ("algo", "caps_spatial"), ("algo", "caps_sigma"),
                ("algo", "auto_alpha"), ("control", "centre"), ("control", "residual_range"))


def _variant(setting: str) -> str:
    """What a setting (``_setting``) adds to plain LSAC, "CAPS (λ_T 7.5, λ_S 7.5, σ 0.025) +
    residual gains (±0.25 of each range)", "learned temperature"; "" for none or no setting."""
    if not setting:
        return ""
    cfg = json.loads(setting)
    return " + ".join(full for _, full in report_robustness.variant_parts(cfg["algo"], cfg["control"]))


def _without_variant(setting: str) -> str:
    """A setting with the ``VARIANT_KEYS`` left out: a variant's equals plain LSAC's of the same
    env, plant, reward λ, path, agent and budget."""
    cfg = json.loads(setting)
    for node, key in VARIANT_KEYS:
        cfg[node].pop(key, None)
    return json.dumps(cfg, sort_keys=True)


def _group(label: str, swept: dict[str, str], runs: list[Path]) -> Group:
    from lsacpid.experiments.plots import resolved_lambda, trained_on
    from lsacpid.experiments.sweep_trials import trial_stats

    g = Group(label, swept, sorted(runs, key=str))
    g.stats = [trial_stats(r) for r in g.runs]
    g.paths = sorted({trained_on(r) for r in g.runs} - {""})
    lams = {resolved_lambda(r) for r in g.runs}
    g.lam = lams.pop() if len(lams) == 1 else math.nan
    budgets = {s["episodes"] for s in g.stats}
    g.episodes = budgets.pop() if len(budgets) == 1 else 0
    settings = {_setting(r) for r in g.runs}
    g.setting = settings.pop() if len(settings) == 1 else ""
    g.variant = _variant(g.setting)
    g.sb3 = bool(g.runs) and all(rundir.is_sb3_run(r) for r in g.runs)
    g.label += " (SB3's SAC)" if g.sb3 else ""
    g.paper_row = set(swept) == {LAMBDA_KEY} and g.paths == ["path2"]
    return g


def read_inputs(paths: Sequence[Path]) -> Inputs:
    """Classify and read every input; an input that is none of the known kinds is an error."""
    if not paths:
        raise LsacpidError("give at least one run folder, sweep folder or table CSV")
    found = Inputs()
    for p in map(Path, paths):
        if not p.exists():
            raise LsacpidError(f"no such file or folder: {p}")
        if p.is_dir() and rundir.is_sweep_dir(p):
            from lsacpid.experiments.plots import sweep_groups

            groups = [_group(f"{p.name}: {label}" if swept else p.name, swept, runs)
                      for label, (swept, runs) in sweep_groups(p).items()]
            if not groups:
                raise LsacpidError(f"{p}: no finished trials")
            found.sweeps.append((p, groups))
            found.groups += groups
            found.sources.append((str(p), f"sweep folder, {sum(len(g.runs) for g in groups)} finished trials",
                                  [r for g in groups for r in g.runs]))
        elif p.is_dir() and (p / rundir.METRICS_CSV).is_file():
            found.groups.append(_group(p.name, {}, [p]))
            found.sources.append((str(p), "run folder", [p]))
        elif report_robustness.table_file(p) is not None:
            study = report_robustness.read(p)
            found.robustness.append(study)
            found.sources.append((str(p), f"robustness table, {len(study.contenders)} contenders", study.runs))
        elif p.is_dir() and (runs := [d for d in sorted(p.iterdir()) if (d / rundir.METRICS_CSV).is_file()]):
            found.groups.append(_group(p.name, {}, runs))
            found.sources.append((str(p), f"folder of {len(runs)} run folders", runs))
        elif p.is_file() and p.suffix.lower() == ".csv" and (kind := _csv_kind(p)):
            getattr(found, kind).extend({**r, "source": str(p)} if kind == "fixed_pid" else r for r in csv_reader(p))
            found.sources.append((str(p), {"cross_validation": "cross-validate table", "real_tables": "real-tables table",
                                           "baseline": "baseline --csv table",
                                           "fixed_pid": "search-gains table"}[kind], []))
        elif p.is_file() and p.suffix.lower() == ".png":
            found.figures.append(p)
            found.sources.append((str(p), "figure", []))
        else:
            raise LsacpidError(f"{p}: not a sweep folder, run folder, folder of run folders, table CSV "
                               "(cross-validate, real-tables, baseline --csv, search-gains, robustness) or PNG figure")
    return found


# ---------------------------------------------------------------- numbers and tables


def _cell(value: float, fmt: str = ".3g") -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:{fmt}}"


def _paper_training(g: Group) -> str:
    if not g.paper_row:
        return "-"
    p = paper.training_numbers(g.lam)
    parts = [f"stable from {p['convergence_episode']}" if "convergence_episode" in p else "",
             f"{p['final_success_rate']:.0%} success" if "final_success_rate" in p else "",
             f"{p['steps_per_lap']} steps" if "steps_per_lap" in p else ""]
    return ", ".join(x for x in parts if x) or "-"


def training_table(groups: Sequence[Group]) -> tuple[str, dict[str, list[seed_stats.Estimate]]]:
    """The training table (IQM and 95 % CI of each score per group) and the estimates."""
    estimates: dict[str, list[seed_stats.Estimate]] = {s.key: [] for s in seed_stats.SCORES}
    lines = ["| runs | path | seeds | converged | " + " | ".join(s.label for s in seed_stats.SCORES)
             + " | paper (one run) |", "|---|---|---|---|" + "---|" * len(seed_stats.SCORES) + "---|"]
    for g in groups:
        converged = sum(not math.isnan(s["convergence_episode"]) for s in g.stats)
        cells = []
        for s in seed_stats.SCORES:
            e = estimate(g, s.key)
            estimates[s.key].append(e)
            cells.append(seed_stats.format_estimate(e))
        lines.append(f"| {g.label} | {', '.join(g.paths) or '-'} | {len(g.runs)} | {converged} | "
                     + " | ".join(cells) + f" | {_paper_training(g)} |")
    return "\n".join(lines) + "\n", estimates


def compare(x: Group, y: Group, name_x: str, name_y: str) -> str:
    """Group X against group Y on every score (IQMs, IQM difference and PoI with their 95 % CIs,
    Mann-Whitney p), each comparison also stated in one plain sentence."""
    if min(len(x.runs), len(y.runs)) < seed_stats.MIN_SEEDS:
        return values_only(x, y, name_x, name_y)
    lines = [f"{name_x} ({x.label}) against {name_y} ({y.label}); PoI = the probability that a run of "
             f"{name_x} is better than one of {name_y} (fewer episodes, fewer steps, lower |e_m| count as better); "
             f"IQM difference = {name_x} - {name_y}.", "",
             f"| score | {name_x} | {name_y} | IQM difference [95 % CI] | PoI [95 % CI] | Mann-Whitney p |",
             "|---|---|---|---|---|---|"]
    verdicts = []
    for s in seed_stats.SCORES:
        a, b = seed_stats.run_scores(x.stats, s.key), seed_stats.run_scores(y.stats, s.key)
        r = seed_stats.improvement(a, b, s.higher_is_better)
        diff = _cell(r.diff) + (f" [{r.diff_low:.3g}, {r.diff_high:.3g}]" if r.has_ci else " (no CI)")
        poi = _cell(r.poi, ".2f") + (f" [{r.poi_low:.2f}, {r.poi_high:.2f}]" if r.has_ci else " (no CI)")
        lines.append(f"| {s.label} | {seed_stats.format_estimate(estimate(x, s.key))} | "
                     f"{seed_stats.format_estimate(estimate(y, s.key))} | {diff} | {poi} | {_cell(r.p_value)} |")
        verdicts.append(f"- {seed_stats.verdict(name_x, name_y, s, r)}")
    return "\n".join([*lines, "", *verdicts]) + "\n"


def comparable_sets(groups: Sequence[Group]) -> dict[str, list[int]]:
    """Indices of the groups by what makes their scores comparable, "path2, 200 episodes":
    the training paths and the budget (convergence episodes of 200- and 400-episode runs, or of
    different paths, do not share an axis)."""
    sets: dict[str, list[int]] = {}
    for i, g in enumerate(groups):
        budget = f"{g.episodes} episodes" if g.episodes else "mixed budgets"
        sets.setdefault(f"{', '.join(g.paths) or 'unknown path'}, {budget}", []).append(i)
    return sets


def values_only(x: Group, y: Group, name_x: str, name_y: str) -> str:
    """Two groups, one of them with fewer than ``MIN_SEEDS`` runs: their values side by side, no
    PoI and no test (one run against one run shows no difference either way)."""
    lines = [f"{name_x} ({x.label}) and {name_y} ({y.label}): too few seeds to test ({len(x.runs)} and "
             f"{len(y.runs)}; at least {seed_stats.MIN_SEEDS} each needed), so the values only, no PoI or test.", "",
             f"| score | {name_x} | {name_y} |", "|---|---|---|"]
    for s in seed_stats.SCORES:
        a, b = estimate(x, s.key), estimate(y, s.key)
        lines.append(f"| {s.label} | {seed_stats.format_estimate(a)} | {seed_stats.format_estimate(b)} |")
    return "\n".join(lines) + "\n"


def _lambda_groups(groups: Sequence[Group]) -> dict[float, Group]:
    return {g.lam: g for g in groups if set(g.swept) == {LAMBDA_KEY}}


def lsac_vs_sac(groups: Sequence[Group]) -> str:
    """The LSAC (λ = 1) vs SAC (λ = 0) comparison of one λ sweep, per score, stated plainly."""
    by_lam = _lambda_groups(groups)
    if 1.0 not in by_lam or 0.0 not in by_lam:
        return ""
    c1, c0 = paper.COMPARISON[1.0], paper.COMPARISON[0.0]
    return (compare(by_lam[1.0], by_lam[0.0], "LSAC-PID", "SAC-PID") + "\n"
            f"The paper (one run each): LSAC-PID stable from episode {c1['convergence_episode']} at "
            f"{c1['final_success_rate']:.0%}, SAC-PID from {c0['convergence_episode']} at "
            f"{c0['final_success_rate']:.0%} (its comparison paragraph; its λ paragraph gives the same LSAC-PID run "
            f"as episode {paper.LAMBDA_SWEEP[1.0]['convergence_episode']}, the number in the training table; "
            "`lsacpid/experiments/paper.py`).\n")


def ours_vs_sb3_pairs(sweeps: Sequence[tuple[Path, list[Group]]], groups: Sequence[Group]
                      ) -> list[tuple[str, Group, Group]]:
    """(title, ours, SB3's) of each group of SB3 runs and the λ sweep's group of the same setting
    (the whole config but seed and folder: env, reward λ, path, agent, budget) and episode count
    (both finished): our agent against an independent SAC. A sweep of SB3 trials (``sweep-lambda
    --trainer sb3``) is never "ours". Each SB3 group is compared once, with the first sweep given
    that matches (make paper lists the λ study first; its real-tables sweep can share the setting
    when the budgets are equal)."""
    found = []
    for sb3 in (g for g in groups if g.sb3 and g.setting):
        for sweep, members in sweeps:
            ours = _lambda_groups(members).get(sb3.lam)
            if ours is not None and not ours.sb3 and ours.setting == sb3.setting and ours.episodes == sb3.episodes:
                found.append((f"Our agent vs SB3's SAC ({sweep.name}, λ={sb3.lam:g}, {sb3.episodes} episodes)", ours, sb3))
                break
    return found


#: The scores of the smooth-gains section, in its columns' order.
SMOOTH_SCORES = tuple(seed_stats.SCORE_BY_KEY[k] for k in ("final_success_rate", "convergence_episode", "final_abs_em",
                                                          "final_return", "final_gain_tv", "final_omega_smoothness"))


def _plain_lsac(variant: Group, sweeps: Sequence[tuple[Path, list[Group]]]) -> Group | None:
    """The first λ sweep's group of plain LSAC (our agent, no variant) with ``variant``'s λ,
    episode count and setting but for the ``VARIANT_KEYS``; None if there is none."""
    for _, members in sweeps:
        plain = _lambda_groups(members).get(variant.lam)
        if (plain is not None and not plain.sb3 and not plain.variant and plain.setting
                and plain.episodes == variant.episodes
                and _without_variant(plain.setting) == _without_variant(variant.setting)):
            return plain
    return None


def smooth_gain_sets(sweeps: Sequence[tuple[Path, list[Group]]], groups: Sequence[Group]
                     ) -> list[tuple[Group, list[Group]]]:
    """(plain LSAC, its variants): each group of our agent's runs whose setting adds CAPS,
    residual gains or a learned temperature (``_variant``), under the plain LSAC group it
    changes (``_plain_lsac``: make paper's λ study, λ = 1, for its study rows)."""
    sets: dict[int, tuple[Group, list[Group]]] = {}
    for variant in (g for g in groups if g.variant and not g.sb3):
        plain = _plain_lsac(variant, sweeps)
        if plain is not None:
            sets.setdefault(id(plain), (plain, []))[1].append(variant)
    return list(sets.values())


def _fixed_row(baseline: Sequence[dict], paths: Sequence[str]) -> dict | None:
    """The fixed-gain PID's ``baseline --csv`` row of the one training path ``paths`` holds."""
    return next((r for r in baseline if [r["path"]] == list(paths)), None)


def _fixed_cells(row: dict) -> dict[str, str]:
    """The fixed-gain PID's values in the smooth-gains table, by score key: its test success
    rate and mean |e_m|, and gain_tv 0 for constant gains (none moves); the rest is not in
    ``baseline --csv``."""
    return {"final_success_rate": f"{float(row['success_rate']):.3g} ({row['successes']}/{row['trials']} tests)",
            "final_abs_em": f"{float(row['mean_abs_em']):.3g}",
            "final_gain_tv": "0 (constant gains)" if row["policy"] == "constant" else "-"}


def beats_fixed(g: Group, row: dict) -> bool:
    """Whether ``g`` tracks better than the fixed-gain PID ``row`` at equal-or-better success:
    its mean |e_m| IQM's 95 % interval (the IQM itself below ``MIN_SEEDS`` seeds) lies below the
    PID's, and its final success rate's reaches the PID's test success rate."""
    em, ok = estimate(g, "final_abs_em"), estimate(g, "final_success_rate")
    if em.n == 0 or ok.n == 0:
        return False
    return ((em.high if em.has_ci else em.iqm) < float(row["mean_abs_em"])
            and (ok.high if ok.has_ci else ok.iqm) >= float(row["success_rate"]))


def fixed_pid_verdict(groups: Sequence[Group], row: dict) -> str:
    """Which of ``groups`` beat the fixed-gain PID on mean |e_m| at equal-or-better success."""
    beat = [g.label for g in groups if beats_fixed(g, row)]
    return (f"beating the fixed-gain PID on {row['path']} (mean |e_m| {float(row['mean_abs_em']):.3g} at success "
            f"{float(row['success_rate']):.3g}) on mean |e_m| at equal-or-better success: "
            + (", ".join(beat) if beat else "none") + f" of {len(groups)} groups")


def _poi_cell(r: seed_stats.Improvement) -> str:
    """"0.92 [0.75, 1.00], p = 0.016": a PoI with its interval and Mann-Whitney p; "-" without an interval."""
    return f"{r.poi:.2f} [{r.poi_low:.2f}, {r.poi_high:.2f}], p = {r.p_value:.2g}" if r.has_ci else "-"


def _against_plain(v: Group, plain: Group) -> tuple[str, str]:
    """A PoI table row of variant ``v`` over plain LSAC on the ``SMOOTH_SCORES`` and one
    sentence on which of them ``v`` is better or worse (``seed_stats.finding``)."""
    results = {s.key: seed_stats.improvement(seed_stats.run_scores(v.stats, s.key),
                                             seed_stats.run_scores(plain.stats, s.key), s.higher_is_better)
               for s in SMOOTH_SCORES}
    by: dict[str, list[str]] = {"better": [], "worse": [], "none": []}
    for s in SMOOTH_SCORES:
        by[seed_stats.finding(results[s.key])].append(s.label)
    del by["none"]
    parts = [f"{k} on {', '.join(names)}" for k, names in by.items() if names]
    sentence = (f"{v.label} against plain LSAC: " + ("; ".join(parts) if parts else "no difference is shown on any score")
                + f" ({len(v.runs)} vs {len(plain.runs)} seeds).")
    return f"| {v.label} | " + " | ".join(_poi_cell(results[s.key]) for s in SMOOTH_SCORES) + " |", sentence


def smooth_gains_text(plain: Group, variants: Sequence[Group], baseline: Sequence[dict]) -> str:
    """The smooth-gains section of one plain LSAC group: its variants (CAPS, residual gains, a
    learned temperature) beside it and the fixed-gain PID on the same path, IQM [95 % CI] of the
    ``SMOOTH_SCORES``; the PoI of each variant over plain LSAC; which beat the fixed PID."""
    row = _fixed_row(baseline, plain.paths)
    labels = " | ".join(s.label for s in SMOOTH_SCORES)
    lines = [f"Each group of runs that adds CAPS, residual gains or a learned temperature to plain LSAC ({plain.label}: "
             "the same env, plant, λ, path, agent and budget otherwise), beside it and the fixed-gain PID on the same "
             "path. The runs' scores are those of the training table (the last 100 training episodes, the stochastic "
             "policy; return = the unshaped reward Σ r_t; gain_tv = the six gains' total variation per metre, each over "
             "its range; omega_smoothness = CAPS's Sm of the commanded ω; lower is better for both), IQM [95 % CI] over "
             "seeds; the fixed-gain PID's are of its test trials (`lsacpid baseline --csv`: one deterministic "
             "controller, no seeds), which do not record its return or ω smoothness.", "",
             f"| runs | adds | seeds | {labels} |", "|---|---|---|" + "---|" * len(SMOOTH_SCORES)]
    for g in (plain, *variants):
        cells = [seed_stats.format_estimate(estimate(g, s.key)) for s in SMOOTH_SCORES]
        lines.append(f"| {g.label} | {g.variant or 'plain LSAC'} | {len(g.runs)} | " + " | ".join(cells) + " |")
    if row is not None:
        fixed = _fixed_cells(row)
        lines.append(f"| fixed-gain PID ({row['policy']}) | - | - | "
                     + " | ".join(fixed.get(s.key, "-") for s in SMOOTH_SCORES) + " |")
    tested = [v for v in variants if min(len(v.runs), len(plain.runs)) >= seed_stats.MIN_SEEDS]
    lines.append("")
    if tested:
        rows, sentences = zip(*(_against_plain(v, plain) for v in tested))
        lines += [f"Probability of improvement over plain LSAC (PoI: P(a run of the row is better than one of "
                  f"{plain.label}) [95 % CI], Mann-Whitney p):", "", f"| runs | {labels} |",
                  "|---|" + "---|" * len(SMOOTH_SCORES), *rows, "", *(f"- {x}" for x in sentences)]
    untested = [v.label for v in variants if v not in tested]
    if untested:
        lines.append(f"- {', '.join(untested)}: too few seeds to test (at least {seed_stats.MIN_SEEDS} a side needed), "
                     "so the values only, no PoI or test.")
    lines.append(f"- Groups {fixed_pid_verdict([plain, *variants], row)} (mean |e_m|: the IQM's 95 % interval below "
                 f"the PID's, the IQM itself below {seed_stats.MIN_SEEDS} seeds; success: the final success rate's "
                 "interval, or IQM, reaching the PID's)." if row is not None else
                 f"- No fixed-gain PID row for {', '.join(plain.paths) or 'the training path'} among the inputs "
                 "(`lsacpid baseline --csv`).")
    return "\n".join(lines) + "\n"


def smooth_gains_sentence(plain: Group, variants: Sequence[Group], baseline: Sequence[dict]) -> str:
    """The Summary's line of the smooth-gains section: each group's final gain_tv IQM [95 % CI],
    and which beat the fixed-gain PID on mean |e_m| at equal-or-better success."""
    tv = ", ".join(f"{g.label} {_est(estimate(g, 'final_gain_tv'))}"
                   for g in (plain, *variants))
    row = _fixed_row(baseline, plain.paths)
    fixed = "" if row is None else ((", fixed-gain PID 0" if row["policy"] == "constant" else "")
                                    + f"; {fixed_pid_verdict([plain, *variants], row)}")
    return (f"Smooth gains and residual learning against plain LSAC ({plain.label}, {len(plain.runs)} seeds), final "
            f"gain_tv IQM [95 % CI]: {tv}{fixed}.")


_MODEL = re.compile(r"Model (\d+)")
_TRAINED = re.compile(r"\(trained on ([^)]+)\)\s*$")


def sim_tables(rows: Sequence[dict], baseline: Sequence[dict]) -> str:
    """Tables 2 and 3: each model (over its seeds) on each tested path, the paper's number
    beside ours, and the fixed-gain PID on the same paths."""
    cells: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        model = _MODEL.search(r["model"])
        trained = _TRAINED.search(r["model"])
        name = f"Model {model.group(1)}" if model else r["model"]
        name += f" (trained on {trained.group(1)})" if trained else ""
        cells.setdefault((name, r["path"]), []).append(r)
    lines = ["| model | tested on | seeds | successes (per seed) | total | mean abs e_m | steps per lap | paper |",
             "|---|---|---|---|---|---|---|---|"]
    for (name, path), members in cells.items():
        ok = [int(r["successes"]) for r in members]
        trials = [int(r["trials"]) for r in members]
        model = _MODEL.search(name)
        ref = paper.sim_table_successes(int(model.group(1)), path) if model else None
        ref_text = f"{ref[1]}/{paper.SIM_TRIALS} (Table {ref[0]})" if ref else "-"
        em = np.nanmean([float(r["mean_abs_em"] or "nan") for r in members])
        steps = [float(r["mean_steps"]) for r in members if r["mean_steps"]]
        lines.append(f"| {name} | {path} | {len(members)} | {', '.join(map(str, ok))} | {sum(ok)}/{sum(trials)} "
                     f"({sum(ok) / max(sum(trials), 1):.0%}) | {em:.4f} | {_cell(np.mean(steps) if steps else math.nan, '.0f')} "
                     f"| {ref_text} |")
    for r in baseline:
        lines.append(f"| fixed-gain PID ({r['policy']}) | {r['path']} | - | - | {r['successes']}/{r['trials']} "
                     f"({float(r['success_rate']):.0%}) | {float(r['mean_abs_em']):.4f} | "
                     f"{_cell(float(r['mean_steps'] or 'nan'), '.0f')} | - |")
    return "\n".join(lines) + "\n"


def real_tables_text(rows: Sequence[dict]) -> str:
    """Tables 4 and 5 as ``real-tables`` measured them, the paper's number from ``lsacpid.experiments.paper``."""
    lines = ["| table | path | controller | successes | paper | mean abs e_m | steps per lap |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        ref = paper.REAL_TABLES.get((r["table"], r["path"], r["controller"]))
        lines.append(f"| {r['table']} | {r['path']} | {r['controller']} | {r['successes']}/{r['trials']} | "
                     f"{'-' if ref is None else f'{ref}/{paper.REAL_TRIALS}'} | {float(r['mean_abs_em']):.4f} | "
                     f"{_cell(float(r['mean_steps'] or 'nan'), '.0f')} |")
    return "\n".join(lines) + "\n"


def compute_used(run_dirs: Sequence[Path]) -> tuple[int, float, float]:
    """(trainings, CPU hours, wall hours with at least one training running) of run folders."""
    from lsacpid.storage.metrics import read_metrics_csv

    intervals, cpu = [], 0.0
    for run in run_dirs:
        metrics = run / rundir.METRICS_CSV
        wall = read_metrics_csv(metrics).get("wall_s", np.array([]))
        seconds = float(wall[-1]) if wall.size and not math.isnan(wall[-1]) else 0.0
        cpu += seconds
        end = metrics.stat().st_mtime
        intervals.append((end - seconds, end))
    covered, reach = 0.0, -math.inf
    for start, end in sorted(intervals):
        if end > reach:
            covered += end - max(start, reach)
            reach = end
    return len(run_dirs), cpu / 3600.0, covered / 3600.0


# ---------------------------------------------------------------- which code the runs were trained with


def run_code(run: Path, now_sha: str) -> tuple[str, list[str]]:
    """(``same``, ``differs`` or ``unknown``, the commits it was trained at) of a run against the
    result-making code digest ``now_sha``; ``differs`` when any of its training segments differs."""
    records = provenance.recorded(run)
    if records is None:
        return "unknown", []
    same = all(r.get("code_sha") == now_sha for r in records)
    return ("same" if same else "differs"), [str(r.get("commit", "?")) for r in records]


def copied_from(run: Path) -> Path | None:
    """Where a run was trained, when that is not where it is now (copied or moved in): its
    config's ``run.out_dir / run.name`` (a relative ``out_dir`` is compared by its last parts)."""
    import yaml

    try:
        cfg = yaml.safe_load((run / rundir.CONFIG_FILE).read_text())["run"]
        trained = Path(str(cfg["out_dir"])) / str(cfg["name"])
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None
    here = run.resolve()
    if trained.is_absolute():
        return None if trained == here else trained
    return None if here.parts[-len(trained.parts):] == trained.parts else trained


def code_lines(found: Inputs, commit: str) -> list[str]:
    """The top of the document: which inputs were trained with other result-making code (bold),
    which record none, or that all match."""
    now = provenance.code_digest()
    differs, unknown, total = [], [], 0
    for src, _, runs in found.sources:
        status = [run_code(r, now)[0] for r in runs]
        total += len(status)
        if status.count("differs"):
            differs.append(f"`{src}` ({status.count('differs')} of {len(status)})")
        if status.count("unknown"):
            unknown.append(f"`{src}` ({status.count('unknown')} of {len(status)})")
    lines = []
    if differs:
        lines.append(f"**Trained with other code: runs of {', '.join(differs)} were trained with result-making code "
                     f"({provenance.RESULT_CODE_TEXT}) that differs from this report's (`{commit}`); their numbers "
                     "need not be what the current code gives.**")
    if unknown:
        lines.append(f"Runs of {', '.join(unknown)} record no training code (no `{provenance.CODE_FILE}`: trained "
                     "before lsacpid recorded it): whether they match the current code is unknown.")
    if total and not differs and not unknown:
        lines.append(f"All {total} input runs were trained with this report's result-making code "
                     f"({provenance.RESULT_CODE_TEXT}).")
    return [line for x in lines for line in (x, "")]


def source_line(src: str, what: str, runs: list[Path], now_sha: str) -> str:
    """One entry of the inputs list: what it is, the commits its runs were trained at (and how
    many match the current code), and the runs copied or moved in."""
    if not runs:
        return f"- `{src}`: {what}"
    checked = [run_code(r, now_sha) for r in runs]
    commits = sorted({c for _, cs in checked for c in cs})
    status = {k: sum(st == k for st, _ in checked) for k in ("same", "differs", "unknown")}
    counts = ", ".join(f"{n} {k}" for k, n in status.items() if n)
    text = f"- `{src}`: {what}; trained at {', '.join(f'`{c}`' for c in commits) or 'unknown commits'} ({counts})"
    copies = [(r, c) for r in runs if (c := copied_from(r)) is not None]
    if copies:
        text += "; copied or moved in: " + ", ".join(f"`{r.name}` (trained as `{c}`)" for r, c in copies)
    return text


# ---------------------------------------------------------------- the summary


def _est(e: seed_stats.Estimate, digits: str = ".3g") -> str:
    return f"{e.iqm:{digits}} [{e.low:{digits}}, {e.high:{digits}}]" if e.has_ci else f"{e.iqm:{digits}}"


def _proportion(successes: int, trials: int) -> str:
    """"57/60 (95 % [86, 99])": successes with the exact (Clopper-Pearson) 95 % interval."""
    from scipy.stats import binomtest

    if trials == 0:
        return "0/0"
    ci = binomtest(successes, trials).proportion_ci(confidence_level=seed_stats.CONFIDENCE, method="exact")
    return f"{successes}/{trials} ({successes / trials:.0%} [{ci.low:.0%}, {ci.high:.0%}])"


def _fisher(a: tuple[int, int], b: tuple[int, int]) -> float:
    """Two-sided Fisher exact p of two success counts (successes, trials)."""
    from scipy.stats import fisher_exact

    return float(fisher_exact([[a[0], a[1] - a[0]], [b[0], b[1] - b[0]]])[1])


def comparison_sentence(x: Group, y: Group, name_x: str, name_y: str, what: str) -> str | None:
    """One sentence: on which scores X is better, worse, or not shown different from Y, each
    with both IQMs, their 95 % CIs and the Mann-Whitney p; None below ``MIN_SEEDS`` seeds a side."""
    if min(len(x.runs), len(y.runs)) < seed_stats.MIN_SEEDS:
        return None
    by: dict[str, list[str]] = {"better": [], "worse": [], "none": []}
    for s in seed_stats.SCORES:
        a, b = seed_stats.run_scores(x.stats, s.key), seed_stats.run_scores(y.stats, s.key)
        r = seed_stats.improvement(a, b, s.higher_is_better)
        by[seed_stats.finding(r)].append(f"{s.label} ({_est(estimate(x, s.key))} vs {_est(estimate(y, s.key))}, "
                                         f"p = {r.p_value:.2g})")
    parts = [f"{name_x} is {k} on {' and '.join(v)}" for k, v in by.items() if v and k != "none"]
    if by["none"]:
        parts.append(f"no difference is shown on {' or '.join(by['none'])}")
    return (f"{what} ({len(x.runs)} vs {len(y.runs)} seeds, IQM [95 % CI] of {name_x} vs {name_y}): "
            + "; ".join(parts) + ".")


def lambda_sentence(sweep: Path, groups: Sequence[Group]) -> str | None:
    """The λ study: the range of the final success rate's IQM over λ, and whether the intervals
    all overlap (no λ shown better); None with fewer than two λ of ``MIN_SEEDS`` seeds."""
    by_lam = {lam: g for lam, g in sorted(_lambda_groups(groups).items()) if len(g.runs) >= seed_stats.MIN_SEEDS}
    if len(by_lam) < 2:
        return None
    est = {lam: estimate(g, "final_success_rate") for lam, g in by_lam.items()}
    lo, hi = min(est, key=lambda k: est[k].iqm), max(est, key=lambda k: est[k].iqm)
    overlap = max(e.low for e in est.values()) <= min(e.high for e in est.values())
    seeds = sorted({len(g.runs) for g in by_lam.values()})
    return (f"λ study ({sweep.name}, λ = {', '.join(f'{k:g}' for k in by_lam)}, {'-'.join(map(str, seeds))} seeds "
            f"each): the final success rate's IQM ranges from {_est(est[lo])} at λ = {lo:g} to {_est(est[hi])} at "
            f"λ = {hi:g}; " + ("every interval overlaps every other, so no λ is shown better."
                              if overlap else "not every interval overlaps the others."))


def _trained_path(model: str) -> str:
    m = _TRAINED.search(model)
    return m.group(1) if m else ""


def fixed_pid_sentences(rows: Sequence[dict], baseline: Sequence[dict]) -> list[str]:
    """Learned gains (each model on the path it was trained on, over its seeds) against the
    fixed-gain PID on the same path: laps with exact intervals and Fisher's p, and mean |e_m|
    (the IQM over seeds with its CI) against the fixed PID's."""
    fixed = {r["path"]: r for r in baseline}
    own = {}
    for r in rows:
        if _trained_path(r["model"]) == r["path"] and r["path"] in fixed:
            own.setdefault(r["path"], []).append(r)
    if not own:
        return []
    laps, errors, lower = [], [], 0
    for path, members in sorted(own.items()):
        ok, n = sum(int(r["successes"]) for r in members), sum(int(r["trials"]) for r in members)
        f_ok, f_n = int(fixed[path]["successes"]), int(fixed[path]["trials"])
        laps.append(f"{path} {_proportion(ok, n)} vs {_proportion(f_ok, f_n)} (Fisher p = {_fisher((ok, n), (f_ok, f_n)):.2g})")
        em = seed_stats.iqm(np.array([[float(r["mean_abs_em"])] for r in members]))
        f_em = float(fixed[path]["mean_abs_em"])
        lower += bool(em.has_ci and f_em < em.low)
        errors.append(f"{path} {_est(em, '.3f')} vs {f_em:.3f}")
    seeds = sorted({len(m) for m in own.values()})
    return [f"Learned against fixed gains (each model on the path it was trained on, {'-'.join(map(str, seeds))} "
            f"seeds, against the fixed-gain PID on the same trials), laps: " + "; ".join(laps) + ".",
            "Mean |e_m| of those tests, the models' IQM over seeds [95 % CI] vs the fixed-gain PID: "
            + "; ".join(errors) + f"; the fixed PID's lies below the models' interval on {lower} of {len(errors)} paths."]


def transfer_sentences(rows: Sequence[dict]) -> list[str]:
    """Tables 4 and 5 (Model 2 trained on the P3-AT, tested on the mecanum robot on the real
    paths): each controller's laps over the table's paths with exact intervals, the paper's, and
    Fisher's p of LSAC-PID against the fixed-gain PID."""
    out = []
    for table in sorted({r["table"] for r in rows}):
        members = [r for r in rows if r["table"] == table]
        paths = sorted({r["path"] for r in members})
        counts: dict[str, tuple[int, int]] = {}
        paper_ok: dict[str, tuple[int, int]] = {}
        for r in members:
            ok, n = counts.get(r["controller"], (0, 0))
            counts[r["controller"]] = (ok + int(r["successes"]), n + int(r["trials"]))
            ref = paper.REAL_TABLES.get((r["table"], r["path"], r["controller"]))
            if ref is not None:  # the paper ran paper.REAL_TRIALS trials per path
                ok, n = paper_ok.get(r["controller"], (0, 0))
                paper_ok[r["controller"]] = (ok + ref, n + paper.REAL_TRIALS)
        parts = [f"{c} {_proportion(*counts[c])}" + (f" (the paper: {paper_ok[c][0]}/{paper_ok[c][1]})" if c in paper_ok else "")
                 for c in counts]
        fixed = next((c for c in counts if c.startswith("fixed")), None)
        test = ""
        if fixed and "LSAC-PID" in counts:
            test = f"; LSAC-PID against the fixed-gain PID: Fisher p = {_fisher(counts['LSAC-PID'], counts[fixed]):.2g}"
        out.append(f"Table {table}, the mecanum robot on {', '.join(paths)} (models trained on the P3-AT), laps: "
                   + ", ".join(parts) + test + ".")
    return out


def summary_sentences(found: Inputs) -> list[str]:
    """The Summary: at most 9 generated verdicts, in the order the paper makes its claims, then
    the smooth-gains rows and the robustness study (beyond the paper)."""
    sentences = []
    for sweep, groups in found.sweeps:
        sentences.append(lambda_sentence(sweep, groups))
        by_lam = _lambda_groups(groups)
        if 1.0 in by_lam and 0.0 in by_lam:
            sentences.append(comparison_sentence(by_lam[1.0], by_lam[0.0], "LSAC-PID", "SAC-PID",
                                                 f"LSAC-PID (λ = 1) against SAC-PID (λ = 0), {sweep.name}"))
    for title, ours, sb3 in ours_vs_sb3_pairs(found.sweeps, found.groups):
        sentences.append(comparison_sentence(ours, sb3, "ours", "SB3", title))
    sentences += fixed_pid_sentences(found.cross_validation, found.baseline)
    sentences += transfer_sentences(found.real_tables)
    sentences += [smooth_gains_sentence(plain, variants, found.baseline)
                  for plain, variants in smooth_gain_sets(found.sweeps, found.groups)]
    sentences += [report_robustness.summary_sentence(study) for study in found.robustness]
    return [x for x in sentences if x][:9]


# ---------------------------------------------------------------- the document


def figures_dir(out: Path) -> Path:
    return out.with_name(out.stem + FIGURES_SUFFIX)


def check_out(out: Path, force: bool) -> None:
    """``--out`` must be a ``.md`` file in an existing folder; it and its figures folder are
    replaced only with ``force``."""
    if out.suffix.lower() != ".md":
        raise LsacpidError(f"--out: expected a .md file name, got {out.name}")
    if not out.parent.is_dir():
        raise LsacpidError(f"--out: folder does not exist: {out.parent}")
    if out.is_dir():
        raise LsacpidError(f"--out: {out} is a folder; give a file name")
    for target in (out, figures_dir(out)):
        if target.exists() and not force:
            raise LsacpidError(f"--out: {target} exists; pass --force to replace it")


def write_report(paths: Sequence[Path], out: Path, force: bool = False) -> list[Path]:
    """Read every input, then write ``out`` and its figures; returns the files written."""
    from lsacpid.experiments import plots

    check_out(out, force)
    found = read_inputs(paths)
    figs = figures_dir(out)
    staging = figs.with_name(figs.name + ".tmp")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()

    def link(png: Path, caption: str) -> str:
        return f"![{caption}]({os.path.relpath(figs / png.relative_to(staging), out.parent)})"

    commit = provenance.git_commit()
    sections = [HEADER, "", f"Written by `lsacpid report` on lsacpid commit `{commit}` from the inputs listed at "
                "the end; nothing in it is typed by hand. The paper's numbers are `lsacpid/experiments/paper.py`'s, each cited "
                "there to the paper's text or table.", "", *code_lines(found, commit)]
    summary = summary_sentences(found)
    if summary:
        sections += ["## Summary", "", *(f"- {x}" for x in summary), "",
                     f"Each verdict: X is better or worse where the probability of improvement's 95 % interval excludes "
                     f"0.5 and the Mann-Whitney p is below {seed_stats.ALPHA} (comparisons of {seed_stats.MIN_SEEDS} or "
                     "more seeds a side); laps with their exact 95 % interval and Fisher's exact p. The sections below "
                     "give every number.", ""]
    if found.groups:
        table, estimates = training_table(found.groups)
        sections += ["## Training over seeds (the paper's Figs. compare and lambda)", "",
                     "Per group of runs: the interquartile mean (IQM) over seeds of each run's final rolling success "
                     "rate (last 100 episodes), convergence episode (from it on the rolling rate stays at >= 95 % of "
                     "its final value; a run that never succeeded at the end counts as its budget + 1), steps per lap "
                     "(successful episodes among the last 100), and mean |e_m|, return (of the unshaped reward), "
                     "gain_tv (the six gains' total variation per metre) and omega_smoothness (CAPS's Sm of the "
                     "commanded ω) over the last 100 episodes, with rliable's "
                     f"stratified-bootstrap 95 % CI (none below {seed_stats.MIN_SEEDS} seeds). The paper's numbers are "
                     "of one run each.", "", table]
        titles = {s.key: s.label for s in seed_stats.SCORES}
        sets = comparable_sets(found.groups)
        for name, members in sets.items():
            groups = [found.groups[i] for i in members]
            stem = "" if len(sets) == 1 else "_" + re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_")
            labels = [g.label for g in groups]
            chosen = {k: [v[i] for i in members] for k, v in estimates.items()}
            png = plots.plot_score_estimates(labels, chosen, titles, staging, f"iqm{stem}")[0]
            sections += [f"Runs trained on {name}:", "", link(png, f"IQM and 95 % CI per group, {name}"), ""]
            success = {g.label: seed_stats.run_scores(g.stats, "final_success_rate") for g in groups}
            conv = {g.label: seed_stats.run_scores(g.stats, "convergence_episode") for g in groups}
            last = max((float(v.max()) for v in conv.values() if v.size), default=1.0)
            rates, episodes = np.linspace(0, 1, 51), np.linspace(1, last, 51)
            panels = [("final success rate τ (fraction of runs above)", rates,
                       *seed_stats.performance_profiles(success, rates)),
                      ("episode τ (fraction of runs converged by it)", episodes,
                       *seed_stats.performance_profiles(conv, episodes, higher_is_better=False))]
            png = plots.plot_profiles(panels, staging, f"profiles{stem}")[0]
            sections += [link(png, f"performance profiles, {name}"), ""]
    for sweep, groups in found.sweeps:
        comparison = lsac_vs_sac(groups)
        if comparison:
            sections += [f"## LSAC-PID vs SAC-PID ({sweep.name})", "", comparison]
        pngs = [p for p in plots.plot_sweep(sweep, staging / sweep.name) if p.suffix == ".png"]
        sections += [f"### Training curves of {sweep.name}", "",
                     *(link(p, f"{sweep.name} {p.stem}") for p in pngs), ""]
    for i, (title, ours, sb3) in enumerate(ours_vs_sb3_pairs(found.sweeps, found.groups)):
        curves = {f"ours ({ours.label})": [plots.load_run(r) for r in ours.runs],
                  f"SB3 ({sb3.label})": [plots.load_run(r) for r in sb3.runs]}
        png = next(p for p in plots.plot_group_curves(curves, staging, f"ours_vs_sb3_{i}" if i else "ours_vs_sb3")
                   if p.suffix == ".png")
        sections += [f"## {title}", "", compare(ours, sb3, "ours", "SB3"), "",
                     link(png, "learning curves of our agent and SB3's SAC"), ""]
    for plain, variants in smooth_gain_sets(found.sweeps, found.groups):
        sections += [f"## Smooth gains and residual learning (against {plain.label})", "",
                     smooth_gains_text(plain, variants, found.baseline)]
    if found.fixed_pid:
        from lsacpid.experiments import report_fixed_pid

        sections += [report_fixed_pid.TITLE, "", report_fixed_pid.section(found.fixed_pid, found.baseline)]
    for i, study in enumerate(found.robustness):
        sections += report_robustness.section(study, i, staging, link)
    if found.cross_validation or found.baseline:
        sections += ["## Tables 2 and 3: models tested on the simulated paths", "",
                     "Each model (Model i = trained on path i, one per seed) tested with seeded trials on every "
                     "path; the paper's Table 2 (each model on its own path) and Table 3 (Model 2 on paths 1 and 3) "
                     "beside ours, and the fixed-gain PID (`lsacpid baseline --csv`) on the same trials.", "",
                     sim_tables(found.cross_validation, found.baseline)]
    if found.real_tables:
        sections += ["## Tables 4 and 5: Model 2 on the mecanum robot and the real paths", "",
                     real_tables_text(found.real_tables)]
    if found.figures:
        sections += ["## Figures of other commands", ""]
        for png in found.figures:
            copy = staging / "inputs" / png.name
            copy.parent.mkdir(exist_ok=True)
            shutil.copyfile(png, copy)
            sections += [link(copy, png.stem), ""]
    now_sha = provenance.code_digest()
    runs = sorted({r.resolve() for g in found.groups for r in g.runs}, key=str)
    n, cpu, wall = compute_used(runs)
    sections += ["## Compute", "", f"- trainings: {n} (distinct run folders read)",
                 f"- training CPU time: {cpu:.2f} h = {cpu * 60:.1f} min (the sum of the runs' training wall time, one core "
                 "each)", f"- wall time with at least one training running: {wall:.2f} h = {wall * 60:.1f} min (tests not "
                 "counted)",
                 f"- lsacpid commit: `{commit}`", "", "## Inputs", "",
                 "Each run folder's training commit (from its `code.json`) and whether its result-making code "
                 f"({provenance.RESULT_CODE_TEXT}) is the same as this report's, differs, or is unknown.", "",
                 *(source_line(src, what, runs, now_sha) for src, what, runs in found.sources), ""]
    if figs.exists():
        shutil.rmtree(figs)
    staging.rename(figs)
    out.write_text("\n".join(sections))
    return [out, *sorted(figs.rglob("*.png"))]
