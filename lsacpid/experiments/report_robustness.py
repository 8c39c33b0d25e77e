"""The report's robustness section (issue 25): ``lsacpid robustness``'s table read as contenders
over seeds, so that the question "under which conditions, if any, does a learned gain schedule
beat the best fixed gains?" gets an answer generated from the numbers, the null included.

Contenders and their units (seeds):

- a run folder (``kind`` run) belongs to the contender of its config: LSAC-PID (λ = 1), SAC-PID
  (λ = 0) or another λ, SB3's SAC where ``train-sb3`` wrote it, with what it adds (CAPS, residual
  gains, a learned temperature), trained nominal or randomised (``sim.randomize`` set); its unit
  is the run's seed. Run folders are read where
  ``robustness.csv`` names them (its ``source``, relative to where ``robustness`` ran).
- a gains file (``kind`` gains) laid out as make paper's fixed-PID step writes them,
  ``fixed_pid/nominal/seed=K.yaml`` or ``fixed_pid/randomized/seed=K.yaml``, is the fixed PID
  tuned nominal or for the randomised distribution, seed K; any other gains file is a contender
  of its own, seed K of a ``seed=K`` name or else 0.

Per condition, a unit's success rate and mean |e_m| pool its trials over the paths
(``robustness.pooled``); over all conditions, over every condition and path. Each contender's
IQM [95 % CI] over its seeds is ``seed_stats.iqm``'s. The comparison is the best learned
contender (the highest IQM success over all conditions, then the lowest |e_m|; chosen on the
same tests, which favours the learned side) against the robust fixed PID (tuned randomised):
``seed_stats.improvement`` per condition and over all, on success first and on |e_m| where
success is not shown different. A condition is held out when one of its values lies outside
every range a contender trained or tuned on (``sim=randomized``'s and the randomised runs'
``sim.randomize``) and differs from the default plant's value.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lsacpid.errors import LsacpidError
from lsacpid.experiments import robustness, seed_stats
from lsacpid.sim import conditions
from lsacpid.storage import rundir
from lsacpid.storage.fileio import csv_reader

FIXED_NOMINAL, FIXED_RANDOMISED = "fixed PID, tuned nominal", "fixed PID, tuned randomised"
#: make paper's fixed-PID step's folders: the tuning of the gains files in each
FIXED_FOLDERS = {"nominal": FIXED_NOMINAL, "randomized": FIXED_RANDOMISED}
ALL = "all conditions"
SUCCESS = seed_stats.Score("success_rate", "success rate", True)
ERROR = seed_stats.Score("mean_abs_em", "mean |e_m|", False)


@dataclass
class Contender:
    """Controllers of one contender, one per seed (the units)."""

    name: str
    learned: bool
    controllers: dict[int, str] = field(default_factory=dict)  # seed -> robustness.csv's controller label


@dataclass
class Study:
    """One robustness table, read: its rows, contenders, conditions and the heat map beside it."""

    source: Path
    rows: list[dict]
    contenders: list[Contender]
    conditions: list[str]
    held_out: set[str]
    paths: list[str]
    trials: list[int]
    runs: list[Path]
    figure: Path | None
    iqms: dict[tuple[str, str, str], seed_stats.Estimate] = field(default_factory=dict)  # ``estimate``'s
    comps: dict[tuple[str, str], list[Comparison]] = field(default_factory=dict)  # ``comparisons``'


# ---------------------------------------------------------------- reading


def table_file(p: Path) -> Path | None:
    """``p``'s robustness table: ``p/robustness.csv`` of a folder, or ``p`` itself; None if
    ``p`` is neither."""
    csv = p / robustness.CSV_NAME if p.is_dir() else p
    if not csv.is_file() or csv.suffix.lower() != ".csv":
        return None
    with open(csv, errors="replace") as f:
        return csv if f.readline().startswith(",".join(robustness.COLUMNS[:5])) else None


def _number_rows(csv: Path) -> list[dict]:
    """The table's rows with trials, successes and mean |e_m| as numbers."""
    rows = []
    for r in csv_reader(csv):
        try:
            rows.append({**r, "trials": int(r["trials"]), "successes": int(r["successes"]),
                         "mean_abs_em": float(r["mean_abs_em"] or "nan")})
        except (KeyError, TypeError, ValueError):
            raise LsacpidError(f"{csv}: a row without trials, successes or mean_abs_em numbers: not a complete "
                               "robustness table") from None
    if not rows:
        raise LsacpidError(f"{csv}: no rows")
    return rows


