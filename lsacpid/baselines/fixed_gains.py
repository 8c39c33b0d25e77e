"""Fixed-gain baseline: the same two-loop PID and environment with six constant gains, found by
a search (``gain_search``: Optuna samplers, a resumable study) or given, and reference policies.

Gains are given in physical units, in ``GAIN_NAMES`` order ``(k_mp, k_mi, k_md, k_cp, k_ci,
k_cd)``, and must lie inside the configured ranges (``ControlConfig``); the environment receives
them as the constant action ``action_from_gains(gains)`` in [-1, 1]^6.

Trials use the runner's test seeds (``episodes.evaluate``), so a baseline's 20 trials on a path
are the very trials ``lsacpid test`` gives a trained model there. The search uses its own seed
stream, disjoint from the test trials.

Search (``gain_search``): candidate 0 is the start gains (``DEFAULT_GAINS`` unless given), the
rest come from the sampler (``random``, the project's seeded one, by default); a candidate's
trials stop at its first failure; candidates are ranked by (successes, mean progress along the
lap, -mean |e_m|). The gains file entry records the search's cost in env steps and CPU seconds.

Robust search: under ``sim.randomize`` (e.g. ``sim=randomized``) each of a candidate's search
trials runs in its own operating condition, drawn from the search seed as a training run draws
its episodes' (``condition_envs``): the same candidates and trials as the nominal search, scored
by success, then progress, then |e_m| over sampled conditions. Test trials stay nominal.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lsacpid.baselines.gain_search import (
    Candidate,
    FixedGains,
    SearchResult,
    SearchSpec,
    search_gains,
)
from lsacpid.config import Config, compose, env_config
from lsacpid.errors import ConfigError
from lsacpid.sim import conditions
from lsacpid.task.control import (
    GAIN_NAMES,
    ControlConfig,
    action_from_gains,
    gains_from_action,
    load_gains,
)
from lsacpid.task.env import LineFollowEnv
from lsacpid.training.episodes import evaluate, summarize

#: Hand-tuned gains that lap path 1 from the camera (main loop P + a little I, no curvature loop).
DEFAULT_GAINS = (1.0, 0.1, 0.0, 0.0, 0.0, 0.0)
RANDOM_STREAM = 4  # the random-actions policy's draws
#: ``--policy schedule``: relative changes of the constant gains it modulates (GAIN_NAMES order),
#: per unit of |c_path| / c_ref and per unit of |e_m|. In a tight turn (|c_path| -> c_ref) both
#: loops' P up by half and I doubled, to build up ω quickly; a large |e_m| raises the main loop's
#: P and I (by |e_m| x 100 %) to pull the line back into view; the D gains stay.
SCHEDULE_CURVE = (0.5, 1.0, 0.0, 0.5, 1.0, 0.0)
SCHEDULE_ERROR = (1.0, 1.0, 0.0, 0.0, 0.0, 0.0)


class RandomActions:
    """Uniformly random actions in [-1, 1]^6, a new draw every step (seeded): new gains every
    control period, as an untrained stochastic actor roughly gives."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng([seed, RANDOM_STREAM])

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 6).astype(np.float32)


@dataclass
class GainSchedule:
    """Hand-written gain schedule: constant gains modulated by the measured path curvature
    |c_path| (1/m) and |e_m|, for ``lsacpid baseline --policy schedule``.

    ``k = base * (1 + curve * min(|c_path| / c_ref, 1) + error * |e_m|)`` per gain (arrays of 6
    in ``GAIN_NAMES`` order; ``base`` in physical units, e.g. a path's best constant gains),
    clipped to the gain ranges. c_path is recovered from the observation
    as the env forms it: ``c_path = ω / v - e_c * curvature_scale``."""

    base: np.ndarray
    curve: np.ndarray
    error: np.ndarray
    cfg: ControlConfig
    c_ref: float = 2.0  # 1/m: the tightest turns of the paths (R 0.5 m)

    def gains(self, obs: np.ndarray) -> np.ndarray:
        e_m, e_c, v, w = float(obs[0]), float(obs[10]), float(obs[11]), float(obs[12])
        c_path = w / max(v, 0.05) - e_c * self.cfg.curvature_scale
        k = self.base * (1.0 + self.curve * min(abs(c_path) / self.c_ref, 1.0) + self.error * abs(e_m))
        lo, hi = self.cfg.gain_bounds()
        return np.clip(k, lo, hi)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return action_from_gains(self.gains(obs), self.cfg).astype(np.float32)


