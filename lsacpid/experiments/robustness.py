"""Robustness: every controller on every operating condition of a grid and every path, seeded
trials, and the tables and heat map of success and |e_m| per condition and controller.

A controller is a run folder (``lsacpid train``, ``train-sb3``) or a gains file (``lsacpid
baseline --save``). A grid is ``configs/conditions/NAME.yaml`` or a file
(``lsacpid.sim.conditions.load_grid``); a condition is tested as the test overrides it stands
for (``robot.payload_kg=12`` ...), on the controller's own config for a run folder, on the
default config for a gains file (its gains for the tested path, or its only entry).

Jobs. One (controller, condition, path) test is one job, a plain function of plain arguments
(``robustness_job``) run by ``lsacpid.experiments.jobs``' runner: in a process of its own
(``workers`` at a time) or as a Ray task of one CPU (``--backend ray``); a worker that dies (a
kill, the out-of-memory killer) costs only its own test, which is started again once. Serially
(the local backend, ``workers`` 1) the jobs run in this process.

Cache and resume. A run folder's tests are its test CSVs (``lsacpid.experiments.testcache``: the
same files ``lsacpid test --override ...`` writes and reads back); a gains file's are kept in
``OUT/gains_tests/<file stem>-<digest of the tested gains>/`` in the same format, tagged with the
six gains the test uses (not the file's bytes, which also record a search's CPU time and study
path: two study folders of the same gains hold the same cache). So a rerun
of an interrupted command tests only what is missing.

Every input is checked before anything is tested or written (paths, grid, controllers, each
condition on each controller's config, the output folder); the tables are written only once
every job has a result.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lsacpid.baselines.gain_search import FixedGains
from lsacpid.config import Config, compose, env_config
from lsacpid.errors import ConfigError, LsacpidError
from lsacpid.experiments import testcache
from lsacpid.experiments.jobs import JobDied, check_backend, job_runner
from lsacpid.experiments.plots import save_figure
from lsacpid.experiments.testing import test_run, tested_config
from lsacpid.sim import conditions
from lsacpid.sim.track import load_path
from lsacpid.storage import rundir
from lsacpid.storage.fileio import write_csv
from lsacpid.task.control import action_from_gains, load_gains
from lsacpid.task.env import LineFollowEnv
from lsacpid.training.episodes import TEST_STREAM, episode_seed, evaluate, summarize

#: Columns of ``OUT/robustness.csv``: one row per controller, condition and path; the condition's
#: values follow (empty: the controller's own value).
COLUMNS = ("controller", "kind", "source", "condition", "path", "trials", "successes", "success_rate",
           "mean_abs_em", "mean_steps", *(conditions.COLUMN_PREFIX + a for a in conditions.AXES))
CSV_NAME, MD_NAME, FIGURE_NAME = "robustness.csv", "robustness.md", "robustness.png"
GAINS_TESTS = "gains_tests"
GAINS_TAGS = ("gains_sha", "path_sha", "overrides", "config_sha")


@dataclass(frozen=True)
class Controller:
    """A controller to test: ``kind`` "run" (a run folder) or "gains" (a gains file)."""

    source: Path
    kind: str
    label: str


def controllers(sources: list[Path]) -> list[Controller]:
    """Each source as a run folder or a gains file, labelled by its name, or where names agree by
    the fewest last path parts that tell them apart (``lambda/algo.lam=1__seed=0`` beside
    ``randomized/algo.lam=1__seed=0``: labels that do not depend on where the study folder is);
    ``ConfigError`` for anything else."""
    found = []
    for s in sources:
        if s.is_dir():
            kind = "run"
            if not (s / rundir.CONFIG_FILE).is_file():
                raise ConfigError(f"{s} is not a run folder (no {rundir.CONFIG_FILE})")
        elif s.is_file() and s.suffix in (".yaml", ".yml"):
            kind = "gains"
        else:
            raise ConfigError(f"controller {s}: expected a run folder or a gains file (.yaml from baseline --save)")
        found.append((s, kind))
    return [Controller(s, kind, _label(i, found)) for i, (s, kind) in enumerate(found)]


def _tail(source: Path, kind: str, depth: int) -> str:
    """The last ``depth`` parts of a controller's path, a gains file's without its suffix."""
    text = "/".join(source.parts[-depth:])
    return text.removesuffix(source.suffix) if kind == "gains" else text


def _label(i: int, found: list[tuple[Path, str]]) -> str:
    """Controller ``i``'s label: its fewest last path parts that no other controller's share;
    its whole path if none do (the same source given twice)."""
    s, kind = found[i]
    others = found[:i] + found[i + 1:]
    for depth in range(1, len(s.parts) + 1):
        if all(_tail(o, k, depth) != _tail(s, kind, depth) for o, k in others):
            return _tail(s, kind, depth)
    return str(s)


def gains_for(file: Path, path: str, cfg: Config) -> np.ndarray:
    """The physical gains of a gains file for ``path``: its entry of that name, else its only one."""
    stem = Path(path).stem
    try:
        data = yaml.safe_load(file.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f"{file}: not a gains file ({' '.join(str(exc).split())[:200]})") from None
    if isinstance(data, dict) and stem not in data and len(data) == 1:
        stem = next(iter(data))
    return load_gains(file, stem, cfg.control)


def gains_config(path: str, condition: dict[str, float]) -> Config:
    """The default config on ``path`` under ``condition`` (a gains file's test world)."""
    return conditions.with_condition(_default_config(path), condition)


@functools.lru_cache(maxsize=16)
def _default_config(path: str) -> Config:
    """The default config on ``path``, composed once per process (configs are never changed in
    place: ``with_condition`` replaces the nodes it sets)."""
    return compose([f"path={path}"])


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:12]