def variant_parts(algo: dict, control: dict) -> list[tuple[str, str]]:
    """What a run's config (its ``algo`` and ``control`` nodes, as ``dataclasses.asdict`` gives
    them) adds to plain LSAC, as (short name, name with its settings): CAPS, residual gains, a
    learned temperature. The report's smooth-gains rows and the robustness contenders both name
    runs by it."""
    caps = f"CAPS (λ_T {algo['caps_temporal']:g}, λ_S {algo['caps_spatial']:g}, σ {algo['caps_sigma']:g})"
    residual = f"residual gains (±{control['residual_range']:g} of each range)"
    return [part for on, part in ((algo["caps_temporal"] or algo["caps_spatial"], ("CAPS", caps)),
                                  (control["centre"] is not None, ("residual gains", residual)),
                                  (algo["auto_alpha"], ("learned temperature", "learned temperature"))) if on]


def _run_contender(source: Path, csv: Path) -> tuple[str, int, int, dict[str, tuple[float, float]]]:
    """(contender name, seed, training budget in episodes, randomised ranges: {} for none) of a
    run folder."""
    from lsacpid.config import load_run_config

    if not (source / rundir.CONFIG_FILE).is_file():
        raise LsacpidError(f"{csv}: run folder {source} is not there (robustness.csv names it as robustness was given "
                           "it; run report from the same folder)")
    cfg = load_run_config(source)
    lam = float(cfg.algo.lam)
    name = "LSAC-PID" if lam == 1.0 else "SAC-PID" if lam == 0.0 else f"λ={lam:g}"
    name += " (SB3's SAC)" if rundir.is_sb3_run(source) else ""
    config = dataclasses.asdict(cfg)
    name += "".join(f" + {short}" for short, _ in variant_parts(config["algo"], config["control"]))
    ranges = cfg.sim.randomize.ranges()
    return f"{name}, trained {'randomised' if ranges else 'nominal'}", int(cfg.seed), int(cfg.run.episodes), ranges


def _gains_contender(source: Path, label: str) -> tuple[str, int]:
    """(contender name, seed) of a gains file (module docstring)."""
    seed = re.fullmatch(r"seed=(\d+)", source.stem)
    if seed and source.parent.name in FIXED_FOLDERS:
        return FIXED_FOLDERS[source.parent.name], int(seed.group(1))
    return f"fixed PID ({label})", int(seed.group(1)) if seed else 0


@functools.lru_cache(maxsize=1)
def _study_ranges() -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    """``sim=randomized``'s ranges (the study's randomised training and robust tuning) and the
    default plant's value of every axis."""
    from lsacpid.config import compose

    default, randomized = compose([]), compose(["sim=randomized"])
    nominal = {a: float(functools.reduce(getattr, key.split("."), default)) for a, key in conditions.AXES.items()}
    return randomized.sim.randomize.ranges(), nominal


def held_out(rows: Sequence[dict], trained: Sequence[dict[str, tuple[float, float]]]) -> set[str]:
    """The conditions with a value outside every range of ``trained`` and ``sim=randomized``
    and other than the default plant's (module docstring)."""
    ranges, nominal = _study_ranges()
    seen = [ranges, *trained]
    out = set()
    for r in rows:
        for axis in conditions.AXES:
            value = r.get(conditions.COLUMN_PREFIX + axis) or ""
            if value == "" or math.isclose(float(value), nominal[axis]):
                continue
            if not any(axis in s and s[axis][0] <= float(value) <= s[axis][1] for s in seen):
                out.add(r["condition"])
    return out


