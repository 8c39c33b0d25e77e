"""What a sweep trial is and how one runs: the expansion of Hydra sweep overrides into trials
(configs x seeds) and the worker function that trains one (``run_trial``), shared by the local
processes and the Ray backend.

- A trial trains with our agent (``trainer`` ``lsac``: ``runner.train``) or with SB3's SAC
  (``sb3``: ``lsacpid.baselines.sb3_sac.train_sb3``, the run folder ``lsacpid train-sb3``
  writes), with the same locks, markers, retries and resume.

- Trial ids name the swept keys and the seed (``algo.lam=0.35__seed=1``), so a folder says
  what it holds; ids are stable, which is what lets a rerun skip finished trials.
- Seeds are ``0 .. K-1`` (``--seeds K``); ``seed`` may not be given as an override.
- A worker holds the trial's run-folder lock, records its attempt (``.attempts``) and resumes
  the run if the folder holds one, so a retry after a dead worker continues from the last
  checkpoint.
- Per-trial numbers: convergence episode (``metrics.convergence_episode``, window 100), the
  final rolling success rate, and steps per lap = mean steps of the successful episodes among
  the last 100 (the trained policy's lap length, not the early flailing).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lsacpid.errors import ConfigError, one_line
from lsacpid.storage import rundir
from lsacpid.storage.lock import FolderLocked, folder_lock
from lsacpid.storage.metrics import (
    SUCCESS_WINDOW,
    convergence_episode,
    final_mean,
    final_smoothness,
    final_steps_per_lap,
    final_success_rate,
    read_metrics_csv,
)

SEED_KEY = "seed"
#: The keys whose value may be a YAML file, made absolute for the workers (``_absolute``): a path
#: file and a gains file of ``lsacpid baseline --save`` as the residual's centre.
FILE_KEYS = ("path", "control.centre")
#: Dotted key of λ in the resolved config; reported in the tables even when not swept.
LAMBDA_KEY = "algo.lam"
#: Who trains a trial: our agent (the default) or SB3's SAC.
TRAINERS = ("lsac", "sb3")


@dataclass(frozen=True)
class Trial:
    """One training run of a sweep: the overrides to compose and the run folder."""

    trial_id: str
    overrides: tuple[str, ...]
    swept: tuple[tuple[str, str], ...]  # (key, value) of each swept key, seed last
    run_dir: str
    config_dir: str | None = None
    trainer: str = TRAINERS[0]


# ---------------------------------------------------------------- expanding overrides


def parse_overrides(overrides: Sequence[str]) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """Split Hydra overrides into fixed ones (kept verbatim) and swept ones (key, values).

    Uses Hydra's own override grammar, so ``a=1,2``, ``a=range(0,3)`` and ``a=choice(x,y)``
    sweep; an interval sweep cannot be enumerated and is refused, as are duplicate keys.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    from lsacpid.config import hydra_message

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except HydraException as exc:
        raise ConfigError(hydra_message(exc)) from None
    fixed: list[str] = []
    swept: list[tuple[str, list[str]]] = []
    seen: set[str] = set()
    for ov in parsed:
        key = ov.key_or_group
        if key in seen:
            raise ConfigError(f"override {key!r} given twice")
        seen.add(key)
        if key == SEED_KEY:
            raise ConfigError("seed is set by --seeds (seeds 0..K-1); drop the seed override")
        if not ov.is_sweep_override():
            value = ov.get_value_element_as_str()
            absolute = _absolute(key, value)
            fixed.append(ov.input_line if absolute == value else f"{key}={absolute}")
            continue
        try:
            values = list(ov.sweep_string_iterator())
        except HydraException:
            raise ConfigError(f"override {key!r}: only list, range and choice sweeps can be enumerated") from None
        if not values:
            raise ConfigError(f"override {key!r} sweeps over no values")
        swept.append((ov.get_key_element(), values))
    return fixed, swept


def _names_yaml(key: str, value: str) -> bool:
    """Whether an override ``key=value`` gives a ``FILE_KEYS`` key a YAML file name."""
    return key.lstrip("+~") in FILE_KEYS and Path(value).suffix in (".yaml", ".yml")


