"""Statistics over seeds with ``rliable`` (Agarwal et al. 2021, "Deep Reinforcement Learning at
the Edge of the Statistical Precipice"): the interquartile mean (IQM) with a stratified-bootstrap
95 % confidence interval, performance profiles, and the probability of improvement (PoI) of one
group of runs over another, on per-seed scores.

The per-seed scores are the sweep's own trial numbers (``sweep_trials.trial_stats``, from
``metrics.py``): final rolling success rate, convergence episode, steps per lap, final mean
|e_m|, final return (the unshaped reward's) and the final smoothness figures (the gains' total
variation per metre, ``gain_tv``, and CAPS's Sm of the commanded ω, ``omega_smoothness``), each
final score the mean over the last 100 episodes. Choices:

- One task (a path) per comparison: the score matrix is (seeds x 1), so rliable's stratified
  bootstrap is the bootstrap over seeds.
- Lower is better for the convergence episode, steps per lap, |e_m|, gain_tv and
  omega_smoothness: the PoI of X over Y is
  then computed on negated scores, so it always reads "P(a run of X is better than one of Y)".
- A run that never converged (``convergence_episode`` NaN: its final success rate is 0) is
  scored as converging at its budget + 1 episode, later than any run that converged; a run with
  no lap among its last 100 episodes has no steps per lap and is left out of that score (``n``
  says how many runs count).
- Fewer than ``MIN_SEEDS`` runs: no interval. The bootstrap over n runs has only C(2n-1, n)
  distinct resamples (n = 2: three), so a "95 % CI" would be the range of two numbers, and a
  single run has none; the estimate is printed with "n < 3: no CI" instead.
- The p-value is the two-sided Mann-Whitney U test (``scipy.stats.mannwhitneyu``) of the same
  scores: PoI is U / (n_x n_y). A difference is stated as shown only when the PoI interval
  excludes 0.5 *and* p < 0.05: with few seeds the percentile bootstrap's interval is too narrow
  (3 seeds each: a PoI interval of [0.56, 1] beside p = 0.2), the exact test is not.
- Reproducible: every bootstrap draws from numpy's generator seeded with ``BOOTSTRAP_SEED``, so
  a rerun on the same runs gives the same numbers. Bootstrap replications: 5,000 for IQM and
  PoI (rliable's default is 50,000; a group of 5 seeds has only 126 distinct resamples, and
  50,000 cost 35 s of CPU per PoI here against 3.5 s), 2,000 for profiles (rliable's default).

``rliable`` (with ``arch``, SciPy and seaborn) is imported only when a function here is called.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

#: Below this many runs a group gets no bootstrap interval (see the module docstring).
MIN_SEEDS = 3
BOOTSTRAP_SEED = 0
REPS = 5_000
PROFILE_REPS = 2_000
CONFIDENCE = 0.95
#: A difference is stated as shown when the PoI interval excludes 0.5 and the Mann-Whitney p is below this.
ALPHA = 0.05


@dataclass(frozen=True)
class Score:
    """A per-seed score: its key in ``trial_stats``, its label, and its direction."""

    key: str
    label: str
    higher_is_better: bool


SCORES = (
    Score("final_success_rate", "final success rate", True),
    Score("convergence_episode", "convergence episode", False),
    Score("steps_per_lap", "steps per lap", False),
    Score("final_abs_em", "final mean abs e_m", False),
    Score("final_return", "final return", True),
    Score("final_gain_tv", "final gain_tv", False),
    Score("final_omega_smoothness", "final omega_smoothness", False),
)
SCORE_BY_KEY = {s.key: s for s in SCORES}


class Estimate(NamedTuple):
    """IQM of ``n`` runs and its 95 % interval (NaN bounds when ``n < MIN_SEEDS``)."""

    iqm: float
    low: float
    high: float
    n: int

    @property
    def has_ci(self) -> bool:
        return not math.isnan(self.low)


class Improvement(NamedTuple):
    """How group X compares with group Y on one score: PoI of X over Y with its 95 % interval,
    the IQM difference X - Y with its interval, the two-sided Mann-Whitney p-value, and the
    run counts. Intervals are NaN when either group has fewer than ``MIN_SEEDS`` runs."""

    poi: float
    poi_low: float
    poi_high: float
    diff: float
    diff_low: float
    diff_high: float
    p_value: float
    n_x: int
    n_y: int

    @property
    def has_ci(self) -> bool:
        return not math.isnan(self.poi_low)


def run_scores(stats: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    """One group's per-seed values of score ``key`` from ``trial_stats`` dicts, as rliable's
    (runs x 1) matrix: an unconverged run's convergence episode is its budget + 1, a missing
    value (NaN) is left out."""
    values = []
    for s in stats:
        v = float(s.get(key, math.nan))
        if key == "convergence_episode" and math.isnan(v) and s.get("episodes"):
            v = float(s["episodes"]) + 1.0
        if not math.isnan(v):
            values.append(v)
    return np.asarray(values, dtype=float).reshape(-1, 1)


def _interval_estimates(scores: dict, func, reps: int) -> tuple[dict, dict]:
    """``rliable.library.get_interval_estimates`` drawing from the fixed seed. rliable 1.2's
    stratified bootstrap resamples with the global ``np.random.choice`` whatever
    ``random_state`` it is given, so the global generator is seeded for the call and its state
    restored after it."""
    from rliable import library

    state = np.random.get_state()
    np.random.seed(BOOTSTRAP_SEED)
    try:
        return library.get_interval_estimates(scores, func, reps=reps, confidence_interval_size=CONFIDENCE)
    finally:
        np.random.set_state(state)


def iqm_value(x: np.ndarray) -> float:
    """The IQM alone (rliable's ``aggregate_iqm``), without its bootstrap: what a rule ranks by."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(x))


def iqm(scores: np.ndarray) -> Estimate:
    """IQM of a (runs x 1) score matrix with its stratified-bootstrap 95 % CI."""
    n = int(scores.shape[0])
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    if n < MIN_SEEDS:
        return Estimate(iqm_value(scores), math.nan, math.nan, n)
    point, interval = _interval_estimates({"x": scores}, lambda x: np.array([iqm_value(x)]), REPS)
    return Estimate(float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0]), n)