def read(p: Path) -> Study:
    """Read a robustness folder or its ``robustness.csv`` and identify its contenders;
    ``LsacpidError`` for a table that is not complete or names a run folder that is not there."""
    csv = table_file(p)
    if csv is None:
        raise LsacpidError(f"{p}: not a robustness folder or table (robustness.csv of `lsacpid robustness`)")
    rows = _number_rows(csv)
    contenders: dict[str, Contender] = {}
    runs, trained, budgets = [], [], {}
    for label in dict.fromkeys(r["controller"] for r in rows):
        first = next(r for r in rows if r["controller"] == label)
        source = Path(first["source"])
        if first["kind"] == "run":
            name, seed, episodes, ranges = _run_contender(source, csv)
            runs.append(source)
            trained += [ranges] if ranges else []
            if budgets.setdefault(name, episodes) != episodes:
                raise LsacpidError(f"{csv}: {name} mixes training budgets ({budgets[name]} and {episodes} episodes, "
                                   f"{label}): one budget per contender")
        else:
            name, seed = _gains_contender(source, label)
        c = contenders.setdefault(name, Contender(name, first["kind"] == "run"))
        if seed in c.controllers:
            raise LsacpidError(f"{csv}: {c.controllers[seed]} and {label} are both {name}, seed {seed}: one unit per "
                               "seed and contender")
        c.controllers[seed] = label
    order = sorted(contenders.values(), key=lambda c: (c.learned, c.name))  # fixed PIDs first
    return Study(p, rows, order, list(dict.fromkeys(r["condition"] for r in rows)), held_out(rows, trained),
                 list(dict.fromkeys(r["path"] for r in rows)), sorted({r["trials"] for r in rows}), runs,
                 csv.parent / robustness.FIGURE_NAME if (csv.parent / robustness.FIGURE_NAME).is_file() else None)


# ---------------------------------------------------------------- numbers


def unit_scores(study: Study, c: Contender, condition: str) -> dict[str, np.ndarray]:
    """Per seed of ``c`` (seed order), its success rate and mean |e_m| on ``condition`` (``ALL``:
    over every condition), pooled over the paths, as (seeds x 1) matrices by score key."""
    labels = [c.controllers[s] for s in sorted(c.controllers)]
    table = study.rows if condition != ALL else [{**r, "condition": ALL} for r in study.rows]
    rate, em = robustness.pooled(table, labels, [condition])
    return {SUCCESS.key: rate[0].reshape(-1, 1), ERROR.key: em[0].reshape(-1, 1)}


def estimate(study: Study, c: Contender, condition: str, key: str) -> seed_stats.Estimate:
    """The IQM [95 % CI] over ``c``'s seeds of score ``key`` on ``condition``, bootstrapped once
    (the tables, the choice of the best learned contender and the verdict show the same)."""
    if (c.name, condition, key) not in study.iqms:
        study.iqms[c.name, condition, key] = seed_stats.iqm(unit_scores(study, c, condition)[key])
    return study.iqms[c.name, condition, key]


@dataclass(frozen=True)
class Comparison:
    """The best learned contender against the robust fixed PID on one condition (or ``ALL``)."""

    condition: str
    success: seed_stats.Improvement
    error: seed_stats.Improvement

    @property
    def outcome(self) -> str:
        """``beats``, ``loses`` or ``none``: success first, |e_m| where success is not shown different."""
        s, e = seed_stats.finding(self.success), seed_stats.finding(self.error)
        first = s if s != "none" else e
        return {"better": "beats", "worse": "loses"}.get(first, "none")


def best_learned(study: Study) -> Contender | None:
    """The learned contender with the highest IQM success over all conditions, then the lowest
    IQM |e_m|; None without a learned one."""
    learned = [c for c in study.contenders if c.learned]
    if not learned:
        return None

    def rank(c: Contender) -> tuple[float, float]:
        return -estimate(study, c, ALL, SUCCESS.key).iqm, estimate(study, c, ALL, ERROR.key).iqm

    return min(learned, key=rank)


def robust_fixed(study: Study) -> Contender | None:
    return next((c for c in study.contenders if c.name == FIXED_RANDOMISED), None)


def comparisons(study: Study, x: Contender, y: Contender) -> list[Comparison]:
    """``x`` against ``y`` per condition, then over ``ALL`` (bootstrapped once per pair)."""
    if (x.name, y.name) not in study.comps:
        out = []
        for n in (*study.conditions, ALL):
            a, b = unit_scores(study, x, n), unit_scores(study, y, n)
            out.append(Comparison(n, *(seed_stats.improvement(a[s.key], b[s.key], s.higher_is_better)
                                       for s in (SUCCESS, ERROR))))
        study.comps[x.name, y.name] = out
    return study.comps[x.name, y.name]