def gains_test(file: str, path: str, condition: dict[str, float], episodes: int, seed: int, cache: str) -> dict:
    """Test a gains file's gains on ``path`` under ``condition``: the runner's test trials,
    cached under ``cache`` (module docstring). Returns ``summarize``'s figures."""
    f = Path(file)
    cfg = gains_config(path, condition)
    overrides = testcache.check_test_overrides(conditions.overrides(condition))
    gains = gains_for(f, path, cfg)
    tag = {"gains_sha": _digest(repr([float(g) for g in gains]).encode()),
           "path_sha": testcache.path_digest(cfg.path), "overrides": " ".join(overrides),
           "config_sha": testcache.config_digest(cfg)}
    folder = Path(cache) / f"{f.stem}-{tag['gains_sha']}"
    folder.mkdir(parents=True, exist_ok=True)
    name = testcache.csv_stem(Path(cfg.path).stem, overrides, episodes, seed)
    old, out = testcache.find_cached(folder, name, tag, [episode_seed(seed, TEST_STREAM, i) for i in range(episodes)])
    if old is not None:
        return summarize(old)
    env = LineFollowEnv(env_config(cfg))
    try:
        rows = evaluate(env, FixedGains(action_from_gains(gains, cfg.control)), episodes, seed)
    finally:
        env.close()
    write_csv(out, rundir.TEST_COLUMNS + GAINS_TAGS, [{**r, **tag} for r in rows])
    return summarize(rows)


def robustness_job(kind: str, source: str, condition: tuple[tuple[str, float], ...], path: str, episodes: int,
                   seed: int, cache: str) -> dict:
    """One test (a job: plain arguments, picklable, for a process or a cluster task): the
    controller ``source`` on ``path`` under ``condition`` (axis, value pairs)."""
    values = dict(condition)
    if kind == "run":
        return test_run(source, path, episodes, seed, conditions.overrides(values))[0]
    return gains_test(source, path, values, episodes, seed, cache)


