"""Training and evaluation loops, writing run folders, and exact resume.

A run folder (``runs/<name>/``: ``config.yaml``, ``metrics.csv``, ``eval.csv``,
``checkpoints/latest.pt`` and ``best.pt``, ``test_*.csv``) has the format ``lsacpid.rundir``
defines: file names, columns, the run checkpoint; ``lsacpid.testcache`` names the test CSVs.

Training is the paper's Algorithm 1 (act, step, store R^lyap, one gradient step per
environment step, as scheduled by the agent) with a budget in episodes and/or environment
steps, checked at episode ends.

Exact resume. Every training episode's reset is seeded from ``(seed, episode)`` alone, the agent's
generators and replay buffer are part of the checkpoint, and checkpoints are taken only at
episode boundaries; evaluations use their own seeds and the deterministic policy, so they
consume no training randomness. Resuming therefore replays exactly the episodes after the
checkpoint: ``metrics.csv`` is cut back to the checkpoint's episode (rows written after it, e.g.
before a ``kill -9``, are dropped and re-created identically) and training continues. Only
``wall_s`` differs from an uninterrupted run. A resume may raise the budget (``run.episodes``,
``run.env_steps``; 0 lifts that limit) but change nothing else; a changed budget below what the
checkpoint has already trained is a ``ConfigError``.

A run folder is never overwritten: training into an existing non-empty folder without
``resume`` is a ``ConfigError``. One process at a time trains in a run folder: ``train`` holds
its lock (``lsacpid.lock``, the file ``.lock``) throughout; a second one is refused.

Faults. SIGTERM (a batch scheduler's preemption) or SIGINT (Ctrl-C) ends the current episode,
writes a checkpoint there and raises ``TrainingStopped`` (the CLI exits with 128 + signal); an
evaluation due at that episode is postponed to the resume (``eval_pending`` in the checkpoint:
it draws no training randomness, so the resumed ``eval.csv`` is unchanged), which keeps resume
exact. A second signal acts at once. A file that cannot be written (disk full, no permission,
read-only) is a ``TrainingWriteError`` naming it and the last good checkpoint: every file is
replaced atomically or appended row by row with a torn row cut off again, so what is on disk is
the state of that checkpoint plus whole rows, which a resume cuts back.

Torch threads. ``train`` (``lsacpid train``, each sweep trial) and ``test_run`` (``lsacpid
test``, ``cross-validate``) are where a process starts torch work, so they set its thread
count: the run's ``run.torch_threads`` (``test_run``: the tested run's). The agent they build
sets the same value again (``LSACConfig.torch_threads``, copied by ``config.agent_config``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np
import torch

from lsacpid import rundir, testcache
from lsacpid.agent.lsac import LSAC
from lsacpid.config import Config, agent_config, env_config, load_run_config, to_yaml, validate
from lsacpid.env import LineFollowEnv
from lsacpid.errors import ConfigError, LsacpidError
from lsacpid.fileio import (WRITE_FAULTS, CsvAppender, csv_cells, csv_reader, csv_text, remove_temporaries,
                            replace_if_changed, write_csv)
from lsacpid.lock import folder_lock
from lsacpid.metrics import METRICS_COLUMNS, convergence_episode, final_success_rate
from lsacpid.pool import local_pool
from lsacpid.progress import Progress

#: Keys a resume may change (the budget); anything else must equal the stored config.
RESUMABLE_KEYS = ("episodes", "env_steps")
#: The run checkpoint's counter that each budget key limits.
_TRAINED = {"episodes": "episode", "env_steps": "env_steps"}
#: Episodes over which the progress line's mean |e_m| is taken.
PROGRESS_EM_WINDOW = 10
# independent seed streams per purpose
_TRAIN, _EVAL, _TEST = 0, 1, 2
TEST_STREAM = _TEST  # the stream of the test trials' seeds (episode_seed(seed, TEST_STREAM, i))
TRAIN_STREAM, EVAL_STREAM = _TRAIN, _EVAL  # of the training episodes' and the evaluations' resets


def episode_seed(seed: int, stream: int, index: int) -> int:
    """A reset seed that depends only on (run seed, purpose, episode/trial index)."""
    return int(np.random.SeedSequence([seed, stream, index]).generate_state(1)[0])


# ---------------------------------------------------------------------------- episodes
def run_episode(env: LineFollowEnv, agent: LSAC, seed: int, *, learn: bool,
                on_step: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """One episode from ``env.reset(seed=seed)``. ``learn``: stochastic policy, transitions
    stored and learned from (Algorithm 1); else the deterministic policy, nothing stored.
    ``on_step(info)`` after every step (e.g. to record e_m step by step)."""
    obs, _ = env.reset(seed=seed)
    losses: dict[str, list[float]] = {}
    done = False
    while not done:
        action = agent.act(obs, deterministic=not learn)
        next_obs, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step(info)
        if learn:
            out = agent.observe(obs, action, float(reward), next_obs, bool(terminated))
            for key, value in (out or {}).items():
                losses.setdefault(key, []).append(value)
        obs, done = next_obs, terminated or truncated
    return episode_result(info, losses)


def episode_result(info: dict, losses: dict[str, list[float]]) -> dict[str, Any]:
    """An episode's row from the env's final ``info`` and the losses of its gradient steps
    (means per key; whoever trained: ``run_episode`` or ``lsacpid.sb3_sac``)."""
    return {
        "success": bool(info["success"]),
        "fail_reason": str(info["fail_reason"]),
        "steps": int(info["steps"]),
        "distance_m": float(info["distance"]),
        "mean_speed": float(info["mean_speed"]),
        "mean_abs_em": float(info["mean_abs_em"]),
        "return_shaped": float(info["return_stored"]),
        "return_raw": float(info["return_raw"]),
        **{k: float(np.mean(v)) for k, v in losses.items()},
    }


def evaluate(env: LineFollowEnv, agent: LSAC, episodes: int, seed: int, stream: int = _TEST,
             on_trial: Callable[[int, dict], None] | None = None) -> list[dict]:
    """``episodes`` seeded trials of the deterministic policy; one row (``rundir.TEST_COLUMNS``) each;
    ``on_trial(i, row)`` after trial i (1-based), for progress."""
    rows = []
    for i in range(episodes):
        s = episode_seed(seed, stream, i)
        rows.append({"trial": i + 1, "seed": s, **run_episode(env, agent, s, learn=False)})
        if on_trial is not None:
            on_trial(i + 1, rows[-1])
    return rows


def summarize(rows: list[dict]) -> dict[str, float]:
    """Successes, success rate, mean |e_m| over all trials, mean steps of the successful ones."""
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    return {
        "trials": n,
        "successes": len(ok),
        "success_rate": len(ok) / n if n else math.nan,
        "mean_abs_em": float(np.mean([r["mean_abs_em"] for r in rows])) if n else math.nan,
        "mean_steps": float(np.mean([r["steps"] for r in ok])) if ok else math.nan,
        "return_raw": float(np.mean([r["return_raw"] for r in rows])) if n else math.nan,
    }


# ---------------------------------------------------------------------------- training
class TrainingStopped(BaseException):
    """``train`` was stopped by SIGTERM or SIGINT and has written a checkpoint: a request, not
    an error (a ``BaseException``, as ``KeyboardInterrupt``, so no ``except Exception`` takes
    it for a failure). The CLI prints the message and exits with 128 + ``signum``."""

    def __init__(self, signum: int, episode: int, run_dir: Path, command: str = "train"):
        self.signum, self.episode, self.run_dir = signum, episode, run_dir
        super().__init__(f"stopped at episode {episode}, checkpoint written; "
                         f"continue with `lsacpid {command} --resume {run_dir}`")


class TrainingWriteError(Exception):
    """A file of the run could not be written for the machine's sake (``fileio.WRITE_FAULTS``:
    disk full, no permission, read-only filesystem); the message names the file, the cause and
    the last good checkpoint."""


class StopRequest:
    """SIGTERM and SIGINT handlers for a training loop: the first signal is only remembered
    (``signum``), so that the loop can stop at the end of the episode with a checkpoint, and it
    puts the previous handlers back, so that a second signal acts at once (Ctrl-C twice: stop
    now, back to the last checkpoint). Installed from the main thread only; a signal ignored on
    entry (SIGINT in a sweep worker, whose driver relays a stop as SIGTERM) stays ignored."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.signum = signum
        self._restore()

    def _restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        self._previous = {}

    def __exit__(self, *exc) -> None:
        self._restore()


