"""The fixed-gain PID's search by each sampler (random: the project's, tpe and cmaes: Optuna's) at
one env-step budget: best score found against env steps spent, over search seeds.

Each (sampler, seed) is one ``lsacpid baseline --search`` study (``gain_search.search_gains``:
start gains ``DEFAULT_GAINS``, ``--episodes`` search trials per candidate, stopped at
``--budget-steps``), stored in OUT/studies.db, so that a rerun resumes the searches not yet at
their budget. Writes OUT/samplers.csv (one row per candidate: its cumulative env steps, its
objective and the best so far) and OUT/samplers.png (per sampler the median over seeds of the
best objective so far, min-max band), and prints one line per sampler and a last line with
each sampler's median best objective at the budget; before it, per sampler the IQM [95 % CI]
over seeds of the best objective and its |e_m|, and the PoI of tpe and cmaes over random. The
objective is
``gain_search.objective_value``: successes + 0.9 progress + 0.09 (1 - |e_m|).

The learners' budget on path 2: LSAC's first 200 training episodes of the shipped Model 2
(models/model2/metrics.csv, episode 200) took 130266 env steps.

    .venv/bin/python bench/compare_samplers.py --budget-steps 130266 --jobs 2     # the full comparison
    nice -n 10 .venv/bin/python bench/compare_samplers.py --budget-steps 6000 --jobs 1   # reduced
"""

from __future__ import annotations

import argparse
import csv
import statistics
import warnings
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

SAMPLERS = ("random", "tpe", "cmaes")
COLUMNS = ("sampler", "seed", "candidate", "env_steps", "objective", "best_objective", "best_successes",
           "best_progress", "best_abs_em", "cpu_s")


def search(sampler: str, seed: int, a: argparse.Namespace) -> list[dict]:
    """One sampler's search at one seed; its candidates as CSV rows, in candidate order."""
    import torch

    from lsacpid.baselines import gain_search as gs
    from lsacpid.baselines.fixed_gains import DEFAULT_GAINS
    from lsacpid.config import compose, env_config
    from lsacpid.task.control import action_from_gains
    from lsacpid.task.env import LineFollowEnv

    torch.set_num_threads(1)
    cfg = compose([f"path={a.path}", *a.overrides])
    env = LineFollowEnv(env_config(cfg))
    try:
        spec = gs.SearchSpec(sampler, None, a.episodes, seed, a.budget_steps, f"sqlite:///{a.out / 'studies.db'}")
        found = gs.search_gains([env], spec, action_from_gains(DEFAULT_GAINS, env.cfg.control), Path(cfg.path).stem)
    finally:
        env.close()
    rows, steps, cpu, best = [], 0, 0.0, None
    for c in sorted(found.candidates, key=lambda c: c.index):
        steps, cpu = steps + c.env_steps, cpu + c.cpu_s
        if best is None or c.score > best.score:
            best = c
        rows.append({"sampler": sampler, "seed": seed, "candidate": c.index, "env_steps": steps,
                     "objective": round(gs.objective_value(c), 5), "best_objective": round(gs.objective_value(best), 5),
                     "best_successes": best.successes, "best_progress": round(best.progress, 4),
                     "best_abs_em": round(best.mean_abs_em, 4), "cpu_s": round(cpu, 2)})
    return rows


def best_at(rows: list[dict], grid: np.ndarray) -> np.ndarray:
    """The best objective found by each env-step count of ``grid`` (NaN before the first candidate)."""
    steps = np.array([r["env_steps"] for r in rows])
    best = np.array([r["best_objective"] for r in rows])
    idx = np.searchsorted(steps, grid, side="right") - 1
    return np.where(idx >= 0, best[np.clip(idx, 0, None)], np.nan)


