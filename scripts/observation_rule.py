"""Apply the rule that picks the default observation (docs/environment.md, "Observation"): the
paper's 13 entries (``env.obs_commands=0``) or the commands in flight appended
(``env.obs_commands=2``), from Model 2 over seeds tested on paths 1-3.

    python scripts/observation_rule.py XV.csv [--out RULE.md]

``XV.csv`` is a ``cross-validate`` table of the runs of both observations (each run's
``env.obs_commands`` is read from its config). A run's score is its success rate over all its
test trials, then its trial-weighted mean |e_m|. The default is the observation with the higher
IQM success rate over its seeds; if the two IQMs differ by less than one trial of a run's
count, the one with the lower IQM mean |e_m|. Prints (and with ``--out`` writes) the per-run
scores, the IQMs with 95 % CIs, the probability of improvement of obs_commands=2 over 0 and the
choice.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from lsacpid.config import load_run_config
from lsacpid.experiments import seed_stats


def run_scores(rows: list[dict]) -> dict[int, list[tuple[str, float, float, int]]]:
    """Per observation (obs_commands), each run's (run_dir, success rate, mean |e_m|, trials)."""
    per_run: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        per_run[row["run_dir"]].append(row)
    found: dict[int, list[tuple[str, float, float, int]]] = defaultdict(list)
    for run_dir, runs in sorted(per_run.items()):
        trials = sum(int(r["trials"]) for r in runs)
        success = sum(int(r["successes"]) for r in runs) / trials
        em = sum(float(r["mean_abs_em"]) * int(r["trials"]) for r in runs) / trials
        found[load_run_config(run_dir).env.obs_commands].append((run_dir, success, em, trials))
    return found


def choose(scores: dict[int, list[tuple[str, float, float, int]]]) -> tuple[int, list[str]]:
    """The rule's choice between obs_commands 0 and 2 and the lines that state it."""
    if sorted(scores) != [0, 2]:
        raise SystemExit(f"error: the table holds runs of obs_commands {sorted(scores)}, not 0 and 2")
    col = {k: {i: np.array([[s[i]] for s in v]) for i in (1, 2)} for k, v in scores.items()}
    est = {k: (seed_stats.iqm(c[1]), seed_stats.iqm(c[2])) for k, c in col.items()}
    trials = min(s[3] for v in scores.values() for s in v)
    lines = ["| obs_commands | run | success rate | mean abs e_m | trials |", "|---|---|---|---|---|"]
    lines += [f"| {k} | {Path(r).name} | {s:.3f} | {e:.4f} | {n} |" for k in (0, 2) for r, s, e, n in scores[k]]
    lines.append("")
    for k in (0, 2):
        lines.append(f"- obs_commands={k}: IQM success {seed_stats.format_estimate(est[k][0])}, "
                     f"IQM mean abs e_m {seed_stats.format_estimate(est[k][1], '.4f')}")
    for i, score in ((1, seed_stats.Score("success_rate", "success rate", True)),
                     (2, seed_stats.Score("mean_abs_em", "mean abs e_m", False))):
        r = seed_stats.improvement(col[2][i], col[0][i], score.higher_is_better)
        lines.append("- " + seed_stats.verdict("obs_commands=2", "obs_commands=0", score, r))
    gap = est[2][0].iqm - est[0][0].iqm
    if abs(gap) >= 1 / trials:
        chosen, why = (2 if gap > 0 else 0), f"higher IQM success rate (difference {gap:+.3f})"
    else:
        chosen = 2 if est[2][1].iqm < est[0][1].iqm else 0
        why = f"IQM success rates within one trial in {trials}, lower IQM mean abs e_m"
    lines.append(f"- **The rule's choice: env.obs_commands={chosen}** ({why}).")
    return chosen, lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("table", type=Path)
    parser.add_argument("--out", type=Path)
    a = parser.parse_args(argv)
    with open(a.table, newline="") as fh:
        _, lines = choose(run_scores(list(csv.DictReader(fh))))
    text = "\n".join([f"Observation rule on `{a.table}` (scripts/observation_rule.py):", "", *lines]) + "\n"
    print(text, end="")
    if a.out is not None:
        a.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