class LastCheckpoint:
    """The run's last good ``latest.pt`` (its episode, None before the first), named by the
    ``TrainingWriteError`` that ``writes()`` makes of an ``OSError``."""

    def __init__(self, run_dir: Path, path: Path | None = None, command: str = "train"):
        self.run_dir, self.episode, self.command = run_dir, None, command
        self.path = rundir.latest_checkpoint(run_dir) if path is None else path

    @contextlib.contextmanager
    def writes(self) -> Iterator[None]:
        try:
            yield
        except OSError as exc:
            if exc.errno not in WRITE_FAULTS:  # e.g. a file where a folder should be: bad input
                raise
            what = f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else str(exc)
            if self.episode is None and not self.path.is_file():
                kept = "no checkpoint had been written yet"
            else:
                at = "" if self.episode is None else f" (episode {self.episode})"
                kept = (f"the last good checkpoint is {self.path}{at}; continue with "
                        f"`lsacpid {self.command} --resume {self.run_dir}` once it can be written")
            raise TrainingWriteError(f"cannot write {what}; {kept}") from None


def train(cfg: Config, run_dir: str | Path, *, resume: bool = False, progress: bool = True) -> dict:
    """Train into ``run_dir`` (Algorithm 1) until the budget is spent; return a summary.

    ``resume``: continue the run in ``run_dir`` from its latest checkpoint (see module doc);
    ``cfg`` may differ from the stored config only in the budget. The run folder is locked for
    the whole call (``lsacpid.lock``: a second writer is refused). SIGTERM or SIGINT stops at the
    end of the current episode with a checkpoint (``TrainingStopped``); a file that cannot be
    written is a ``TrainingWriteError``, the files written before left as they were."""
    run_dir = Path(run_dir)
    torch.set_num_threads(cfg.run.torch_threads)
    last = LastCheckpoint(run_dir)
    with contextlib.ExitStack() as held:
        with last.writes():
            held.enter_context(folder_lock(run_dir, "run folder", create=not resume))
        cfg, state = checked_start(cfg, run_dir, resume)
        if state is not None:
            last.episode = int(state["episode"])
        with last.writes():
            return _train_loop(cfg, run_dir, state, progress, last)