def _absolute(key: str, value: str) -> str:
    """A relative YAML file given to a ``FILE_KEYS`` key (``path=``, ``control.centre=``) made
    absolute, so that workers whose working directory differs (Ray) find it and a rerun from
    elsewhere naming the same file is the same sweep (``sweep.yaml`` records it by
    ``recorded_overrides``); any other value unchanged."""
    if _names_yaml(key, value) and Path(value).is_file():
        return str(Path(value).resolve())
    return value


def _map_files(overrides: Sequence[str], change: Callable[[Path], Path]) -> list[str]:
    """``overrides`` with ``change`` applied to each YAML file a ``FILE_KEYS`` key names."""
    out = []
    for override in overrides:
        key, sep, value = override.partition("=")
        out.append(f"{key}={change(Path(value))}" if sep and _names_yaml(key, value) else override)
    return out


def recorded_overrides(overrides: Sequence[str], sweep_dir: Path) -> list[str]:
    """A trial's overrides as ``sweep.yaml`` records them: a file inside the study folder (the
    sweep folder's parent: ``make paper``'s fixed-PID gains) relative to the sweep folder, so
    that the record travels with the study (``make paper-save`` / ``paper-restore`` into a
    checkout elsewhere); a file outside it absolute, where it stays."""
    here = sweep_dir.resolve()
    return _map_files(overrides, lambda f: Path(os.path.relpath(f, here))
                      if f.is_absolute() and f.is_relative_to(here.parent) else f)


def resolved_overrides(overrides: Sequence[str], sweep_dir: Path) -> list[str]:
    """Recorded overrides with each relative file resolved against the sweep folder: the form
    in which two records of one sweep compare equal, wherever the study lies now."""
    here = sweep_dir.resolve()
    return _map_files(overrides, lambda f: f if f.is_absolute() else (here / f).resolve())


def trial_id(pairs: Sequence[tuple[str, str]]) -> str:
    """A folder-safe, readable id from (key, value) pairs: ``algo.lam=0.35__seed=1``."""
    text = "__".join(f"{k.lstrip('+~')}={v}" for k, v in pairs)
    return re.sub(r"[^A-Za-z0-9._=+-]", "_", text)[:200]


def expand_trials(
    overrides: Sequence[str], seeds: int, sweep_dir: str | Path, config_dir: str | None = None,
    trainer: str = TRAINERS[0],
) -> list[Trial]:
    """The cartesian product of the swept values, times seeds ``0..seeds-1``."""
    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    fixed, swept = parse_overrides(overrides)
    keys = [k for k, _ in swept]
    config_dir = None if config_dir is None else str(Path(config_dir).expanduser().resolve())
    trials = []
    for combo in itertools.product(*(vals for _, vals in swept)):
        for seed in range(seeds):
            pairs = (*zip(keys, combo), (SEED_KEY, str(seed)))
            tid = trial_id(pairs)
            trials.append(
                Trial(
                    trial_id=tid,
                    overrides=(*fixed, *(f"{k}={_absolute(k, v)}" for k, v in pairs)),
                    swept=tuple(pairs),
                    run_dir=str(Path(sweep_dir).resolve() / tid),
                    config_dir=config_dir,
                    trainer=trainer,
                )
            )
    if len({t.trial_id for t in trials}) != len(trials):
        raise ConfigError("swept values collide after making folder names; use distinct values")
    return trials


def default_sweep_name(overrides: Sequence[str], seeds: int, trainer: str = TRAINERS[0]) -> str:
    """A stable name for a sweep given no ``--name``: rerunning the same command reuses it
    (another trainer, another name)."""
    import hashlib

    key = [list(overrides), seeds] + ([trainer] if trainer != TRAINERS[0] else [])
    digest = hashlib.sha1(json.dumps(key).encode()).hexdigest()[:8]
    return f"sweep-{digest}"


# ---------------------------------------------------------------- one trial (worker side)


