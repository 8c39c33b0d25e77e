"""The plan of ``make paper`` before it starts: its jobs (trainings and tests), their CPU-hours
and the wall hours on N workers, from the per-job costs measured on the full study
(``docs/paper_study.md``, "What has run": the λ study, SB3 and Models 1-3 of 2026-12-15 on the
2-core machine).

    python -m lsacpid.experiments.study_plan --seeds 5 --model-seeds 3 --episodes 200 \\
        --model-episodes 400 --trials 20 --real-trials 10 --robust-grid robustness \\
        --robust-trials 10 --workers 2,8,32,64

Each step of ``make paper`` waits for the one before, so the wall time is the sum over steps of
each step's makespan on N workers (longest job first onto the least loaded worker); a step's
in-process part (the real-table traces) runs on one of them. The fixed-PID step's searches are
projected at the learners' env-step budget times the measured CPU cost of a search step. A
projection: the costs are CPU seconds per episode on that machine, and they scale with the
episode budgets only roughly (early failing episodes are short).

Between steps ``make paper`` calls it again with ``--after K --since T0`` (K plan steps done,
the study started at Unix time T0): one line with the whole study's ETA, the plan's remaining
wall time scaled by how long the steps done took against their plan.
"""

from __future__ import annotations

import argparse
import heapq
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

from lsacpid.errors import LsacpidError
from lsacpid.sim import conditions

#: CPU seconds per training episode, measured (docs/paper_study.md, "What has run"): our agent
#: 206 min for 20 trainings x 200 episodes; SB3's SAC 102 min for 5 x 200; Models 1-3 at 400
#: episodes 102 min for 6 x 400 (later episodes are whole laps, but fewer fail early).
LSAC_S_PER_EPISODE_200 = 206 * 60 / (20 * 200)
SB3_S_PER_EPISODE_200 = 102 * 60 / (5 * 200)
LSAC_S_PER_EPISODE_400 = 102 * 60 / (6 * 400)
#: CPU seconds per test episode: about 20 min for the study's ~700 test episodes
#: (docs/paper_study.md, "What it costs": 540 cross-validation, ~100 real-table, 60 baseline).
TEST_S_PER_EPISODE = 20 * 60 / 700
#: The paper's λ values, paths and real paths (the Makefile's ``paper`` target).
LAMBDAS, PATHS, REAL_TEST_JOBS, REAL_BASELINE_PATHS = 4, 3, 6, 4
#: The robustness step (issue 25, docs/conditions.md): two randomised sweeps (λ = 1 and 0,
#: ``sim=randomized``) projected at the λ-study rate (the per-episode environment rebuild under a
#: drawn condition measured 0.035 CPU s, about 1 % of that rate's 3.1 s per episode; a drawn
#: condition can make episodes longer or shorter, which is not measured yet), then six contenders
#: per seed (those four learned runs and the two fixed PIDs) tested on every condition of the
#: grid and every path, one job each. ``TEST_JOB_S`` is a job's start: a process forked from the
#: fork server, 0.04 s (``bench/bench_job_start.py``, against 5.9 s for a spawned one that imports
#: torch and lsacpid again, at load 6.4), and its episodes cost ``TEST_S_PER_EPISODE`` (a quick
#: check on the default plant gives less: 5 test laps of path 2 cost 1.3 CPU s each for the fixed
#: PID and 2.0 for shipped Model 2, under load).
RANDOMIZED_SWEEPS, ROBUST_CONTENDERS, TEST_JOB_S = 2, 6, 0.04
#: The smooth-gains step's sweeps with CAPS (``caps``, ``residual_caps``) and without it
#: (``residual``, ``auto_alpha``), and CAPS's cost per update against the plain one
#: (``bench/bench_caps.py``, docs/BENCHMARKS.md: 6.46 against 4.90 ms). A CAPS training is
#: projected at the LSAC rate times that factor, an upper bound: the update is most of a
#: training step, not all of it. Residual gains and the learned temperature cost the LSAC rate.
CAPS_SWEEPS, PLAIN_SWEEPS, CAPS_UPDATE_FACTOR = 2, 2, 1.32
#: The fixed-PID searches (``lsacpid search-gains``): env steps per training episode of our agent
#: (the λ study's 132k steps per 200-episode training, docs/paper_study.md: a search's budget is
#: the learners' env steps) and CPU seconds per search env step (the box search on path 2, 916.6 s
#: for 418,743 steps: ``docs/baseline_plant/box_search_gains.yaml``). The samplers compared on
#: path 2, and the best one's searches on paths 1 and 3 (one seed each).
TRAIN_STEPS_PER_EPISODE = 132_000 / 200
SEARCH_S_PER_STEP = 916.6 / 418_743
SAMPLERS, OTHER_PATHS = 3, 2