def checked_start(cfg: Config, run_dir: Path, resume: bool, sb3: bool = False) -> tuple[Config, dict | None]:
    """The config to train with and the checkpoint to resume from (None: from scratch), read
    and checked; nothing is written. ``sb3``: the run is ``lsacpid train-sb3``'s (its marker
    and checkpoint, ``lsacpid.sb3_sac``); a folder of the other trainer is refused."""
    if resume:
        stored = load_run_config(run_dir)
        if rundir.is_sb3_run(run_dir) != sb3:
            mine, theirs = ("train-sb3", "train") if sb3 else ("train", "train-sb3")
            raise ConfigError(f"{run_dir} was written by `lsacpid {theirs}`, not `lsacpid {mine}`; "
                              f"continue it with `lsacpid {theirs} --resume {run_dir}`")
        cfg = _resume_config(cfg, stored, run_dir)
        latest = rundir.sb3_checkpoint(run_dir) if sb3 else rundir.latest_checkpoint(run_dir)
        if not latest.exists():
            return cfg, None
        state = rundir.read_sb3_checkpoint(latest) if sb3 else rundir.read_run_checkpoint(latest)
        _check_budget(cfg, stored, state, run_dir)
        return cfg, state
    if any(not p.name.startswith(".") for p in run_dir.iterdir()):  # hidden: its lock, a sweep's notes
        raise ConfigError(f"run folder {run_dir} already exists; continue it with --resume {run_dir} "
                          "or choose another run.name")
    # the stored config says where the run lives
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, name=run_dir.name,
                                                            out_dir=str(run_dir.parent))), None


