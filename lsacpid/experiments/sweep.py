"""Fan-out of configs x seeds (``lsacpid sweep-lambda``): run every trial (``sweep_trials``) as
one training (``runner.train``, or SB3's ``train_sb3`` with ``trainer="sb3"``) in its own run
folder, as jobs of ``lsacpid.experiments.jobs`` (local processes or Ray tasks), skip what is
finished, and write the tables (``sweep_tables``). The sweep
folder's format (``sweep.yaml``, markers, tables) is ``lsacpid.storage.rundir``'s.

Choices:
- All trial configs are composed in the driver before anything starts, so a bad key or value
  is one error up front; only run-time failures become failed trials. With ``--backend ray``
  the driver connects to Ray before it writes anything, so a failed connection leaves the sweep
  folder as it was (or absent).
- A rerun skips trials with ``DONE.json``; it resumes a trial interrupted mid-run (run folder
  with ``config.yaml`` but no marker) with ``train(..., resume=True)``; a trial that failed is
  retried from scratch after its folder is renamed to ``<trial-id>.failed-N`` (kept, never
  deleted).
- Faults. A second driver on the same sweep folder is refused (the folder's lock). A worker
  that dies (``kill -9``, the out-of-memory killer) costs only its own trial: local trials run
  one process each (``pool.each_in_own_process``), Ray tasks are retried by Ray itself
  (``max_retries``; ``retry_exceptions`` stays off, as a raised error is recorded, not
  retried); with ``retries`` > 0 the trial is started again and, as the worker decides
  ``resume`` from the folder, continues from its last checkpoint. ``attempts`` (in the tables)
  counts the workers that started on a trial, from its ``.attempts`` file.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lsacpid.errors import ConfigError
from lsacpid.experiments import jobs as job_backends
from lsacpid.experiments.jobs import JobDied
from lsacpid.experiments.sweep_tables import write_tables
from lsacpid.experiments.sweep_trials import (
    TRAINERS,
    Trial,
    expand_trials,
    failed_result,
    recorded_overrides,
    resolved_overrides,
    run_trial,
)
from lsacpid.storage import rundir
from lsacpid.storage.lock import folder_lock


@dataclass
class SweepReport:
    """What a sweep invocation did: every trial's result, and which ran now vs. skipped."""

    sweep_dir: Path
    results: list[dict[str, Any]]
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.results if r["status"] != "done"]


# ---------------------------------------------------------------- driver