def trial_stats(run_dir: str | Path, window: int = SUCCESS_WINDOW) -> dict[str, Any]:
    """Convergence episode, final success rate, steps per lap, final mean |e_m|, return (the
    unshaped reward's, ``return_raw``: comparable between λ) and smoothness figures (over the
    last ``window`` episodes) and episode count of a run."""
    m = read_metrics_csv(Path(run_dir) / rundir.METRICS_CSV)
    success = m["success"] > 0.5
    conv = convergence_episode(success, window)
    return {
        "episodes": int(len(success)),
        "convergence_episode": math.nan if conv is None else conv,
        "final_success_rate": final_success_rate(success, window),
        "steps_per_lap": final_steps_per_lap(success, m["steps"], window) if "steps" in m else math.nan,
        "final_abs_em": final_mean(m["mean_abs_em"], window) if "mean_abs_em" in m else math.nan,
        "final_return": final_mean(m["return_raw"], window) if "return_raw" in m else math.nan,
        **final_smoothness(m, window),  # final_gain_tv, final_omega_smoothness
        "wall_s": float(m["wall_s"][-1]) if "wall_s" in m and len(success) else math.nan,
    }


def _base_result(trial: Trial) -> dict[str, Any]:
    return {
        "trial_id": trial.trial_id,
        "swept": dict(trial.swept),
        "overrides": list(trial.overrides),
        "run_dir": trial.run_dir,
    }


def run_trial(trial: Trial) -> dict[str, Any]:
    """Train one trial (with its ``trainer``) and leave a marker: ``DONE.json`` on success,
    ``ERROR.txt`` on failure.

    Runs in a worker (a local process or a Ray task) with the trial's ``run.torch_threads``
    torch threads (default 1: the workers are the parallelism) and no progress bar. Holding the
    trial's run-folder lock, it records its attempt and resumes the run if the folder holds one
    (a retry after a dead worker continues from the last checkpoint). Never raises for a
    failing run; the failure is returned as ``status='failed'`` with the message (a folder
    another process holds is left untouched), a stop by SIGTERM as ``status='stopped'``.
    """
    from lsacpid.training import runner, session

    run_dir = Path(trial.run_dir)
    result = {**_base_result(trial), "lam": math.nan}
    try:
        with folder_lock(run_dir, "run folder"):
            result["attempts"] = rundir.record_attempt(run_dir)
            try:
                from lsacpid.config import compose

                cfg = compose(list(trial.overrides), trial.config_dir)
                result["lam"] = float(cfg.algo.lam)
                train = runner.train
                if trial.trainer == "sb3":
                    from lsacpid.baselines.sb3_sac import train_sb3 as train
                summary = train(cfg, run_dir, resume=(run_dir / rundir.CONFIG_FILE).is_file(), progress=False)
                result.update(trial_stats(run_dir), updates=summary["updates"])
                result.update(status="done", error="")
                rundir.write_done(run_dir, result)
            except Exception as exc:  # a failing trial is recorded; the sweep goes on
                message = one_line(exc)
                result.update(status="failed", error=message)
                rundir.write_error(run_dir, message + "\n\n" + traceback.format_exc())
            except session.TrainingStopped as stop:  # checkpoint written: a rerun resumes it
                result.update(status="stopped", error=str(stop))
    except (FolderLocked, OSError) as exc:
        result.update(status="failed", error=str(exc).splitlines()[0])
    return result


def failed_result(trial: Trial, message: str, attempts: int = 0) -> dict[str, Any]:
    """Result of a trial whose worker died (no marker could be written by the worker); its
    attempts: ``attempts`` workers started on it, or more if its ``.attempts`` says so (a
    worker killed before it recorded itself is counted by the caller). A worker that died
    after its ``DONE.json`` (before it could reply) finished: that result is returned, and no
    ``ERROR.txt`` is put beside it."""
    done = rundir.read_done(trial.run_dir)
    if done is not None:
        return done
    result = _base_result(trial)
    result.update(status="failed", error=message, lam=math.nan,
                  attempts=max(attempts, rundir.attempts_of(trial.run_dir)))
    rundir.write_error(Path(trial.run_dir), message + "\n")
    return result