# ---------------------------------------------------------------------------- checks
def check_inputs(ctrls: list[Controller], grid: list[conditions.Condition], paths: list[str], episodes: int) -> None:
    """``ConfigError`` for any path, controller or (controller, condition) that cannot be tested."""
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    if not paths:
        raise ConfigError("--paths: give at least one path")
    for p in paths:
        load_path(p)
    for c in ctrls:
        for cond in grid:
            where = f"condition '{cond.name}' on {c.source}"
            try:
                if c.kind == "run":
                    tested_config(c.source, None, conditions.overrides(cond.values))
                else:
                    for p in paths:
                        gains_for(c.source, p, gains_config(p, cond.values))
            except ConfigError as exc:
                raise ConfigError(f"{where}: {exc}") from None


def output_files(out: Path) -> tuple[Path, Path, Path]:
    """``OUT/robustness.{csv,md,png}``; ``LsacpidError`` if ``OUT`` is a file or holds a
    ``robustness.csv`` this command did not write."""
    if out.exists() and not out.is_dir():
        raise LsacpidError(f"--out: {out} is a file; give a folder")
    files = out / CSV_NAME, out / MD_NAME, out / FIGURE_NAME
    if files[0].exists():
        with open(files[0], errors="replace") as fh:
            if not fh.readline().startswith(",".join(COLUMNS[:5])):
                raise LsacpidError(f"--out: {files[0]} exists and is not a robustness table; choose another --out")
    return files


# ---------------------------------------------------------------------------- the study
def run_robustness(sources: list[Path], grid_name: str, paths: list[str], episodes: int, seed: int, out: Path,
                   workers: int = 1, retries: int = 1,
                   on_result: Callable[[dict], None] | None = None,
                   on_retry: Callable[[str, str, int], None] | None = None,
                   backend: str = "local", address: str | None = None) -> tuple[Path, Path, Path]:
    """Test every controller on every condition of the grid on every path (module docstring);
    write ``OUT/robustness.csv``, ``.md`` and ``.png``. ``on_result(row)`` follows each finished
    test; ``on_retry(job, why, attempt)`` each restart of a job whose worker died. The jobs run
    on ``lsacpid.experiments.jobs``' runner: local processes, or Ray tasks (``backend`` ray at
    ``address``)."""
    check_backend(backend, address)
    grid = conditions.load_grid(grid_name)
    ctrls = controllers(sources)
    check_inputs(ctrls, grid, paths, episodes)
    files = output_files(out)
    keys = [(c, cond, p) for c in ctrls for cond in grid for p in paths]
    cache = str((out / GAINS_TESTS).resolve())
    jobs = [(c.kind, str(c.source.resolve()), tuple(cond.values.items()), _for_workers(p), episodes, seed, cache)
            for c, cond, p in keys]
    rows: dict[int, dict] = {}
    lost: list[str] = []

    def done(k: int, summary: Any) -> None:
        c, cond, p = keys[k]
        if isinstance(summary, JobDied):
            lost.append(f"{c.label} / {cond.name} / {Path(p).stem}: {summary}")
            return
        rows[k] = result_row(c, cond, p, summary)
        if on_result is not None:
            on_result(rows[k])

    if backend == "local" and workers <= 1:
        for k, job in enumerate(jobs):
            done(k, robustness_job(*job))
    else:
        def retried(k: int, why: str, attempt: int) -> None:
            if on_retry is not None:
                on_retry(_job_name(keys[k]), why, attempt)

        with job_runner(backend, workers, address) as runner:
            for k, summary, _ in runner.run(robustness_job, jobs, retries, retried):
                done(k, summary)
    if lost:
        raise LsacpidError(f"the worker of {len(lost)} test(s) died twice: {'; '.join(lost)}; rerun the same "
                           "command to test only these (finished tests are read back)")
    table = [rows[k] for k in range(len(keys))]
    out.mkdir(parents=True, exist_ok=True)
    write_csv(files[0], COLUMNS, table)
    labels = [c.label for c in ctrls]
    names = [cond.name for cond in grid]
    files[1].write_text(markdown(table, labels, names, paths, episodes, seed, grid_name))
    heat_map(table, labels, names, files[2])
    return files


def _job_name(key: tuple) -> str:
    c, cond, p = key
    return f"{c.label} / {cond.name} / {Path(p).stem}"