def _merged_trials(sweep_dir: Path, trials: Sequence[Trial]) -> dict[str, dict[str, Any]]:
    """``sweep.yaml``'s trials, which must be exactly these (nothing written): a sweep folder
    holds one grid, so that ``aggregate.csv`` and ``plot`` describe the same trials. Another
    grid (other swept values, seeds or fixed overrides) is a ``ConfigError``. Files named by
    overrides compare by where they resolve to, so that a record written elsewhere (another
    working directory, a study restored into another checkout) is the same grid."""
    known = rundir.read_sweep_file(sweep_dir)
    mine = {t.trial_id: {"overrides": recorded_overrides(t.overrides, sweep_dir), "swept": dict(t.swept),
                         **({"trainer": t.trainer} if t.trainer != TRAINERS[0] else {})} for t in trials}

    def resolved(grid: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        return {tid: {**e, "overrides": resolved_overrides(e.get("overrides", []), sweep_dir)} for tid, e in grid.items()}

    if known and resolved(known) != resolved(mine):
        raise ConfigError(f"{sweep_dir} holds another sweep ({_grid_text(known)}), not this one "
                          f"({_grid_text(mine)}); rerun its own command to continue it, or choose another --name")
    return mine


def _grid_text(trials: dict[str, dict[str, Any]]) -> str:
    """"algo.lam=0,1 x seed=0,1" (the swept values), plus "+ other fixed overrides" when two
    grids have the same values but not the same fixed overrides."""
    values: dict[str, list[str]] = {}
    for entry in trials.values():
        for key, value in entry.get("swept", {}).items():
            values.setdefault(key, [])
            if str(value) not in values[key]:
                values[key].append(str(value))
    fixed = sorted({o for e in trials.values() for o in e.get("overrides", [])
                    if o.split("=", 1)[0] not in values} | {f"trainer {e['trainer']}" for e in trials.values() if "trainer" in e})
    return " x ".join(f"{k}={','.join(v)}" for k, v in values.items()) + (f"; {' '.join(fixed)}" if fixed else "")


def _validate(trials: Sequence[Trial]) -> None:
    """Compose every trial's config up front: bad input fails the sweep before it starts."""
    from lsacpid.config import compose

    for t in trials:
        compose(list(t.overrides), t.config_dir)


def _prepare(trial: Trial) -> Trial:
    """An unfinished trial, ready to run: a failed trial's folder is set aside (the trial
    starts afresh); an interrupted one is resumed by ``run_trial``."""
    run_dir = Path(trial.run_dir)
    if rundir.has_error(run_dir):
        rundir.set_aside(run_dir)
    return trial


def _results(runner: job_backends.LocalJobs | job_backends.RayJobs, trials: Sequence[Trial], retries: int,
             on_retry: Callable[[str, str], None] | None) -> Iterator[dict[str, Any]]:
    """Run the trials as jobs of ``runner`` (a dead worker costs only its trial, started again
    up to ``retries`` times from its last checkpoint; local workers die with the driver); yield
    results as they complete."""
    def retry(index: int, why: str, attempt: int) -> None:
        if on_retry is not None:
            on_retry(trials[index].trial_id, f"{why}; attempt {attempt} of {retries + 1}, from its last checkpoint")

    for index, result, attempts in runner.run(run_trial, [(t,) for t in trials], retries, retry):
        yield failed_result(trials[index], str(result), attempts) if isinstance(result, JobDied) else result


def run_sweep(
    overrides: Sequence[str],
    seeds: int,
    sweep_dir: str | Path,
    *,
    workers: int = 1,
    config_dir: str | None = None,
    backend: str = "local",
    address: str | None = None,
    retries: int = 1,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    on_start: Callable[[list[tuple[str, Path]], int], None] | None = None,
    on_retry: Callable[[str, str], None] | None = None,
    trainer: str = "lsac",
) -> SweepReport:
    """Run (or continue) a sweep and write ``trials.csv`` and ``aggregate.csv``.

    ``retries``: how many times a trial whose worker died is started again (from its last
    checkpoint). ``trainer``: ``lsac`` (``runner.train``) or ``sb3`` (SB3's SAC, ``train_sb3``:
    recorded in ``sweep.yaml``, so one sweep folder holds one trainer's runs).
    ``on_start([(trial id, run folder) to run], n_skipped)``, ``on_result(result)`` and
    ``on_retry(trial_id, message)`` (local backend) let the CLI draw progress
    (``lsacpid.training.progress.SweepProgress``). The sweep folder is locked while the sweep runs: a
    second driver gets ``FolderLocked``, nothing changed.
    """
    if trainer not in TRAINERS:
        raise ConfigError(f"--trainer must be one of {', '.join(TRAINERS)}, got {trainer!r}")
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    if retries < 0:
        raise ConfigError(f"--retries must be >= 0, got {retries}")
    job_backends.check_backend(backend, address)  # fails before any work if the cluster is unreachable
    sweep_dir = Path(sweep_dir)
    if sweep_dir.exists() and not sweep_dir.is_dir():
        raise ConfigError(f"sweep folder {sweep_dir} is a file")
    trials = expand_trials(overrides, seeds, sweep_dir, config_dir, trainer)
    _validate(trials)
    with folder_lock(sweep_dir, "sweep folder"):
        return _locked_sweep(sweep_dir, trials, workers, backend, address, retries, on_result, on_start, on_retry)


def _locked_sweep(sweep_dir: Path, trials: list[Trial], workers: int, backend: str, address: str | None,
                  retries: int, on_result, on_start, on_retry) -> SweepReport:
    """``run_sweep`` once the trials are checked and the sweep folder is locked."""
    known = _merged_trials(sweep_dir, trials)
    report = SweepReport(sweep_dir=sweep_dir, results=[])
    to_run = []
    for t in trials:
        done = rundir.read_done(t.run_dir)
        if done is None:
            to_run.append(t)
        else:
            report.results.append(done)
            report.skipped.append(t.trial_id)
    workers = min(workers, len(to_run))  # used only when there is something to run
    # Ray is started or joined (and its nodes checked) before anything is written: a failed
    # connection changes nothing
    with job_backends.job_runner(backend if to_run else "local", workers, address if to_run else None) as runner:
        rundir.write_sweep_file(sweep_dir, known)
        jobs = [_prepare(t) for t in to_run]
        if on_start:
            on_start([(t.trial_id, Path(t.run_dir)) for t in jobs], len(report.skipped))
        if jobs:
            for result in _results(runner, jobs, retries, on_retry):
                report.results.append(result)
                report.ran.append(result["trial_id"])
                if on_result:
                    on_result(result)
    order = {t.trial_id: i for i, t in enumerate(trials)}
    report.results.sort(key=lambda r: order[r["trial_id"]])
    write_tables(sweep_dir, report.results)
    return report