def _train_loop(cfg: Config, run_dir: Path, state: dict | None, progress: bool, last: LastCheckpoint) -> dict:
    """Algorithm 1 from ``state`` (a run checkpoint, or None) until the budget is spent or a
    stop is requested."""
    env = LineFollowEnv(env_config(cfg))
    agent = LSAC(env.observation_space.shape[0], env.action_space.shape[0], agent_config(cfg), cfg.seed)
    episode, env_steps, wall0, successes, best, eval_pending = 0, 0, 0.0, [], None, False
    if state is not None:
        agent.load_state_dict(state["agent"])
        episode, env_steps, wall0 = int(state["episode"]), int(state["env_steps"]), float(state["wall_s"])
        successes = [bool(x) for x in state["successes"]]
        best = None if state["best"] is None else tuple(state["best"])
        eval_pending = bool(state.get("eval_pending", False))

    metrics_csv, eval_csv = prepare_run_files(cfg, run_dir, episode, eval_pending, last.path.parent)
    rc = cfg.run
    t0 = time.perf_counter()
    bar = train_progress(rc, run_dir, episode, env_steps, progress)
    if state is not None:
        bar.message(f"resumed from episode {episode} (checkpoint {last.path}, {env_steps} steps)")
    recent_em: list[float] = []
    steps0 = env_steps

    def checkpoint(pending: bool) -> None:
        rundir.write_run_checkpoint(last.path, agent.state_dict(include_buffer=True), episode, env_steps,
                                    wall0 + time.perf_counter() - t0, successes, best, pending)
        last.episode = episode

    def evaluation(evals: CsvAppender) -> None:
        nonlocal best
        result = summarize(evaluate(env, agent, rc.eval_episodes, cfg.seed, _EVAL))
        evals.write(csv_cells({"episode": episode, "env_steps": env_steps, **result}))
        score = (result["success_rate"], -result["mean_abs_em"])
        if best is None or score > best:
            best = score
            agent.save(rundir.best_checkpoint(run_dir), include_buffer=False)

    try:
        with CsvAppender(metrics_csv, METRICS_COLUMNS) as metrics, CsvAppender(eval_csv, rundir.EVAL_COLUMNS) as evals, \
                StopRequest() as stop:
            if eval_pending:  # the evaluation a stop postponed: it draws no training randomness
                evaluation(evals)
                checkpoint(False)
            while not budget_spent(rc, episode, env_steps) and stop.signum is None:
                episode += 1
                row = run_episode(env, agent, episode_seed(cfg.seed, _TRAIN, episode), learn=True)
                env_steps += row["steps"]
                successes.append(row["success"])
                rate = final_success_rate(np.array(successes))
                metrics.write(metrics_row(row, episode, env_steps, wall0 + time.perf_counter() - t0, rate))
                eval_due = bool(rc.eval_every and episode % rc.eval_every == 0)
                if eval_due and stop.signum is None:
                    evaluation(evals)
                    eval_due = False
                if stop.signum is not None or episode % rc.checkpoint_every == 0 or \
                        budget_spent(rc, episode, env_steps):
                    checkpoint(eval_due)  # a stop postpones a due evaluation to the resume
                recent_em = (recent_em + [row["mean_abs_em"]])[-PROGRESS_EM_WINDOW:]
                sps = (env_steps - steps0) / max(time.perf_counter() - t0, 1e-9)
                by_steps = bar.unit == "step"
                bar.update(env_steps if by_steps else episode, progress_info(by_steps, episode, env_steps, rate, recent_em, sps))
            if stop.signum is not None:
                if last.episode != episode:
                    checkpoint(False)
                raise TrainingStopped(stop.signum, episode, run_dir)
    finally:
        bar.close()
        env.close()
    return train_summary(run_dir, episode, env_steps, wall0 + time.perf_counter() - t0, successes, agent.updates,
                         state, last.path, best)


def prepare_run_files(cfg: Config, run_dir: Path, episode: int, eval_pending: bool, checkpoint_dir: Path) -> tuple[Path, Path]:
    """Check the run's CSV files against the checkpoint's ``episode``, then (only then: nothing on
    disk changes before the config, checkpoint and CSV files have been read and checked) remove
    what a kill -9 mid-write left, write ``config.yaml`` (on resume: the raised budget) and cut
    the CSVs back to the checkpoint's episode; a file that would not change is not rewritten
    (``report`` dates a training by its ``metrics.csv``). Returns (metrics.csv, eval.csv)."""
    metrics_csv, eval_csv = run_dir / rundir.METRICS_CSV, run_dir / rundir.EVAL_CSV
    kept = [(metrics_csv, METRICS_COLUMNS, _rows_upto(metrics_csv, METRICS_COLUMNS, episode)),
            (eval_csv, rundir.EVAL_COLUMNS, _rows_upto(eval_csv, rundir.EVAL_COLUMNS, episode))]
    every = cfg.run.eval_every
    evaluated = episode - 1 if eval_pending else episode  # a postponed evaluation has no row yet
    _check_episodes(metrics_csv, kept[0][2], list(range(1, episode + 1)))
    _check_episodes(eval_csv, kept[1][2], list(range(every, evaluated + 1, every)) if every else [])
    for folder in (run_dir, checkpoint_dir):  # what a kill -9 mid-write left (the folder is ours)
        remove_temporaries(folder)
    replace_if_changed(run_dir / rundir.CONFIG_FILE, to_yaml(cfg))
    for path, columns, rows in kept:  # unchanged (a finished run resumed): left alone, mtimes too
        replace_if_changed(path, csv_text(columns, rows))
    return metrics_csv, eval_csv