def _for_workers(path: str) -> str:
    """A path file given relative, made absolute (a worker's working directory may differ)."""
    return str(Path(path).resolve()) if Path(path).suffix in (".yaml", ".yml") else path


def result_row(c: Controller, cond: conditions.Condition, path: str, summary: dict) -> dict:
    """One ``COLUMNS`` row."""
    return {"controller": c.label, "kind": c.kind, "source": str(c.source), "condition": cond.name,
            "path": Path(path).stem, **{k: summary[k] for k in COLUMNS[5:10]},
            **{conditions.COLUMN_PREFIX + a: v for a, v in cond.values.items()}}


# ---------------------------------------------------------------------------- tables, figure
def pooled(table: list[dict], labels: list[str], names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(success rate, mean |e_m|) per condition (rows) and controller (columns), over the paths
    (every trial weighs the same)."""
    rate = np.full((len(names), len(labels)), math.nan)
    em = np.full_like(rate, math.nan)
    for i, n in enumerate(names):
        for j, c in enumerate(labels):
            sel = [r for r in table if r["condition"] == n and r["controller"] == c]
            trials = sum(r["trials"] for r in sel)
            rate[i, j] = sum(r["successes"] for r in sel) / trials
            em[i, j] = sum(r["mean_abs_em"] * r["trials"] for r in sel) / trials
    return rate, em


def markdown(table: list[dict], labels: list[str], names: list[str], paths: list[str], episodes: int, seed: int,
             grid_name: str) -> str:
    """Success rate and mean |e_m| per condition and controller (pooled over the paths), then
    the successes per path."""
    rate, em = pooled(table, labels, names)
    stems = [Path(p).stem for p in paths]
    head = ["| Condition | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    title = f"# Robustness: grid {Path(grid_name).stem}, paths {', '.join(stems)}, {episodes} trials each (seed {seed})"
    lines = [title, "", "## Success rate (all paths)", "", *head]
    lines += [f"| {n} | " + " | ".join(f"{v:.0%}" for v in rate[i]) + " |" for i, n in enumerate(names)]
    lines += ["", "## Mean |e_m| (all paths)", "", *head]
    lines += [f"| {n} | " + " | ".join(f"{v:.3f}" for v in em[i]) + " |" for i, n in enumerate(names)]
    lines += ["", "## Successes per path", "", "| Condition | Controller | " + " | ".join(stems) + " |",
              "|---|---|" + "---|" * len(stems)]
    for n in names:
        for c in labels:
            cells = [next(f"{r['successes']}/{r['trials']}" for r in table
                          if r["condition"] == n and r["controller"] == c and r["path"] == s) for s in stems]
            lines.append(f"| {n} | {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def heat_map(table: list[dict], labels: list[str], names: list[str], out: Path) -> None:
    """Two heat maps side by side, conditions down and controllers across: success rate and
    mean |e_m| (pooled over the paths), each cell labelled with its value."""
    from matplotlib.figure import Figure

    rate, em = pooled(table, labels, names)
    names_in = 0.09 * max(len(n) for n in names)  # room for the condition names, inches
    fig = Figure(figsize=(names_in + 2.0 + 2.0 * max(len(labels), 2), 1.6 + 0.4 * len(names)), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, values, title, cmap, fmt, vmax in ((axes[0], rate, "success rate", "RdYlGn", "{:.0%}", 1.0),
                                               (axes[1], em, "mean |e_m|", "viridis_r", "{:.3f}", None)):
        image = ax.imshow(values, cmap=cmap, vmin=0.0, vmax=vmax if vmax is not None else np.nanmax(values) or 1.0,
                          aspect="auto")
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
        ax.set_yticks(range(len(names)), names)
        ax.tick_params(axis="y", labelleft=ax is axes[0])
        ax.set_title(title)
        for (i, j), v in np.ndenumerate(values):
            r, g, b, _ = image.cmap(image.norm(v))
            ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=8,
                    color="black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white")
        fig.colorbar(image, ax=ax, shrink=0.8)
    save_figure(fig, out, dpi=120)
