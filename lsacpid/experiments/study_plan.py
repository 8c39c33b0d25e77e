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

A resumed study (``make paper-restore``, or ``make paper`` again after a stop) skips what it
has finished. With ``--study DIR`` the plan counts each step's finished jobs from the files they
leave in the study folder (a training's ``DONE.json``, a search's ``search.yaml``, a test's CSV:
``Part.marks``) and prints what is left. Between steps ``make paper`` calls it again with
``--after K --since T0 --study DIR`` (K plan steps done, this ``make paper`` started at Unix time
T0): one line with the study's ETA, the plan's wall time of the jobs still to run scaled by how
long the jobs run since T0 took against their plan (jobs finished before T0 were skipped and took
no time; scaling by them made a resumed study's ETA hours too early).
"""

from __future__ import annotations

import argparse
import heapq
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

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
#: condition can make episodes longer or shorter, which is not measured yet), then seven
#: contenders per seed (those four learned runs, the smooth-gains step's chosen run and the two
#: fixed PIDs) tested on every condition of the grid and every path, one job each. ``TEST_JOB_S`` is a job's start: a process forked from the
#: fork server, 0.04 s (``bench/bench_job_start.py``, against 5.9 s for a spawned one that imports
#: torch and lsacpid again, at load 6.4), and its episodes cost ``TEST_S_PER_EPISODE`` (a quick
#: check on the default plant gives less: 5 test laps of path 2 cost 1.3 CPU s each for the fixed
#: PID and 2.0 for shipped Model 2, under load).
RANDOMIZED_SWEEPS, ROBUST_CONTENDERS, TEST_JOB_S = 2, 7, 0.04
#: The smooth-gains step's sweeps with CAPS (``caps``, ``residual_caps``) and without it
#: (``residual``, ``auto_alpha``), and CAPS's cost per update against the plain one
#: (``bench/bench_caps.py``, docs/BENCHMARKS.md: 6.46 against 4.90 ms). A CAPS training is
#: projected at the LSAC rate times that factor, an upper bound: the update is most of a
#: training step, not all of it. Residual gains and the learned temperature cost the LSAC rate.
CAPS_SWEEPS, PLAIN_SWEEPS, CAPS_UPDATE_FACTOR = 2, 2, 1.32
#: The smooth-gains step's sweeps (the Makefile's names), the two with CAPS first; the
#: robustness step tests the one ``smooth_contender`` picks.
SMOOTH_FOLDERS = ("caps", "residual_caps", "residual", "auto_alpha")
#: The fixed-PID searches (``lsacpid search-gains``): env steps per training episode of our agent
#: (the λ study's 132k steps per 200-episode training, docs/paper_study.md: a search's budget is
#: the learners' env steps) and CPU seconds per search env step (the box search on path 2, 916.6 s
#: for 418,743 steps: ``docs/baseline_plant/box_search_gains.yaml``). The samplers compared on
#: path 2, and the best one's searches on paths 1 and 3 (one seed each).
TRAIN_STEPS_PER_EPISODE = 132_000 / 200
SEARCH_S_PER_STEP = 916.6 / 418_743
SAMPLERS, OTHER_PATHS = 3, 2


@dataclass(frozen=True)
class Part:
    """Jobs of one kind in a step: the kind ("training", "search", "test" or "serial", the
    in-process part), how many, each one's CPU seconds, and the files a finished one leaves
    (globs under the study folder; ``jobs_per_mark`` jobs per file)."""

    kind: str
    count: int
    cost_s: float
    marks: tuple[str, ...]
    jobs_per_mark: int = 1


@dataclass(frozen=True)
class Step:
    """One step of the study: its parts, each a set of jobs run in parallel with the others."""

    name: str
    parts: tuple[Part, ...]

    def count(self, kind: str) -> int:
        """The jobs of ``kind`` in the step."""
        return sum(p.count for p in self.parts if p.kind == kind)

    @property
    def trainings(self) -> int:
        return self.count("training")

    @property
    def searches(self) -> int:
        return self.count("search")

    @property
    def tests(self) -> int:
        return self.count("test")

    @property
    def cpu_s(self) -> float:
        return sum(p.count * p.cost_s for p in self.parts)

    def wall_s(self, workers: int) -> float:
        """Makespan on ``workers``: longest job first onto the least loaded worker."""
        loads = [0.0] * max(1, workers)
        for cost in sorted((p.cost_s for p in self.parts for _ in range(p.count)), reverse=True):
            heapq.heapreplace(loads, loads[0] + cost)
        return max(loads)

    def with_counts(self, counts: Sequence[int]) -> Step:
        """The step with ``counts`` jobs per part (the jobs left, or those run)."""
        return replace(self, parts=tuple(replace(p, count=n) for p, n in zip(self.parts, counts, strict=True)))


def mark_times(step: Step, study: Path) -> tuple[tuple[float, ...], ...]:
    """Per part of ``step``, the write times of the files its finished jobs have left in the
    study folder ``study`` (``Part.marks``)."""
    return tuple(tuple(f.stat().st_mtime for f in sorted({f for g in p.marks for f in study.glob(g)}) if f.is_file())
                 for p in step.parts)


def finished_jobs(step: Step, times: Sequence[Sequence[float]], before: float | None = None) -> tuple[int, ...]:
    """Per part of ``step``, how many of its jobs have finished (at most the part's count), from
    its ``mark_times``; with ``before``, only those whose file was written before that Unix time."""
    return tuple(min(p.count, sum(before is None or t < before for t in ts) * p.jobs_per_mark)
                 for p, ts in zip(step.parts, times, strict=True))


def _training(count: int, cost_s: float, *folders: str) -> Part:
    return Part("training", count, cost_s, tuple(f"{d}/*/DONE.json" for d in folders))


def _tests(count: int, cost_s: float, *folders: str) -> Part:
    return Part("test", count, cost_s, tuple(f"{d}/test_*.csv" for d in folders))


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
    smooth_s = (CAPS_UPDATE_FACTOR * lsac_s(episodes), lsac_s(episodes))
    return [  # the folders are the Makefile's: PAPER_DIR/<sweep name>, fixed_pid/, robustness/, tables/, real/
        Step("λ study", (_training(LAMBDAS * seeds, lsac_s(episodes), "lambda"),)),
        Step("fixed PID searches", (Part("search", searches, search_s, ("fixed_pid/*/*/search.yaml",)),
                                    _tests(searches, trials * test, "fixed_pid/*/*"))),
        Step("ablation", (_training(seeds, lsac_s(episodes), "obs_prev_reward"),)),
        Step("SB3's SAC", (_training(seeds, episodes * SB3_S_PER_EPISODE_200, "sb3"),)),
        Step("smooth gains", (_training(CAPS_SWEEPS * seeds, smooth_s[0], *SMOOTH_FOLDERS[:2]),
                              _training(PLAIN_SWEEPS * seeds, smooth_s[1], *SMOOTH_FOLDERS[2:]))),
        Step("randomised", (_training(RANDOMIZED_SWEEPS * seeds, lsac_s(episodes), "randomized"),)),
        Step("robustness tests", (_tests(robust_jobs, TEST_JOB_S + robust_trials * test, "lambda/*", "randomized/*",
                                         *(f"{d}/*" for d in SMOOTH_FOLDERS), "robustness/gains_tests/*"),)),
        Step("Models 1-3", (_training(PATHS * model_seeds, lsac_s(model_episodes), "tables"),)),
        Step("Tables 2-3 tests", (_tests(PATHS * model_seeds * PATHS, trials * test, "tables/*"),)),
        Step("Tables 4-5 models", (_training(2, lsac_s(model_episodes), "real"),)),
        Step("Tables 4-5 tests", (_tests(REAL_TEST_JOBS, real_trials * test, "real/*"),
                                  Part("serial", 1, (REAL_BASELINE_PATHS * real_trials + 4) * test,
                                       ("real_tables.csv",)))),
        Step("fixed PID", (Part("test", PATHS, trials * test, ("baseline.csv",), jobs_per_mark=PATHS),)),
    ]


Counts = Sequence[Sequence[int]]  # per step, per part: a number of jobs


def _jobs_text(steps: Sequence[Step]) -> str:
    return (f"{sum(s.trainings for s in steps)} trainings, {sum(s.searches for s in steps)} searches, "
            f"{sum(s.tests for s in steps)} test jobs")


def _left(steps: Sequence[Step], finished: Counts) -> list[Step]:
    """The steps with only their jobs not yet finished."""
    return [s.with_counts([p.count - n for p, n in zip(s.parts, f, strict=True)]) for s, f in zip(steps, finished)]


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds < 90 * 60 else f"{seconds / 3600:.1f} h"


def _walls(steps: Sequence[Step], workers: Sequence[int]) -> str:
    return ", ".join(f"{sum(s.wall_s(n) for s in steps) / 3600:.1f} h on {n} worker{'s' if n != 1 else ''}"
                     for n in workers)


def plan_text(steps: Sequence[Step], workers: Sequence[int], finished: Counts | None = None, where: str = "") -> str:
    """The plan as plain lines: one per step, then the totals and the wall time per worker count;
    with ``finished`` (``finished_jobs`` per step, in the study folder ``where``) and any job
    finished, one more line: what is finished and what is left."""
    lines = ["plan of make paper (per-job costs measured on the full study, docs/paper_study.md; a projection):"]
    for s in steps:
        what = ", ".join(p for p in (f"{s.trainings} trainings" if s.trainings else "",
                                     f"{s.searches} searches" if s.searches else "",
                                     f"{s.tests} test jobs" if s.tests else "",
                                     "in-process tests" if s.count("serial") and not s.tests else "") if p)
        lines.append(f"  {s.name:<18} {what:<26} {s.cpu_s / 3600:6.2f} CPU-h")
    lines.append(f"  total: {_jobs_text(steps)}, {sum(s.cpu_s for s in steps) / 3600:.1f} CPU-hours; "
                 f"wall {_walls(steps, workers)}")
    if finished is not None and any(n for f in finished for n in f):
        left = _left(steps, finished)
        done = [s.with_counts(f) for s, f in zip(steps, finished)]
        lines.append(f"  finished in {where} (make paper skips them): {_jobs_text(done)}; "
                     f"left: {sum(s.cpu_s for s in left) / 3600:.1f} CPU-hours, wall {_walls(left, workers)}")
    return "\n".join(lines)


def eta_line(steps: Sequence[Step], workers: int, after: int, elapsed_s: float, now: float,
             before: Counts | None = None, finished: Counts | None = None) -> str:
    """"study: K/N steps done (name last) in T; about M min left ...": the planned wall time on
    ``workers`` of the jobs not finished, scaled by elapsed / planned for the jobs run since the
    study started (1 when none ran: all skipped). ``before`` and ``finished``: ``finished_jobs``
    per step at the start and now; without them, none before and the steps done wholly."""
    import datetime as dt

    if after == len(steps):
        return f"study: {len(steps)}/{len(steps)} steps done in {elapsed_s / 60:.0f} min"
    if before is None:
        before = [[0] * len(s.parts) for s in steps]
    if finished is None:
        finished = [[p.count if k < after else 0 for p in s.parts] for k, s in enumerate(steps)]
    ran = sum(s.with_counts([n - b for n, b in zip(f, f0, strict=True)]).wall_s(workers)
              for s, f, f0 in zip(steps[:after], finished, before))
    scale = elapsed_s / ran if ran > 0 else 1.0
    left = sum(s.wall_s(workers) for s in _left(steps[after:], finished[after:])) * scale
    skipped = sum(b for f0 in before[:after] for b in f0)
    at = dt.datetime.fromtimestamp(now + left, dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"study: {after}/{len(steps)} steps done ({steps[after - 1].name} last) in {elapsed_s / 60:.0f} min"
            + (f" ({skipped} jobs finished before, skipped)" if skipped else "")
            + f"; about {_duration(left)} left on {workers} workers, ETA {at}")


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
    parser.add_argument("--study", type=Path, default=None,
                        help="the study folder (PAPER_DIR): count the jobs finished there, skipped by make paper")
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
    times = None if args.study is None else [mark_times(s, args.study) for s in steps]
    if args.after is not None:
        if not 1 <= args.after <= len(steps) or args.since is None:
            print(f"error: --after must be 1..{len(steps)}, with --since", file=sys.stderr)
            return 2
        now = time.time()
        counts = None if times is None else ([finished_jobs(s, t, before=args.since) for s, t in zip(steps, times)],
                                             [finished_jobs(s, t) for s, t in zip(steps, times)])
        print(eta_line(steps, workers[0], args.after, now - args.since, now, *(counts or ())), flush=True)
        return 0
    finished = None if times is None else [finished_jobs(s, t) for s, t in zip(steps, times)]
    print(plan_text(steps, workers, finished, str(args.study)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