# ---------------------------------------------------------------- text


def _name(study: Study, condition: str) -> str:
    return f"{condition} (held out)" if condition in study.held_out else condition


def _poi(r: seed_stats.Improvement) -> str:
    """"0.92 [0.75, 1.00], p = 0.016"; below ``MIN_SEEDS`` a side the PoI alone, "no CI"."""
    if math.isnan(r.poi):
        return "-"
    return (f"{r.poi:.2f} [{r.poi_low:.2f}, {r.poi_high:.2f}], p = {r.p_value:.2g}" if r.has_ci
            else f"{r.poi:.2f} (no CI)")


def estimate_table(study: Study, score: seed_stats.Score, digits: str) -> list[str]:
    """Conditions down (then all conditions), contenders across: the IQM [95 % CI] over seeds."""
    lines = ["| condition | " + " | ".join(c.name for c in study.contenders) + " |",
             "|---|" + "---|" * len(study.contenders)]
    for n in (*study.conditions, ALL):
        cells = [seed_stats.format_estimate(estimate(study, c, n, score.key), digits)
                 for c in study.contenders]
        lines.append(f"| {_name(study, n) if n != ALL else '**' + ALL + '**'} | " + " | ".join(cells) + " |")
    return lines


def _listed(names: Sequence[str]) -> str:
    return ", ".join(names) if names else "none"


QUESTION = "Under which conditions, if any, does a learned gain schedule beat the best fixed gains?"
FINDING_TEXT = {"beats": "learned better", "loses": "fixed PID better", "none": "not shown different"}


def untested(study: Study) -> str | None:
    """Why the best learned contender and the robust fixed PID are not compared (one of them
    missing, or fewer than ``MIN_SEEDS`` seeds a side); None when they are."""
    x, y = best_learned(study), robust_fixed(study)
    if x is None or y is None:
        return ("not answered: the table holds no "
                + ("learned contender" if x is None else f"{FIXED_RANDOMISED} (`fixed_pid/randomized/seed=K.yaml`)")
                + " to compare")
    if min(len(x.controllers), len(y.controllers)) < seed_stats.MIN_SEEDS:
        rates = [estimate(study, c, ALL, SUCCESS.key).iqm for c in (x, y)]
        return (f"not tested: {x.name} (the best learned contender, {len(x.controllers)} seeds) and the "
                f"{FIXED_RANDOMISED} ({len(y.controllers)} seeds) have too few seeds (at least {seed_stats.MIN_SEEDS} "
                f"a side needed), so the values only; over all conditions their success rates' IQMs are "
                f"{rates[0]:.2f} and {rates[1]:.2f}")
    return None


def outcomes(comps: Sequence[Comparison]) -> dict[str, list[str]]:
    """The conditions (not ``ALL``) by outcome: ``beats``, ``loses``, ``none``."""
    return {k: [c.condition for c in comps if c.condition != ALL and c.outcome == k] for k in FINDING_TEXT}