@dataclass(frozen=True)
class Step:
    """One step of the study: its parallel jobs' CPU seconds and its in-process CPU seconds."""

    name: str
    trainings: int
    tests: int
    jobs: tuple[float, ...]
    serial_s: float = 0.0
    searches: int = 0

    @property
    def cpu_s(self) -> float:
        return sum(self.jobs) + self.serial_s

    def wall_s(self, workers: int) -> float:
        """Makespan on ``workers``: longest job first onto the least loaded worker; the serial
        part is one more job."""
        loads = [0.0] * max(1, workers)
        for cost in sorted((*self.jobs, self.serial_s), reverse=True):
            heapq.heapreplace(loads, loads[0] + cost)
        return max(loads)


def lsac_s(episodes: int) -> float:
    """CPU seconds of one training of ours of ``episodes`` episodes (the 200- or 400-episode
    rate, whichever budget is nearer)."""
    return episodes * (LSAC_S_PER_EPISODE_200 if episodes <= 300 else LSAC_S_PER_EPISODE_400)


def paper_steps(seeds: int, model_seeds: int, episodes: int, model_episodes: int, trials: int,
                real_trials: int, robust_conditions: int, robust_trials: int) -> list[Step]:
    """The steps of ``make paper`` with these knobs (the Makefile's PAPER_* variables;
    ``robust_conditions`` is the size of PAPER_ROBUST_GRID)."""
    test = TEST_S_PER_EPISODE
    searches = SAMPLERS * seeds + OTHER_PATHS + seeds  # path 2 by sampler, paths 1 and 3, path 2 randomised
    search_s = episodes * TRAIN_STEPS_PER_EPISODE * SEARCH_S_PER_STEP
    robust_jobs = ROBUST_CONTENDERS * seeds * robust_conditions * PATHS
    return [
        Step("λ study", LAMBDAS * seeds, 0, (lsac_s(episodes),) * (LAMBDAS * seeds)),
        Step("fixed PID searches", 0, searches, (search_s,) * searches + (trials * test,) * searches,
             searches=searches),
        Step("ablation", seeds, 0, (lsac_s(episodes),) * seeds),
        Step("SB3's SAC", seeds, 0, (episodes * SB3_S_PER_EPISODE_200,) * seeds),
        Step("smooth gains", (CAPS_SWEEPS + PLAIN_SWEEPS) * seeds, 0,
             (CAPS_UPDATE_FACTOR * lsac_s(episodes),) * (CAPS_SWEEPS * seeds) + (lsac_s(episodes),) * (PLAIN_SWEEPS * seeds)),
        Step("randomised", RANDOMIZED_SWEEPS * seeds, 0, (lsac_s(episodes),) * (RANDOMIZED_SWEEPS * seeds)),
        Step("robustness tests", 0, robust_jobs, (TEST_JOB_S + robust_trials * test,) * robust_jobs),
        Step("Models 1-3", PATHS * model_seeds, 0, (lsac_s(model_episodes),) * (PATHS * model_seeds)),
        Step("Tables 2-3 tests", 0, PATHS * model_seeds * PATHS, (trials * test,) * (PATHS * model_seeds * PATHS)),
        Step("Tables 4-5 models", 2, 0, (lsac_s(model_episodes),) * 2),
        Step("Tables 4-5 tests", 0, REAL_TEST_JOBS, (real_trials * test,) * REAL_TEST_JOBS,
             serial_s=(REAL_BASELINE_PATHS * real_trials + 4) * test),
        Step("fixed PID", 0, PATHS, (trials * test,) * PATHS),
    ]