def improvement(x: np.ndarray, y: np.ndarray, higher_is_better: bool) -> Improvement:
    """PoI of X over Y (rliable's ``probability_of_improvement``, on negated scores where lower
    is better), the IQM difference X - Y, both with stratified-bootstrap 95 % CIs, and the
    two-sided Mann-Whitney U p-value."""
    from rliable import metrics
    from scipy.stats import mannwhitneyu

    n_x, n_y = int(x.shape[0]), int(y.shape[0])
    if n_x == 0 or n_y == 0:
        return Improvement(*(math.nan,) * 7, n_x, n_y)
    sign = 1.0 if higher_is_better else -1.0

    def poi(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([metrics.probability_of_improvement(sign * a, sign * b)])

    def diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([iqm_value(a) - iqm_value(b)])

    p_value = 1.0 if np.array_equal(np.sort(x[:, 0]), np.sort(y[:, 0])) else float(
        mannwhitneyu(x[:, 0], y[:, 0], alternative="two-sided").pvalue)
    if min(n_x, n_y) < MIN_SEEDS:
        return Improvement(float(poi(x, y)[0]), math.nan, math.nan, float(diff(x, y)[0]), math.nan, math.nan,
                           p_value, n_x, n_y)
    estimates = []
    for func in (poi, diff):
        point, interval = _interval_estimates({"xy": (x, y)}, func, REPS)
        estimates += [float(point["xy"][0]), float(interval["xy"][0, 0]), float(interval["xy"][1, 0])]
    return Improvement(*estimates, p_value, n_x, n_y)


def performance_profiles(groups: Mapping[str, np.ndarray], taus: np.ndarray, higher_is_better: bool = True
                         ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's score distributions per group: the fraction of runs with a score above each
    τ (below it where lower is better), and their 95 % bands ((2, len(taus)) arrays; NaN for a
    group with fewer than ``MIN_SEEDS`` runs)."""
    from rliable import library

    sign = 1.0 if higher_is_better else -1.0

    def profile(x: np.ndarray) -> np.ndarray:
        return library.score_distributions(sign * x, sign * np.asarray(taus, dtype=float))

    profiles, bands = {}, {}
    for name, scores in groups.items():
        if scores.shape[0] < MIN_SEEDS:
            profiles[name] = profile(scores) if scores.shape[0] else np.full(len(taus), math.nan)
            bands[name] = np.full((2, len(taus)), math.nan)
            continue
        point, interval = _interval_estimates({name: scores}, profile, PROFILE_REPS)
        profiles[name], bands[name] = point[name], interval[name]
    return profiles, bands


def format_estimate(e: Estimate, digits: str = ".3g") -> str:
    """"0.82 [0.71, 0.9] (n=5)", or "0.82 (n=2 < 3: no CI)"."""
    if e.n == 0:
        return "- (no runs)"
    if not e.has_ci:
        return f"{e.iqm:{digits}} (n={e.n} < {MIN_SEEDS}: no CI)"
    return f"{e.iqm:{digits}} [{e.low:{digits}}, {e.high:{digits}}] (n={e.n})"


def finding(r: Improvement) -> str:
    """``better``, ``worse`` (X than Y: the PoI interval excludes 0.5 and p < ALPHA) or ``none``."""
    shown = r.has_ci and r.p_value < ALPHA
    return "better" if shown and r.poi_low > 0.5 else "worse" if shown and r.poi_high < 0.5 else "none"


def verdict(name_x: str, name_y: str, score: Score, r: Improvement) -> str:
    """The comparison in one plain sentence."""
    if r.n_x == 0 or r.n_y == 0:
        return f"{score.label}: no runs to compare."
    if not r.has_ci:
        return (f"{score.label}: too few seeds to test ({r.n_x} and {r.n_y}; at least {MIN_SEEDS} each needed); "
                f"PoI of {name_x} over {name_y} {r.poi:.2f}, IQM difference {r.diff:.3g}, no interval.")
    found = finding(r)
    finding_text = (f"{name_x} is better" if found == "better" else f"{name_x} is worse" if found == "worse"
                    else f"no difference is shown between {name_x} and {name_y}")
    return (f"{score.label}: {finding_text} (PoI {r.poi:.2f} [{r.poi_low:.2f}, {r.poi_high:.2f}], IQM difference "
            f"{r.diff:.3g} [{r.diff_low:.3g}, {r.diff_high:.3g}], Mann-Whitney p = {r.p_value:.3g}, "
            f"{r.n_x} vs {r.n_y} seeds).")