def progress_info(by_steps: bool, episode: int, env_steps: int, rate: float, recent_em: list[float], sps: float) -> str:
    """The figures of a training progress line: episode (or steps), rolling success, mean |e_m|
    of the last episodes, steps/s."""
    return (f"{f'episode {episode}' if by_steps else f'{env_steps} steps'}, success {rate:.0%}, "
            f"mean |e_m| {np.mean(recent_em):.3f}, {sps:.0f} steps/s")


def train_summary(run_dir: Path, episode: int, env_steps: int, wall: float, successes: list[bool], updates: int,
                  state: dict | None, checkpoint: Path, best: tuple | None) -> dict:
    """What ``train`` (and ``train-sb3``) return: budget spent, success, convergence, best evaluation."""
    return {
        "run_dir": str(run_dir),
        "episodes": episode,
        "env_steps": env_steps,
        "wall_s": wall,
        "success_rate": final_success_rate(np.array(successes)),
        "convergence_episode": convergence_episode(np.array(successes, dtype=float)),
        "updates": updates,
        "resumed_from": None if state is None else {"episode": int(state["episode"]), "checkpoint": str(checkpoint)},
        "best_eval": None if best is None else {"success_rate": best[0], "mean_abs_em": -best[1]},
    }


def train_progress(rc, run_dir: Path, episode: int, env_steps: int, enabled: bool) -> Progress:
    """Progress over the budget: episodes, or environment steps when only those are limited."""
    if rc.episodes == 0:
        return Progress(f"train {run_dir}", rc.env_steps, "step", done=env_steps, enabled=enabled, every=10**9)
    return Progress(f"train {run_dir}", rc.episodes, "episode", done=episode, enabled=enabled)


def budget_spent(rc, episode: int, env_steps: int) -> bool:
    return (rc.episodes > 0 and episode >= rc.episodes) or (rc.env_steps > 0 and env_steps >= rc.env_steps)


def metrics_row(row: dict, episode: int, env_steps: int, wall: float, rate: float) -> dict:
    out = {
        **row,
        "episode": episode,
        "env_steps": env_steps,
        "wall_s": round(wall, 3),
        "success_rate": rate,
        "loss_q": row.get("q"),
        "loss_v": row.get("v"),
        "loss_pi": row.get("pi"),
    }
    return csv_cells(out)


def _resume_config(cfg: Config, stored: Config, run_dir: Path) -> Config:
    """The stored config of ``run_dir`` with ``cfg``'s budget; ``ConfigError`` if anything else
    differs."""
    a, b = dataclasses.asdict(stored), dataclasses.asdict(cfg)
    for key in RESUMABLE_KEYS:
        a["run"][key] = b["run"][key]
    b["run"]["name"] = a["run"]["name"]
    b["run"]["out_dir"] = a["run"]["out_dir"]
    diff = _first_difference(a, b)
    if diff is not None:
        raise ConfigError(f"cannot change {diff} when resuming {run_dir} (only run.episodes, run.env_steps)")
    return validate(a)


def _check_budget(cfg: Config, stored: Config, state: dict, run_dir: Path) -> None:
    """``ConfigError`` for a budget key changed to a limit below what the checkpoint has trained:
    it would be stored and stop the run at once. 0 (no limit by this key) is never below; an
    unchanged key may be (``env_steps`` is checked at episode ends and overshoots)."""
    for key in RESUMABLE_KEYS:
        value, done = getattr(cfg.run, key), int(state[_TRAINED[key]])
        if value != getattr(stored.run, key) and 0 < value < done:
            raise ConfigError(f"run.{key}={value} is below what {run_dir} has already trained "
                              f"({done} {key}); give at least {done}")