@dataclass
class BaselineResult:
    """Gains, their test trials (``rundir.TEST_COLUMNS`` rows) and summary, and the search."""

    path: str
    action: np.ndarray
    gains: np.ndarray
    rows: list[dict]
    summary: dict
    search: SearchResult | None = None
    policy: str = "constant"  # constant (given, loaded or searched gains), zero, random, schedule


def run_baseline(
    env: LineFollowEnv,
    path: str,
    start_gains: np.ndarray,
    episodes: int,
    seed: int,
    search: SearchSpec | None = None,
    on_candidate: Callable[[Candidate, Candidate], None] | None = None,
    search_envs: Sequence[LineFollowEnv] | None = None,
) -> BaselineResult:
    """Optionally search (``search``, the study named after ``path``, on ``search_envs``,
    default ``[env]``), then test the (found or given) gains on ``episodes`` test trials in
    ``env``."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    action = action_from_gains(start_gains, env.cfg.control)
    found = None
    if search is not None:
        found = search_gains(list(search_envs or [env]), search, action, path, on_candidate)
        action = found.candidates[0].action
    rows = evaluate(env, FixedGains(action), episodes, seed)  # the runner's test trials
    return BaselineResult(path, action, gains_from_action(action, env.cfg.control), rows, summarize(rows), found)


def condition_envs(cfg: Config, search: SearchSpec) -> tuple[list[LineFollowEnv], SearchSpec]:
    """The robust search's envs under ``sim.randomize``: each of a candidate's ``search.episodes``
    trials in its own condition, drawn from (search seed, trial index) as a training run draws
    its episodes' (``conditions.draw``), so the search budget is the nominal search's; one
    trial per env. Without randomisation: no envs (the nominal env is searched)."""
    if not cfg.sim.randomize.ranges():
        return [], search
    envs = [LineFollowEnv(env_config(conditions.with_condition(cfg, conditions.draw(cfg.sim.randomize, search.seed, k))))
            for k in range(search.episodes)]
    return envs, dataclasses.replace(search, episodes=1)


def run_path(path: str, overrides: list[str], policy: str = "constant", gains: tuple[str, bool] | None = None,
             load: Path | None = None, search: SearchSpec | None = None, episodes: int = 20, seed: int = 0,
             on_candidate: Callable[[Candidate, Candidate], None] | None = None) -> tuple[BaselineResult, dict | None]:
    """``lsacpid baseline`` on one path (composed with ``overrides``): the fixed-gain PID of the
    ``gains`` given (text, in action space?), loaded from a gains file or ``DEFAULT_GAINS``, after
    a ``search`` (None: none), or a reference ``policy`` around them; ``episodes`` test trials.
    Returns the result and, for a constant policy, its gains-file entry (``gains_file_text``).
    Plain arguments: also a job of ``lsacpid.experiments.jobs`` (then no ``on_candidate``)."""
    cfg = compose([f"path={path}", *overrides])
    name = Path(cfg.path).stem
    if load is not None:
        start = load_gains(load, name, cfg.control)
    elif gains is not None:
        start = parse_gains(gains[0], cfg.control, gains[1])
    else:
        start = DEFAULT_GAINS
    env = LineFollowEnv(env_config(cfg))
    search_envs, path_search = condition_envs(cfg, search) if search is not None else ([], None)
    try:
        if policy == "constant":
            r = run_baseline(env, name, start, episodes, seed, path_search, on_candidate, search_envs)
        else:
            r = run_policy(env, name, make_policy(policy, cfg.control, seed, start), episodes, seed, policy)
    finally:
        for e in (env, *search_envs):
            e.close()
    return r, gains_entry(r, search_entry(r.search, search, seed)) if policy == "constant" else None


def run_paths(paths: list[str], overrides: list[str], policy: str = "constant",
              gains: tuple[str, bool] | None = None, load: Path | None = None,
              search: SearchSpec | None = None, episodes: int = 20, seed: int = 0,
              on_candidate: Callable[[str, Candidate, Candidate], None] | None = None,
              on_result: Callable[[BaselineResult], None] | None = None) -> tuple[list[BaselineResult], dict]:
    """``run_path`` on each path in this process: the results and the gains-file entries of a
    constant policy. ``on_candidate(path, candidate, best)`` after each search candidate,
    ``on_result`` after each path."""
    results, entries = [], {}
    for p in paths:
        progress = None if on_candidate is None else functools.partial(on_candidate, Path(p).stem)
        r, entry = run_path(p, overrides, policy, gains, load, search, episodes, seed, progress)
        results.append(r)
        if entry is not None:
            entries[r.path] = entry
        if on_result is not None:
            on_result(r)
    return results, entries


POLICIES = ("constant", "zero", "random", "schedule")


def default_schedule(cfg: ControlConfig, base: np.ndarray) -> GainSchedule:
    """The hand-written schedule of ``--policy schedule`` around the constant gains ``base``
    (docs/environment.md says why): P and I rise with the measured curvature (a tight turn
    needs the steering to build up quickly) and the main loop's with |e_m| (a large error
    needs a fast correction)."""
    return GainSchedule(base=np.asarray(base, float), curve=np.array(SCHEDULE_CURVE),
                        error=np.array(SCHEDULE_ERROR), cfg=cfg)


def make_policy(name: str, cfg: ControlConfig, seed: int, base: np.ndarray | None = None) -> Any:
    """The reference policy ``name`` (not ``constant``) for ``--policy``; ``schedule`` needs
    ``base``, the constant gains it modulates."""
    if name == "zero":
        return FixedGains(np.zeros(6))
    if name == "random":
        return RandomActions(seed)
    if name == "schedule":
        if base is None:
            raise ConfigError("--policy schedule needs --gains or --load: the constant gains it modulates")
        return default_schedule(cfg, base)
    raise ConfigError(f"unknown policy {name!r} (expected one of {', '.join(POLICIES)})")


def run_policy(env: LineFollowEnv, path: str, policy: Any, episodes: int, seed: int, name: str) -> BaselineResult:
    """Test trials of a reference policy (``make_policy``); the action and gains of one that
    changes them every step (random actions, a gain schedule) are reported as NaN."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    rows = evaluate(env, policy, episodes, seed)
    action = np.asarray(policy.action, float) if isinstance(policy, FixedGains) else np.full(6, np.nan)
    gains = gains_from_action(action, env.cfg.control) if isinstance(policy, FixedGains) else action
    return BaselineResult(path, action, gains, rows, summarize(rows), policy=name)


