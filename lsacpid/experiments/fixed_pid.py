"""The fixed-PID study (``lsacpid search-gains``): gain searches (``gain_search``) for paths x
samplers x seeds, each search and each test of its gains a job on the study's backend, the
learners' env-step budget, and the rule that picks the best sampler and search.

Folder (``--out DIR``), one settings file and one folder per search:

- ``DIR/search-gains.yaml``: what every search of the folder shares (the overrides, the budget in
  env steps, the search trials per candidate, the test trials and their seed); a rerun with other
  settings is refused, a rerun with other paths, samplers or seeds adds searches;
- ``DIR/path=P__sampler=S__seed=K/``: the search's Optuna study (``study.db``, its own SQLite
  file, so no database is shared between nodes), its candidates (``search.csv``), its result
  (``search.yaml``, written when the search has finished: a rerun skips it; an interrupted one
  resumes its study), the test of its best gains (``test_P__trials=T__seed=S.csv``, the runner's
  test seeds) and its gains file (``gains.yaml``, the ``baseline --save`` format);
- ``DIR/searches.csv``: one row per finished and tested search of the folder (``COLUMNS``);
- ``DIR/best.yaml``: per path, the best sampler and its best search by ``RULE``, with each
  sampler's IQM over seeds;
- ``DIR/seed=K.yaml``: per seed K, a gains file with each path's best sampler's seed-K gains;
- ``--save F``: each path's best search's gains, merged into F (the entries of other paths,
  written there from other folders, are kept).

Jobs (``search_job``, ``evaluate_job``: plain arguments, picklable) run on ``jobs.job_runner``: each in
a process of its own (or in this one for one local worker) or as a Ray task of one CPU. The
searches run first, then the tests. A worker that dies costs only its job, started again once.

The budget (``learners_budget``) is computed, not typed: the median over the given λ = 1
trainings of the env steps they spent in their training episodes.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lsacpid.baselines import fixed_gains as fg
from lsacpid.baselines.gain_search import PARAMS, SAMPLERS, SearchSpec, objective_value, search_gains
from lsacpid.errors import ConfigError, LsacpidError
from lsacpid.experiments import seed_stats
from lsacpid.experiments.jobs import JobDied, check_backend, job_runner
from lsacpid.storage import rundir
from lsacpid.storage.fileio import atomic_write_text, read_text, write_csv
from lsacpid.storage.metrics import read_metrics_csv
from lsacpid.task.control import GAIN_NAMES, action_from_gains, gains_from_action

SETTINGS_FILE, SEARCHES_CSV, BEST_FILE = "search-gains.yaml", "searches.csv", "best.yaml"
STUDY_DB, CANDIDATES_CSV, RESULT_FILE, GAINS_FILE = "study.db", "search.csv", "search.yaml", "gains.yaml"
#: Columns of ``DIR/searches.csv``, the table ``lsacpid report`` reads (its section "The fixed
#: PID by sampler").
COLUMNS = ("path", "sampler", "seed", "budget_steps", "env_steps", "cpu_s", "candidates", "best_objective",
           "trials", "successes", "success_rate", "mean_abs_em", "mean_steps", *GAIN_NAMES, "overrides", "folder")
CANDIDATE_COLUMNS = ("candidate", "successes", "tried", "progress", "mean_abs_em", "env_steps", "cpu_s",
                     "objective", *PARAMS)
#: How the best sampler of a path and its best search are chosen, fixed before any result.
RULE = ("the sampler with the highest IQM over its search seeds of the test success rate, ties broken by the "
        "lowest IQM of the test mean |e_m|, then by the order random, tpe, cmaes; its best search by the "
        "search's own score, the highest best objective over the search trials (then the lowest seed), so that "
        "the gains are not picked on the test trials they are then reported on")


@dataclass(frozen=True)
class Settings:
    """What every search of a folder shares (``DIR/search-gains.yaml``)."""

    overrides: tuple[str, ...]
    budget_steps: int
    search_episodes: int
    trials: int
    seed: int
    #: A computed budget (``learners_budget``) below a path's episode step limit is raised to that
    #: limit on that path (the least a search spends: one trial); a typed one is an error there.
    raise_to_episode: bool = False

    def budget_on(self, path: str) -> int:
        """The env-step budget of a search on ``path``; ``ConfigError`` if it is below one episode
        there and not ``raise_to_episode``."""
        limit = episode_steps(path, self.overrides)
        if self.budget_steps >= limit:
            return self.budget_steps
        if self.raise_to_episode:
            return limit
        raise ConfigError(f"the budget {self.budget_steps} env steps is below one episode on {Path(path).stem} "
                          f"({limit} steps)")

    def text(self) -> str:
        return yaml.safe_dump({**asdict(self), "overrides": list(self.overrides)}, sort_keys=False)


def folder_name(path: str, sampler: str, seed: int) -> str:
    """``path=P__sampler=S__seed=K`` (P: the path's name, or its file's stem)."""
    return f"path={Path(path).stem}__sampler={sampler}__seed={seed}"


def trials_csv_name(path: str, trials: int, seed: int) -> str:
    return f"test_{Path(path).stem}__trials={trials}__seed={seed}.csv"


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


# ---------------------------------------------------------------------------- jobs
def search_job(folder: str, path: str, overrides: tuple[str, ...], sampler: str, seed: int, budget_steps: int,
               episodes: int) -> dict[str, Any]:
    """One search (a job): the study of ``sampler`` and ``seed`` on ``path`` until ``budget_steps``
    env steps, in ``folder/study.db`` (resumed if it exists), robust under ``sim.randomize``
    (``fixed_gains.condition_envs``). Writes the candidates and, last, ``search.yaml``; returns it."""
    from lsacpid.config import compose, env_config
    from lsacpid.task.env import LineFollowEnv

    _one_thread()
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    cfg = compose([f"path={path}", *overrides])
    spec = SearchSpec(sampler, None, episodes, seed, budget_steps, f"sqlite:///{out.resolve() / STUDY_DB}", 1)
    search_envs, path_spec = fg.condition_envs(cfg, spec)
    envs = search_envs or [LineFollowEnv(env_config(cfg))]
    try:
        found = search_gains(envs, path_spec, action_from_gains(fg.DEFAULT_GAINS, cfg.control), Path(cfg.path).stem)
    finally:
        for e in envs:
            e.close()
    write_csv(out / CANDIDATES_CSV, CANDIDATE_COLUMNS,
              [{"candidate": c.index, **{k: v for k, v in c.attrs().items() if k != "candidate"},
                "objective": objective_value(c), **dict(zip(PARAMS, map(float, c.action)))}
               for c in sorted(found.candidates, key=lambda c: c.index)])
    best = found.candidates[0]
    result = {"path": Path(cfg.path).stem, "sampler": sampler, "seed": seed,
              "action": [float(x) for x in best.action],
              "gains": [float(x) for x in gains_from_action(best.action, cfg.control)],
              "best_objective": round(objective_value(best), 6), "search": fg.search_entry(found, spec, seed)}
    atomic_write_text(out / RESULT_FILE, yaml.safe_dump(result, sort_keys=False))
    return result


def evaluate_job(folder: str, path: str, overrides: tuple[str, ...], action: tuple[float, ...], trials: int,
             seed: int) -> dict[str, Any]:
    """One test (a job): the constant ``action`` on ``path`` (nominal plant), the runner's test
    trials, written to ``folder``'s test CSV; returns ``summarize``'s figures."""
    from lsacpid.config import compose, env_config
    from lsacpid.task.env import LineFollowEnv
    from lsacpid.training.episodes import evaluate, summarize

    _one_thread()
    cfg = compose([f"path={path}", *overrides])
    env = LineFollowEnv(env_config(cfg))
    try:
        rows = evaluate(env, fg.FixedGains(np.asarray(action)), trials, seed)
    finally:
        env.close()
    write_csv(Path(folder) / trials_csv_name(path, trials, seed), rundir.TEST_COLUMNS, rows)
    return summarize(rows)


# ---------------------------------------------------------------------------- the budget
def learners_budget(sources: Sequence[Path]) -> tuple[int, str]:
    """The learners' budget: the median over the finished λ = 1 trainings of ``sources`` (sweep
    folders: their finished trials with λ = 1; run folders: each, its budget spent) of the env steps
    spent in their training episodes (``metrics.csv``'s last ``env_steps``). Returns the budget
    and what it was computed from."""
    from lsacpid.config import load_run_config
    from lsacpid.experiments.plots import resolved_lambda, sweep_groups

    runs: list[Path] = []
    for s in map(Path, sources):
        if s.is_dir() and rundir.is_sweep_dir(s):
            found = [r for _, members in sweep_groups(s).values() for r in members if resolved_lambda(r) == 1.0]
            if not found:
                raise ConfigError(f"--budget-from {s}: no finished λ = 1 trial in this sweep")
            runs += sorted(found)
        elif s.is_dir() and (s / rundir.METRICS_CSV).is_file():
            if resolved_lambda(s) != 1.0:
                raise ConfigError(f"--budget-from {s}: not a λ = 1 training (algo.lam = {resolved_lambda(s):g})")
            runs.append(s)
        else:
            raise ConfigError(f"--budget-from {s}: not a sweep folder or a run folder")
    steps, episodes = [], set()
    for r in runs:
        m = read_metrics_csv(r / rundir.METRICS_CSV)
        n, spent = len(m["episode"]), int(m["env_steps"][-1]) if len(m["episode"]) else 0
        budget = load_run_config(r).run
        if not rundir.is_done(r) and not ((budget.episodes and n >= budget.episodes)
                                          or (budget.env_steps and spent >= budget.env_steps)):
            raise ConfigError(f"--budget-from {r}: not finished ({n} episodes, {spent} env steps)")
        steps.append(spent)
        episodes.add(n)
    budget = int(round(float(np.median(steps))))
    spent = "-".join(map(str, sorted(episodes)))
    return budget, (f"the median of {len(runs)} λ = 1 trainings' env steps in their {spent} training episodes "
                    f"(from {min(steps)} to {max(steps)})")


def episode_steps(path: str, overrides: Sequence[str]) -> int:
    """The step limit of one episode on ``path`` (the least a search spends: one trial)."""
    from lsacpid.config import compose
    from lsacpid.sim.track import load_path

    cfg = compose([f"path={path}", *overrides])
    return cfg.env.step_limit(load_path(cfg.path).length, cfg.control.b, cfg.sim.control_period)


# ---------------------------------------------------------------------------- the rule
def sampler_points(rows: Sequence[dict]) -> dict[str, dict[str, float]]:
    """Per sampler of one path's ``searches.csv`` rows (in ``SAMPLERS`` order): its seeds and the
    IQM over them of the test success rate and mean |e_m|, what ``RULE`` ranks by."""
    out = {}
    for s in sorted({r["sampler"] for r in rows}, key=_sampler_order):
        members = [r for r in rows if r["sampler"] == s]
        out[s] = {"seeds": len(members), **{k: seed_stats.iqm_value(np.array([[float(r[k])] for r in members]))
                                            for k in ("success_rate", "mean_abs_em")}}
    return out


def _sampler_order(s: str) -> int:
    return SAMPLERS.index(s) if s in SAMPLERS else len(SAMPLERS)


def best_search(rows: Sequence[dict]) -> tuple[str, dict]:
    """``RULE`` on one path's ``searches.csv`` rows: the best sampler and its best search's row."""
    points = sampler_points(rows)
    sampler = min(points, key=lambda s: (-points[s]["success_rate"], points[s]["mean_abs_em"], _sampler_order(s)))
    members = [r for r in rows if r["sampler"] == sampler]
    row = min(members, key=lambda r: (-float(r["best_objective"]), int(r["seed"])))
    return sampler, row


# ---------------------------------------------------------------------------- the command
@dataclass(frozen=True)
class Search:
    """One search of the folder: (path, sampler, seed) and its folder."""

    path: str
    sampler: str
    seed: int
    folder: Path
    budget_steps: int

    @property
    def label(self) -> str:
        return f"{Path(self.path).stem} sampler={self.sampler} seed={self.seed}"


def check_folder(out: Path, settings: Settings) -> None:
    """``--out`` must be a new or empty folder, or one this command wrote with the same settings."""
    if out.exists() and not out.is_dir():
        raise LsacpidError(f"--out: {out} is a file; give a folder")
    if not out.exists() or not any(out.iterdir()):
        return
    f = out / SETTINGS_FILE
    if not f.is_file():
        raise LsacpidError(f"--out: {out} is not empty and holds no {SETTINGS_FILE}: not a search-gains folder")
    try:
        old = yaml.safe_load(read_text(f))
    except yaml.YAMLError:
        old = None
    if old != yaml.safe_load(settings.text()):
        raise LsacpidError(f"--out: {out} holds searches with other settings ({f}: {' '.join(str(old).split())[:200]}); "
                           "choose another --out")


def sampler_from(folder: Path) -> str:
    """The best sampler of an earlier ``search-gains`` folder (``best.yaml``): of its one path
    where more than one sampler was searched."""
    try:
        best = yaml.safe_load(read_text(folder / BEST_FILE))
        compared = [entry["sampler"] for entry in best.values() if len(entry["samplers"]) > 1]
    except (OSError, yaml.YAMLError, AttributeError, KeyError, TypeError):
        raise ConfigError(f"--sampler-from {folder}: no readable {BEST_FILE} of search-gains") from None
    if len(compared) != 1:
        raise ConfigError(f"--sampler-from {folder}: {BEST_FILE} compares samplers on {len(compared)} paths, not one")
    return compared[0]


def run_search_gains(paths: Sequence[str], samplers: Sequence[str], seeds: int,
                     settings: Settings, out: Path, workers: int = 1, backend: str = "local",
                     address: str | None = None, save: Path | None = None,
                     on_line: Callable[[str], None] | None = None) -> list[Path]:
    """``lsacpid search-gains`` (module docstring): search every (path, sampler, seed) not yet
    searched, test every search not yet tested, then write the tables and gains files; returns the
    files written. Every input is checked before anything is written."""
    say = on_line or (lambda line: None)
    unknown = [s for s in samplers if s not in SAMPLERS]
    if unknown or not samplers:
        raise ConfigError(f"unknown sampler {unknown[0] if unknown else ''!r} (expected one of {', '.join(SAMPLERS)})")
    if len(set(samplers)) < len(samplers):
        raise ConfigError(f"--samplers names a sampler twice: {','.join(samplers)}")
    for name, value in (("--seeds", seeds), ("--search-episodes", settings.search_episodes), ("--trials", settings.trials)):
        if value < 1:
            raise ConfigError(f"{name} must be >= 1, got {value}")
    if len({Path(p).stem for p in paths}) < len(paths):
        raise ConfigError(f"PATHS names a path twice: {','.join(paths)}")
    budgets = {p: settings.budget_on(p) for p in paths}
    check_backend(backend, address)
    check_folder(out, settings)
    if save is not None:
        check_save(save)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / SETTINGS_FILE, settings.text())
    searches = [Search(_for_workers(p), s, k, out / folder_name(p, s, k), budgets[p]) for p in paths
                for s in samplers for k in range(seeds)]
    common = (tuple(settings.overrides),)
    todo = [x for x in searches if not (x.folder / RESULT_FILE).is_file()]
    say(f"search-gains {out}: {len(searches)} searches ({len(searches) - len(todo)} finished before), "
        f"budget {settings.budget_steps} env steps each")
    results = {x: _read_result(x.folder) for x in searches if x not in todo}

    def searched(k: int, r: dict) -> None:
        x = todo[k]
        results[x] = r
        say(f"search {x.label}: {r['search']['env_steps']} env steps, {r['search']['cpu_s']:.0f} s CPU, "
            f"{r['search']['candidates']} candidates, best objective {r['best_objective']:.3f} "
            f"({len(results)}/{len(searches)} searches done)")

    with contextlib.ExitStack() as stack:
        runner = Runner(stack, backend, workers, address)
        runner.run(search_job, [(str(x.folder), x.path, *common, x.sampler, x.seed, x.budget_steps,
                                 settings.search_episodes) for x in todo], [x.label for x in todo], "search", searched)
        untested = [x for x in searches if not (x.folder / trials_csv_name(x.path, settings.trials, settings.seed)).is_file()]

        finished: list[int] = []

        def tested(k: int, s: dict) -> None:
            finished.append(k)
            say(f"test {untested[k].label}: {s['successes']}/{s['trials']} success, mean |e_m| {s['mean_abs_em']:.3f} "
                f"({len(finished)}/{len(untested)} tests done)")

        runner.run(evaluate_job, [(str(x.folder), x.path, *common, tuple(results[x]["action"]), settings.trials,
                               settings.seed) for x in untested], [x.label for x in untested], "test", tested)
    return write_tables(out, settings, save)


class Runner:
    """The jobs' runner for one command: in this process for one local worker, else
    ``jobs.job_runner``'s, started on first use (a rerun with nothing left starts no Ray session)
    and kept for the rest of the command."""

    def __init__(self, stack: contextlib.ExitStack, backend: str, workers: int, address: str | None) -> None:
        self.stack, self.backend, self.workers, self.address = stack, backend, workers, address
        self.runner = None

    def run(self, fn: Callable, jobs: list[tuple], labels: list[str], what: str,
            done: Callable[[int, Any], None]) -> None:
        """Run ``jobs`` and call ``done(index, result)`` for each; ``LsacpidError`` naming the
        jobs whose worker died twice, after the others finished."""
        if not jobs:
            return
        if self.backend == "local" and self.workers <= 1:
            for k, job in enumerate(jobs):
                done(k, fn(*job))
            return
        if self.runner is None:
            self.runner = self.stack.enter_context(job_runner(self.backend, self.workers, self.address))
        lost = []
        for k, result, _ in self.runner.run(fn, jobs, 1):
            if isinstance(result, JobDied):
                lost.append(f"{labels[k]}: {result}")
            else:
                done(k, result)
        if lost:
            raise LsacpidError(f"the worker of {len(lost)} {what} job(s) died twice: {'; '.join(lost)}; rerun the "
                               "same command to run only these")


def _for_workers(path: str) -> str:
    """A path file given relative, made absolute (a worker's working directory may differ)."""
    return str(Path(path).resolve()) if Path(path).suffix in (".yaml", ".yml") else path


def _read_result(folder: Path) -> dict[str, Any]:
    return yaml.safe_load(read_text(folder / RESULT_FILE))


SAVE_HEAD = "# written by `lsacpid search-gains --save`: per path, the best search of an --out folder (its best.yaml)\n"


def check_save(save: Path) -> None:
    """``--save`` must be a .yaml file in an existing folder; an existing one must be one that
    ``search-gains --save`` wrote (its entries of other paths are kept)."""
    if save.suffix not in (".yaml", ".yml") or not save.parent.is_dir() or save.is_dir():
        raise LsacpidError(f"--save: expected a .yaml file name in an existing folder, got {save}")
    if save.exists() and not read_text(save).startswith(SAVE_HEAD):
        raise LsacpidError(f"--save: {save} exists and was not written by search-gains --save; not replaced")


def save_gains(save: Path, chosen: dict[str, dict]) -> None:
    """Write ``chosen`` (path -> gains entry) into ``save``, keeping the entries it holds of other
    paths (another ``--out`` folder's), paths in name order."""
    old = yaml.safe_load(read_text(save)) if save.exists() else None
    entries = {**(old if isinstance(old, dict) else {}), **chosen}
    atomic_write_text(save, SAVE_HEAD + fg.gains_file_text(dict(sorted(entries.items()))))


def _gains_entry(result: dict, summary: dict) -> dict[str, Any]:
    """A ``baseline --save`` entry of a search's result and its test."""
    r = fg.BaselineResult(result["path"], np.asarray(result["action"]), np.asarray(result["gains"]), [], summary)
    return fg.gains_entry(r, result["search"])


def write_tables(out: Path, settings: Settings, save: Path | None) -> list[Path]:
    """Every finished, tested search of ``out``: its ``gains.yaml``, then ``searches.csv``,
    ``best.yaml``, ``seed=K.yaml`` and ``save``."""
    from lsacpid.experiments.testcache import read_test_csv
    from lsacpid.training.episodes import summarize

    rows, entries, written = [], {}, []
    for folder in sorted(d for d in out.iterdir() if (d / RESULT_FILE).is_file()):
        result = _read_result(folder)
        test = folder / trials_csv_name(result["path"], settings.trials, settings.seed)
        if not test.is_file():
            continue
        summary = summarize(read_test_csv(test))
        entry = _gains_entry(result, summary)
        atomic_write_text(folder / GAINS_FILE, fg.gains_file_text({result["path"]: entry}))
        written.append(folder / GAINS_FILE)
        key = (result["path"], result["sampler"], int(result["seed"]))
        entries[key] = entry
        rows.append({"path": result["path"], "sampler": result["sampler"], "seed": result["seed"],
                     "budget_steps": result["search"]["budget_steps"], "env_steps": result["search"]["env_steps"],
                     "cpu_s": result["search"]["cpu_s"], "candidates": result["search"]["candidates"],
                     "best_objective": result["best_objective"], **{k: summary[k] for k in COLUMNS[8:13]},
                     **entry["gains"], "overrides": " ".join(settings.overrides), "folder": folder.name})
    rows.sort(key=lambda r: (r["path"], _sampler_order(r["sampler"]), int(r["seed"])))
    write_csv(out / SEARCHES_CSV, COLUMNS, rows)
    best, by_seed, chosen = {}, {}, {}
    for path in sorted({r["path"] for r in rows}):
        members = [r for r in rows if r["path"] == path]
        sampler, row = best_search(members)
        best[path] = {"sampler": sampler, "seed": int(row["seed"]), "folder": row["folder"], "rule": RULE,
                      "samplers": {s: {"seeds": e["seeds"], "success_rate_iqm": round(e["success_rate"], 6),
                                       "mean_abs_em_iqm": round(e["mean_abs_em"], 6)}
                                   for s, e in sampler_points(members).items()}}
        chosen[path] = entries[(path, sampler, int(row["seed"]))]
        for r in members:
            if r["sampler"] == sampler:
                by_seed.setdefault(int(r["seed"]), {})[path] = entries[(path, sampler, int(r["seed"]))]
    atomic_write_text(out / BEST_FILE, yaml.safe_dump(best, sort_keys=False))
    written += [out / SEARCHES_CSV, out / BEST_FILE]
    for seed, seed_entries in sorted(by_seed.items()):
        atomic_write_text(out / f"seed={seed}.yaml", fg.gains_file_text(seed_entries))
        written.append(out / f"seed={seed}.yaml")
    if save is not None:
        save_gains(save, chosen)
        written.append(save)
    return written


def baseline_jobs(paths: Sequence[str], overrides: Sequence[str], policy: str, gains: tuple[str, bool] | None,
                  load: Path | None, search: SearchSpec | None, episodes: int, seed: int, workers: int,
                  backend: str, address: str | None = None,
                  on_result: Callable[[fg.BaselineResult], None] | None = None) -> tuple[list, dict]:
    """``lsacpid baseline`` with each path (``fixed_gains.run_path``: its search, if any, and its
    test) a job on the backend, ``workers`` at a time; results and gains-file entries in path
    order, ``on_result`` as each path finishes."""
    check_backend(backend, address)
    load = None if load is None else load.resolve()
    if search is not None and search.storage and search.storage.startswith("sqlite:///"):  # a worker's cwd may differ
        search = replace(search, storage=f"sqlite:///{Path(search.storage[len('sqlite:///'):]).resolve()}")
    jobs = [(_for_workers(p), list(overrides), policy, gains, load, search, episodes, seed) for p in paths]
    found: dict[int, tuple] = {}
    lost = []
    with job_runner(backend, workers, address) as runner:
        for k, result, _ in runner.run(fg.run_path, jobs, 1):
            if isinstance(result, JobDied):
                lost.append(f"{paths[k]}: {result}")
                continue
            found[k] = result
            if on_result is not None:
                on_result(result[0])
    if lost:
        raise LsacpidError(f"the worker of {len(lost)} path(s) died twice: {'; '.join(lost)}; rerun the same command")
    results = [found[k][0] for k in range(len(paths))]
    return results, {r.path: e for r, e in (found[k] for k in range(len(paths))) if e is not None}


def read_best(out: Path) -> dict[str, dict]:
    """``DIR/best.yaml``: per path, the best sampler and search."""
    return yaml.safe_load(read_text(out / BEST_FILE)) or {}