def _first_difference(a: Any, b: Any, prefix: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            d = _first_difference(a.get(key), b.get(key), f"{prefix}{key}.")
            if d is not None:
                return d
        return None
    return None if a == b else prefix.rstrip(".")


# ---------------------------------------------------------------------------- checkpoints
def load_agent(cfg: Config, run_dir: str | Path, obs_dim: int, act_dim: int) -> tuple[LSAC, Path]:
    """The trained agent of a run: ``best.pt`` if an evaluation wrote one, else ``latest.pt``;
    of an ``lsacpid train-sb3`` run, its SB3 policy (``sb3_sac.load_policy``: the same ``act``
    and ``updates``)."""
    if rundir.is_sb3_run(run_dir):
        from lsacpid.sb3_sac import load_policy

        return load_policy(run_dir, obs_dim, act_dim)  # type: ignore[return-value]
    acfg = agent_config(cfg)
    acfg = dataclasses.replace(acfg, buffer_size=acfg.batch_size, device="cpu")  # acting only
    agent = LSAC(obs_dim, act_dim, acfg, cfg.seed)
    sd, used = rundir.trained_agent_state(run_dir)
    agent.load_state_dict({**sd, "buffer": None})
    return agent, used


# ---------------------------------------------------------------------------- test, cross-validation
def tested_config(run_dir: str | Path, path: str | None, overrides: list[str] | tuple[str, ...]) -> Config:
    """The config a run is tested under: its own, on ``path`` (default: its training path),
    with the (checked) test ``overrides`` applied."""
    cfg = load_run_config(run_dir)
    if path is not None:
        cfg = validate({**dataclasses.asdict(cfg), "path": path})
    return testcache.apply_test_overrides(cfg, testcache.check_test_overrides(overrides))


def test_run(run_dir: str | Path, path: str | None = None, episodes: int = 20, seed: int = 0,
             overrides: list[str] | tuple[str, ...] = (),
             on_trial: Callable[[int, dict], None] | None = None) -> tuple[dict, Path, bool]:
    """Test a run's trained policy on ``path`` (default: its training path) under test
    ``overrides`` (another robot, floor or sensor noise: ``lsacpid.testcache``): ``episodes``
    seeded trials of the deterministic policy, written to ``RUN_DIR/test_<path>[__...].csv``.

    Returns (summary, csv path, cached); the summary has the trial numbers (``summarize``) plus
    ``path`` (stem), ``robot`` and ``overrides``. A CSV of the same identity (model, path file contents, trial
    set, overrides) is read back (``cached``); existing CSVs are never changed (see
    ``lsacpid.testcache``). ``on_trial(i, row)`` is called after each trial that runs."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    run_dir = Path(run_dir)
    overrides = testcache.check_test_overrides(overrides)
    cfg = tested_config(run_dir, path, overrides)
    about = {"path": Path(cfg.path).stem, "robot": testcache.robot_name(cfg), "overrides": " ".join(overrides)}
    tag = {"path_sha": rundir.path_digest(cfg.path), "overrides": about["overrides"],
           "config_sha": testcache.config_digest(cfg) if overrides else ""}
    torch.set_num_threads(cfg.run.torch_threads)
    env = LineFollowEnv(env_config(cfg))
    try:
        agent, used = load_agent(cfg, run_dir, env.observation_space.shape[0], env.action_space.shape[0])
        tag = {"model": f"{used.name}@{agent.updates}", **tag}
        name = testcache.csv_stem(Path(cfg.path).stem, overrides, episodes, seed)
        seeds = [episode_seed(seed, _TEST, i) for i in range(episodes)]
        old, out = testcache.find_cached(run_dir, name, tag, seeds)
        if old is not None:
            return {**summarize(old), **about}, out, True
        rows = [{**r, **tag} for r in evaluate(env, agent, episodes, seed, _TEST, on_trial)]
    finally:
        env.close()
    write_csv(out, rundir.TEST_COLUMNS + rundir.TEST_TAGS, rows)
    return {**summarize(rows), **about}, out, False


def test_runs(jobs: list[tuple[Path, str]], episodes: int, seed: int, workers: int = 1,
              overrides: list[str] | tuple[str, ...] = (),
              on_job: Callable[[int], Callable[[int, dict], None]] | None = None) -> Iterator[dict]:
    """``test_run`` of each (run folder, path) job under the same test ``overrides``; yields the
    summaries in job order. Serially (``workers`` 1), ``on_job(k)`` gives job k's ``on_trial``
    (trial progress).

    With ``workers`` > 1 the tests run on a local process pool (each worker one torch thread
    per the tested run's config), every distinct job once: a job given twice would otherwise
    race for its test CSV.
    """
    if workers <= 1:
        for k, (run_dir, path) in enumerate(jobs):
            yield test_run(run_dir, path, episodes, seed, overrides, None if on_job is None else on_job(k))[0]
        return
    keys = [(Path(run_dir).resolve(), path) for run_dir, path in jobs]
    distinct = list(dict.fromkeys(keys))
    with local_pool(min(workers, len(distinct))) as pool:
        futures = {key: pool.submit(test_run, key[0], key[1], episodes, seed, tuple(overrides)) for key in distinct}
        for key in keys:
            try:
                yield futures[key].result()[0]
            except BrokenProcessPool:
                raise LsacpidError(f"the worker testing {key[0]} on {key[1]} died (crash or out of memory)") from None


def model_labels(run_dirs: list[Path]) -> list[str]:
    """"Model i (trained on <path>)" per run: i from a training path named path<i>, else the
    position. Runs that would share a label (two seeds or λ values on one path) are told apart
    by their folder names: "Model 2 [algo.lam=0__seed=1] (trained on path2)"."""
    names = []
    for index, run_dir in enumerate(run_dirs, start=1):
        stem = Path(load_run_config(run_dir).path).stem
        digits = stem.removeprefix("path")
        names.append((f"Model {digits if digits.isdigit() else index}", stem))
    shared = {name for name in names if names.count(name) > 1}
    return [f"{model}{f' [{Path(d).name}]' if (model, stem) in shared else ''} (trained on {stem})"
            for (model, stem), d in zip(names, run_dirs)]


def cross_validation_tables(labels: list[str], paths: list[str], results: list[list[dict]]) -> str:
    """Markdown: the model x path matrix of success rates, then the paper's Tables 2/3 layout
    (Model, Path, Testing number, Success number)."""
    names = [Path(p).stem for p in paths]
    lines = ["| Model | " + " | ".join(f"Path {n.removeprefix('path')}" if n.startswith("path") else n
                                       for n in names) + " |",
             "|---|" + "---|" * len(names)]
    for label, row in zip(labels, results):
        cells = [f"{r['successes']}/{r['trials']} ({r['success_rate']:.0%})" for r in row]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "| Model | Path | Testing number | Success number |", "|---|---|---|---|"]
    for label, row in zip(labels, results):
        for n, r in zip(names, row):
            lines.append(f"| {label.rsplit(' (trained on ', 1)[0]} | {n} | {r['trials']} | {r['successes']} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- files
def _check_episodes(path: Path, rows: list[dict], expected: list[int]) -> None:
    """``ConfigError`` unless the rows kept on resume are the episodes ``train`` wrote up to the
    checkpoint, in order (a row deleted or an episode renumbered would be kept as history)."""
    got = [int(r["episode"]) for r in rows]
    if got != expected:
        n = next((i for i, (a, b) in enumerate(zip(got, expected)) if a != b), min(len(got), len(expected)))
        if n >= len(got):
            problem = f"row {n + 1} (episode {expected[n]}) is missing"
        elif n >= len(expected):
            problem = f"row {n + 1} (episode {got[n]}) is one train did not write"
        else:
            problem = f"row {n + 1} is episode {got[n]}, but train wrote episode {expected[n]} there"
        raise ConfigError(f"{path}: {problem} (the checkpoint is at episode {expected[-1] if expected else 0}); "
                          "not the file train wrote")


def _rows_upto(path: Path, columns: tuple[str, ...], episode: int) -> list[dict]:
    """The rows of ``path`` for episodes <= ``episode`` (none if it is missing or ``episode`` is
    0); a partial last line (a write cut by a kill) is dropped. ``ConfigError`` if its header
    is not ``columns`` (a file the runner did not write: rewriting it would lose columns)."""
    rows: list[dict] = []
    if path.exists() and episode > 0:
        reader = csv_reader(path)
        if reader.fieldnames is not None and tuple(reader.fieldnames) != columns:
            raise ConfigError(f"{path}: not the columns lsacpid train writes ({', '.join(columns[:3])}, ...)")
        for r in reader:
            try:
                ok = int(r["episode"]) <= episode and None not in r.values()
            except (TypeError, ValueError):
                ok = False
            if ok:
                rows.append(r)
    return rows