# ---------------------------------------------------------------------------- gains files
def parse_gains(text: str, cfg: ControlConfig, action_space: bool = False) -> np.ndarray:
    """Six comma-separated numbers: physical gains, or (``action_space``) actions in [-1, 1]."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise ConfigError(f"--gains must be 6 comma-separated numbers, got {text!r}") from None
    if len(values) != 6 or not all(np.isfinite(values)):
        raise ConfigError(f"--gains must be 6 finite comma-separated numbers ({', '.join(GAIN_NAMES)}), got {text!r}")
    if action_space:
        if max(abs(v) for v in values) > 1.0:
            raise ConfigError(f"--gains in action space must lie in [-1, 1], got {text!r}")
        return gains_from_action(values, cfg)
    action_from_gains(values, cfg)  # range check: ConfigError naming the gain
    return np.array(values)


def search_entry(found: SearchResult | None, spec: SearchSpec | None, seed: int) -> dict[str, Any]:
    """The ``search`` block of a gains-file entry: the candidates scored, their trials and seed,
    and (after a search) the sampler, the study and the cost in env steps and CPU seconds."""
    if found is None or spec is None:
        return {"candidates": 0, "episodes": SearchSpec.episodes, "seed": seed}
    return {"candidates": len(found.candidates), "episodes": spec.episodes, "seed": spec.seed,
            "sampler": spec.sampler, "budget_steps": spec.budget_steps, "env_steps": found.env_steps,
            "cpu_s": round(found.cpu_s, 1), "study": found.study, "storage": found.storage}


def gains_entry(result: BaselineResult, search: dict[str, Any]) -> dict[str, Any]:
    """The YAML entry of one path in a gains file."""
    s = result.summary
    return {
        "gains": {n: round(float(v), 6) for n, v in zip(GAIN_NAMES, result.gains)},
        "action": [round(float(v), 6) for v in result.action],
        "search": search,
        "test": {"trials": s["trials"], "successes": s["successes"], "mean_abs_em": round(s["mean_abs_em"], 4),
                 "mean_steps": None if s["mean_steps"] != s["mean_steps"] else round(s["mean_steps"], 1)},
    }


def gains_file_text(entries: dict[str, dict]) -> str:
    """A gains file: one entry per path name, gains in physical units (``action`` is the same
    set in [-1, 1] for the gain ranges it was found with; ``load_gains`` reads ``gains``)."""
    head = "# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)\n"
    return head + yaml.safe_dump(entries, sort_keys=False)


# ---------------------------------------------------------------------------- report
#: Columns of ``lsacpid baseline --csv`` (one row per path), the table ``lsacpid report`` reads.
CSV_COLUMNS = ("path", "policy", "trials", "successes", "success_rate", "mean_abs_em", "mean_steps", *GAIN_NAMES)


def summary_rows(results: list[BaselineResult]) -> list[dict]:
    """One ``CSV_COLUMNS`` row per path: the policy, its test summary and its gains (empty
    where they vary from step to step)."""
    return [{"path": r.path, "policy": r.policy, **{k: r.summary[k] for k in CSV_COLUMNS[2:7]},
             **dict(zip(GAIN_NAMES, r.gains))} for r in results]


def report_markdown(results: list[BaselineResult], command: str) -> str:
    """A results page: one row per path (gains, successes, mean |e_m|, steps per lap)."""
    lines = [
        "# Fixed-gain baseline results",
        "",
        "Generated by `lsacpid baseline` (do not edit by hand); command:",
        "",
        f"    {command}",
        "",
        "Constant gains (physical units) in the same two-loop incremental PID and environment the",
        "LSAC agent tunes; trials are the runner's test seeds (the trials `lsacpid test` uses).",
        "",
        "| path | policy | k_mp | k_mi | k_md | k_cp | k_ci | k_cd | successes | mean abs e_m | steps per lap | failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        s = r.summary
        reasons: dict[str, int] = {}
        for row in r.rows:
            if not row["success"]:
                reasons[row["fail_reason"]] = reasons.get(row["fail_reason"], 0) + 1
        fails = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items())) or "-"
        steps = "-" if s["mean_steps"] != s["mean_steps"] else f"{s['mean_steps']:.0f}"
        gains = " | ".join("varies" if g != g else f"{g:.3f}" for g in r.gains)
        lines.append(f"| {r.path} | {r.policy} | {gains} | {s['successes']}/{s['trials']} | {s['mean_abs_em']:.3f} | {steps} | {fails} |")
    return "\n".join(lines) + "\n"