def plan_text(steps: Sequence[Step], workers: Sequence[int]) -> str:
    """The plan as plain lines: one per step, then the totals and the wall time per worker count."""
    lines = ["plan of make paper (per-job costs measured on the full study, docs/paper_study.md; a projection):"]
    for s in steps:
        what = ", ".join(p for p in (f"{s.trainings} trainings" if s.trainings else "",
                                     f"{s.searches} searches" if s.searches else "",
                                     f"{s.tests} test jobs" if s.tests else "",
                                     "in-process tests" if s.serial_s and not s.tests else "") if p)
        lines.append(f"  {s.name:<18} {what:<26} {s.cpu_s / 3600:6.2f} CPU-h")
    trainings, tests = sum(s.trainings for s in steps), sum(s.tests for s in steps)
    searches = sum(s.searches for s in steps)
    cpu = sum(s.cpu_s for s in steps)
    walls = ", ".join(f"{sum(s.wall_s(n) for s in steps) / 3600:.1f} h on {n} worker{'s' if n != 1 else ''}"
                      for n in workers)
    lines.append(f"  total: {trainings} trainings, {searches} searches, {tests} test jobs, {cpu / 3600:.1f} CPU-hours; "
                 f"wall {walls}")
    return "\n".join(lines)


def eta_line(steps: Sequence[Step], workers: int, after: int, elapsed_s: float, now: float) -> str:
    """"study: K/N steps done (names) in T; ETA of the whole study ...": the remaining steps'
    planned wall time on ``workers`` scaled by elapsed / planned for the steps done (1 when
    those were planned to take no time)."""
    import datetime as dt

    planned = [s.wall_s(workers) for s in steps]
    done = sum(planned[:after])
    scale = elapsed_s / done if done > 0 else 1.0
    left = sum(planned[after:]) * scale
    at = dt.datetime.fromtimestamp(now + left, dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"study: {after}/{len(steps)} steps done ({steps[after - 1].name} last) in {elapsed_s / 60:.0f} min; "
            f"about {left / 60:.0f} min left on {workers} workers, ETA {at}" if after < len(steps) else
            f"study: {len(steps)}/{len(steps)} steps done in {elapsed_s / 60:.0f} min")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Print the plan of make paper (jobs, CPU-hours, wall hours).")
    for name, default in (("seeds", 5), ("model-seeds", 3), ("episodes", 200), ("model-episodes", 400),
                          ("trials", 20), ("real-trials", 10)):
        parser.add_argument(f"--{name}", type=int, default=default)
    parser.add_argument("--robust-trials", type=int, default=10)
    parser.add_argument("--robust-grid", default="robustness",
                        help="the robustness grid (configs/conditions/NAME.yaml or a file)")
    parser.add_argument("--workers", default="2", help="comma-separated worker counts (e.g. 2,8,32,64)")
    parser.add_argument("--after", type=int, default=None, help="plan steps done: print the ETA line instead")
    parser.add_argument("--since", type=float, default=None, help="Unix time the study started (with --after)")
    args = parser.parse_args(argv)
    try:
        workers = [int(w) for w in args.workers.split(",")]
    except ValueError:
        workers = []
    values = (args.seeds, args.model_seeds, args.episodes, args.model_episodes, args.trials, args.real_trials,
              args.robust_trials)
    if not workers or min(workers) < 1 or min(values) < 1:
        print(f"error: --workers must be positive integers and every count >= 1, got {args.workers!r} and {values}",
              file=sys.stderr)
        return 2
    try:
        grid = conditions.load_grid(args.robust_grid)
    except LsacpidError as exc:
        print(f"error: --robust-grid: {exc}", file=sys.stderr)
        return 2
    steps = paper_steps(*values[:-1], len(grid), args.robust_trials)
    if args.after is not None:
        if not 1 <= args.after <= len(steps) or args.since is None:
            print(f"error: --after must be 1..{len(steps)}, with --since", file=sys.stderr)
            return 2
        now = time.time()
        print(eta_line(steps, workers[0], args.after, now - args.since, now), flush=True)
        return 0
    print(plan_text(steps, workers), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