def verdict(study: Study) -> str:
    """The section's one-paragraph answer, generated from the comparisons (the null included)."""
    reason = untested(study)
    if reason is not None:
        return f"{QUESTION} {reason[0].upper()}{reason[1:]}."
    x, y = best_learned(study), robust_fixed(study)
    comps = comparisons(study, x, y)
    overall, by = comps[-1], outcomes(comps)
    held = [n for n in by["beats"] if n in study.held_out]
    if by["beats"]:
        answer = (f"a learned gain schedule ({x.name}) beats the best fixed gains under {_listed(by['beats'])}"
                  + (f", {len(held)} of them held out" if held else "")
                  + ("" if overall.outcome == "beats" else "; not over the conditions as a whole"))
    else:
        answer = (f"under none of the {len(comps) - 1} conditions does a learned gain schedule beat the best fixed "
                  "gains (the null)")
    whole = {"beats": "beats", "loses": "loses to", "none": "is not shown different from"}[overall.outcome]
    return (f"{QUESTION} The best learned contender, {x.name} ({len(x.controllers)} seeds; the highest IQM success "
            f"over all conditions), against the {FIXED_RANDOMISED} ({len(y.controllers)} seeds), per condition "
            f"(success first, mean |e_m| where success is not shown different; a difference counts where the PoI's "
            f"95 % interval excludes 0.5 and the Mann-Whitney p is below {seed_stats.ALPHA}): it beats the fixed PID "
            f"under {len(by['beats'])} of {len(comps) - 1} conditions ({_listed(by['beats'])}), loses under "
            f"{len(by['loses'])} ({_listed(by['loses'])}) and is not shown different under {len(by['none'])}; of the "
            f"{len(study.held_out)} held-out conditions it beats it under {len(held)}. Over all conditions (PoI on "
            f"success {_poi(overall.success)}, on mean |e_m| {_poi(overall.error)}) it {whole} the fixed PID. "
            f"The answer on these tests: {answer}. The best learned contender is chosen on the same tests, which "
            "favours the learned side.")


def summary_sentence(study: Study) -> str:
    """The Summary's line: the verdict's counts, or why there is none."""
    what = (f"Robustness ({len(study.conditions)} conditions, {len(study.held_out)} of them held out, x paths "
            f"{', '.join(study.paths)}, {'/'.join(map(str, study.trials))} trials each)")
    reason = untested(study)
    if reason is not None:
        return f"{what}: {reason}."
    x, y = best_learned(study), robust_fixed(study)
    comps = comparisons(study, x, y)
    by = outcomes(comps)
    return (f"{what}, {x.name} ({len(x.controllers)} seeds) against the {FIXED_RANDOMISED} ({len(y.controllers)} "
            f"seeds): better under {len(by['beats'])} ({_listed(by['beats'])}), worse under {len(by['loses'])} "
            f"({_listed(by['loses'])}), not shown different under {len(by['none'])}; over all conditions PoI on "
            f"success {_poi(comps[-1].success)}, on mean |e_m| {_poi(comps[-1].error)}.")


def section(study: Study, index: int, staging: Path, link: Callable[[Path, str], str]) -> list[str]:
    """The document's robustness section (its heat map copied into ``staging``)."""
    seeds = ", ".join(f"{c.name} {len(c.controllers)}" for c in study.contenders)
    lines = [f"## Robustness: learned gain schedules against fixed gains under operating conditions ({study.source.name})",
             "", f"Every contender on {len(study.conditions)} conditions x paths {', '.join(study.paths)}, "
             f"{'/'.join(map(str, study.trials))} seeded test trials each (`lsacpid robustness`; docs/conditions.md). "
             f"Units are seeds (n per contender: {seeds}); a seed's score on a condition pools its trials over the "
             f"paths. IQM [95 % CI] over seeds (none below {seed_stats.MIN_SEEDS} seeds). \"(held out)\": a value "
             "outside every range any contender trained or tuned on.", ""]
    if study.figure is not None:
        copy = staging / f"robustness{'_' + str(index) if index else ''}.png"
        shutil.copyfile(study.figure, copy)
        lines += [link(copy, "robustness heat map: success rate and mean |e_m| per condition and controller"), ""]
    lines += ["Success rate:", "", *estimate_table(study, SUCCESS, ".2f"), "",
              "Mean |e_m| (m):", "", *estimate_table(study, ERROR, ".3f"), ""]
    x, y = best_learned(study), robust_fixed(study)
    if x is not None and y is not None:
        lines += [f"Probability of improvement of {x.name} (the best learned contender) over the {FIXED_RANDOMISED}: "
                  f"P(a seed of {x.name} is better than one of the fixed PID) [95 % CI], Mann-Whitney p; lower |e_m| "
                  "is better.", "", "| condition | PoI success rate | PoI mean |e_m| | finding |", "|---|---|---|---|"]
        for c in comparisons(study, x, y):
            name = _name(study, c.condition) if c.condition != ALL else f"**{ALL}**"
            lines.append(f"| {name} | {_poi(c.success)} | {_poi(c.error)} | {FINDING_TEXT[c.outcome]} |")
        lines.append("")
    return [*lines, verdict(study), ""]
