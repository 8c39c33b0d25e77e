"""The section "The fixed PID by sampler" of ``lsacpid report``, from the ``searches.csv`` of
``lsacpid search-gains`` (``lsacpid.experiments.fixed_pid``): per path and overrides, each
sampler's IQM and 95 % CI over its search seeds (``seed_stats``, as the learned rows) of the test
success rate and mean |e_m|, and of the env steps and CPU time its searches spent; the best
sampler and search by the folder's stated rule (``fixed_pid.RULE``); and which gains the
fixed-gain PID of Tables 2-5 (``baseline --csv``) has.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lsacpid.experiments import seed_stats
from lsacpid.experiments.fixed_pid import RULE, SAMPLERS, best_search
from lsacpid.task.control import GAIN_NAMES

TITLE = "## The fixed PID by sampler"


def sampler_scores(rows: Sequence[dict]) -> dict[str, dict[str, seed_stats.Estimate]]:
    """Per sampler of one path's rows: the IQM [95 % CI] over its seeds of the test success rate
    and mean |e_m|, and of the env steps and CPU seconds its searches spent."""
    out = {}
    for s in sorted({r["sampler"] for r in rows}, key=lambda s: SAMPLERS.index(s) if s in SAMPLERS else len(SAMPLERS)):
        members = [r for r in rows if r["sampler"] == s]
        out[s] = {k: seed_stats.iqm(np.array([[float(r[k])] for r in members]))
                  for k in ("success_rate", "mean_abs_em", "env_steps", "cpu_s")}
    return out


def _gains(row: dict) -> tuple[float, ...]:
    return tuple(float(row[n]) for n in GAIN_NAMES)


def _same(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """The same gains, as two files round them (6 decimals)."""
    return all(abs(x - y) <= 1e-6 * max(1.0, abs(x)) for x, y in zip(a, b))


def gains_used(path: str, best: dict, rows: Sequence[dict], baseline: Sequence[dict]) -> str:
    """Which searched gains the fixed-gain PID of Tables 2-5 (``baseline --csv``) has on ``path``."""
    fixed = next((r for r in baseline if r["path"] == path and r.get("policy", "constant") == "constant"), None)
    if fixed is None:
        return f"No `baseline --csv` row for {path} among the inputs: which gains Tables 2-5 use is not known here."
    if _same(_gains(fixed), _gains(best)):
        return (f"Tables 2-5's fixed-gain PID (`baseline --csv`) has on {path} the gains of this best search "
                f"({best['sampler']}, seed {best['seed']}).")
    other = next((r for r in rows if _same(_gains(fixed), _gains(r))), None)
    if other is not None:
        return (f"Tables 2-5's fixed-gain PID has on {path} the gains of the {other['sampler']} search of seed "
                f"{other['seed']}, not of the best one.")
    return (f"Tables 2-5's fixed-gain PID has on {path} gains of none of these searches (another gains file, "
            "e.g. `PAPER_GAINS` set by hand).")


def section(rows: Sequence[dict], baseline: Sequence[dict]) -> str:
    """The section's markdown (without its title); ``rows`` carry their ``source`` file."""
    lines = ["Constant gains found by `lsacpid search-gains`: one Optuna study per sampler and search seed at one "
             "env-step budget (the learners' budget in `make paper`: the median env steps of the λ study's λ = 1 "
             "trainings), each study's best gains tested on the runner's test trials. Per sampler, the IQM "
             "[95 % CI] over its search seeds (rliable, as the learned rows; no CI below "
             f"{seed_stats.MIN_SEEDS} seeds). Best sampler and search by the rule stated before any result: {RULE}.",
             ""]
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for r in rows:  # one table per searches.csv and path
        groups.setdefault((r.get("source", ""), r["path"], r["overrides"]), []).append(r)
    for (source, path, overrides), members in groups.items():
        scores = sampler_scores(members)
        sampler, best = best_search(members)
        budgets = sorted({int(r["budget_steps"]) for r in members})
        trials = sorted({int(r["trials"]) for r in members})
        where = path + (f" [{overrides}]" if overrides else "")
        lines += [f"**{where}**" + (f" (`{source}`)" if source else "") + f": budget {', '.join(map(str, budgets))} env steps per search, "
                  f"{', '.join(map(str, trials))} test trials per search.", "",
                  "| sampler | seeds | test success rate | test mean abs e_m | env steps spent | CPU s spent | best |",
                  "|---|---|---|---|---|---|---|"]
        for s, e in scores.items():
            cells = [seed_stats.format_estimate(e[k]) for k in ("success_rate", "mean_abs_em", "env_steps", "cpu_s")]
            lines.append(f"| {s} | {e['success_rate'].n} | " + " | ".join(cells) + f" | {'best' if s == sampler else ''} |")
        lines += ["", f"Best sampler on {where}: {sampler}"
                  + (f" (of {len(scores)})" if len(scores) > 1 else " (the only one searched)")
                  + f"; its best search: seed {best['seed']}, {best['successes']}/{best['trials']} test laps, mean "
                  f"|e_m| {float(best['mean_abs_em']):.3f}, gains "
                  + ", ".join(f"{n} {float(best[n]):.3g}" for n in GAIN_NAMES) + ".", ""]
        if not overrides:
            lines += [gains_used(path, best, members, baseline), ""]
    return "\n".join(lines)