def plot(runs: dict[tuple[str, int], list[dict]], a: argparse.Namespace, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, max(r[-1]["env_steps"] for r in runs.values()), 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for sampler in SAMPLERS:
        curves = np.array([best_at(rows, grid) for (s, _), rows in runs.items() if s == sampler])
        with warnings.catch_warnings():  # all-NaN columns before a seed's first candidate
            warnings.simplefilter("ignore", RuntimeWarning)
            med, lo, hi = np.nanmedian(curves, 0), np.nanmin(curves, 0), np.nanmax(curves, 0)
        ax.plot(grid, med, label=f"{sampler} (median of {len(curves)})")
        ax.fill_between(grid, lo, hi, alpha=0.2)
    ax.set_xlabel("env steps spent by the search")
    ax.set_ylabel("best objective so far")
    ax.set_title(f"{a.path}: fixed-PID search, {a.episodes} trials per candidate")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def print_statistics(runs: dict[tuple[str, int], list[dict]]) -> None:
    """Per sampler the IQM [95 % CI] over seeds of its best objective and that candidate's |e_m| at
    the budget, and each Optuna sampler's probability of improvement over the project's random
    search (both from ``lsacpid.experiments.seed_stats``, as the report has them)."""
    from lsacpid.experiments import seed_stats as st

    last = {s: [rows[-1] for (k, _), rows in runs.items() if k == s] for s in SAMPLERS}
    scores = {s: {key: np.array([[float(r[key])] for r in rows]) for key in ("best_objective", "best_abs_em")}
              for s, rows in last.items()}
    for s in SAMPLERS:
        print(f"{s}: IQM best objective {st.format_estimate(st.iqm(scores[s]['best_objective']), '.5f')}, "
              f"IQM its mean |e_m| {st.format_estimate(st.iqm(scores[s]['best_abs_em']), '.4f')}")
    for s in SAMPLERS[1:]:
        x, y = scores[s]["best_objective"], scores["random"]["best_objective"]
        if min(len(x), len(y)) >= st.MIN_SEEDS:
            r = st.improvement(x, y, higher_is_better=True)
            print(f"{s} over random: PoI {r.poi:.2f} [{r.poi_low:.2f}, {r.poi_high:.2f}], Mann-Whitney p {r.p_value:.3g}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("overrides", nargs="*", help="config overrides (env.max_steps=100)")
    p.add_argument("--budget-steps", type=int, default=130266, help="env steps per search (default: LSAC's 200 episodes)")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--episodes", type=int, default=3, help="search trials per candidate")
    p.add_argument("--path", default="path2")
    p.add_argument("--jobs", type=int, default=1, help="searches run at once (processes)")
    p.add_argument("--out", type=Path, default=None, help="default runs/bench_samplers/<path>_<budget>")
    a = p.parse_args()
    a.out = a.out or Path("runs/bench_samplers") / f"{a.path}_{a.budget_steps}"
    a.out.mkdir(parents=True, exist_ok=True)
    keys = [(s, seed) for s in SAMPLERS for seed in range(a.seeds)]
    with ProcessPoolExecutor(max_workers=a.jobs, mp_context=get_context("spawn")) as pool:
        runs = dict(zip(keys, pool.map(search, *zip(*keys), [a] * len(keys))))
    with open(a.out / "samplers.csv", "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        for rows in runs.values():
            w.writerows(rows)
    plot(runs, a, a.out / "samplers.png")
    final = {}
    for sampler in SAMPLERS:
        last = [rows[-1] for (s, _), rows in runs.items() if s == sampler]
        final[sampler] = statistics.median(r["best_objective"] for r in last)
        print(f"{sampler}: best objective per seed {[r['best_objective'] for r in last]}, best |e_m| "
              f"{[r['best_abs_em'] for r in last]}, candidates {[r['candidate'] + 1 for r in last]}, env steps "
              f"{[r['env_steps'] for r in last]}, CPU s {[r['cpu_s'] for r in last]}")
    print(f"wrote {a.out / 'samplers.csv'} and {a.out / 'samplers.png'}")
    print_statistics(runs)
    print(f"median best objective at {a.budget_steps} env steps: "
          + ", ".join(f"{s} {v:.4f}" for s, v in final.items()))


if __name__ == "__main__":
    main()
