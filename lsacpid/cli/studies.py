"""``sweep-lambda``, ``baseline`` and ``search-gains``: the λ sweeps and the fixed-gain PID."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from lsacpid.cli.common import (
    ADDRESS_OPTION,
    BACKEND_OPTION,
    app,
    check_out_file,
    split_list,
    summary_line,
    user_errors,
)
from lsacpid.errors import LsacpidError


@app.command("sweep-lambda")
@user_errors
def sweep_lambda(
    overrides: Annotated[
        Optional[list[str]],
        typer.Argument(help="Hydra overrides; a=1,2 (or range/choice) sweeps, e.g. algo.lam=0,0.35,1,1.5"),
    ] = None,
    seeds: Annotated[int, typer.Option(help="Seeds per config: seed=0..K-1.")] = 3,
    workers: Annotated[int, typer.Option(help="Parallel trials (local processes / local Ray CPUs).")] = 1,
    name: Annotated[Optional[str], typer.Option(help="Sweep folder name (default: derived from the overrides).")] = None,
    root: Annotated[Path, typer.Option(help="Parent folder of sweep folders.")] = Path("runs/sweeps"),
    config_dir: Annotated[Optional[str], typer.Option(help="Extra config folder searched after the shipped configs/.")] = None,
    backend: Annotated[str, typer.Option(help="local (process pool) or ray.")] = "local",
    address: Annotated[Optional[str], typer.Option(help="Ray address (auto, host:port, ray://...); local or none starts one.")] = None,
    retries: Annotated[int, typer.Option(min=0, help="Start a trial whose worker died again, from its last checkpoint, up to N times.")] = 1,
    trainer: Annotated[str, typer.Option(help="lsac (our agent, as train) or sb3 (SB3's SAC, as train-sb3).")] = "lsac",
) -> None:
    """Train configs x seeds; aggregate convergence, success rate and steps per lap.

    One run folder per trial; a rerun skips finished trials; writes
    trials.csv and aggregate.csv (mean and 95 % CI per swept value)."""
    from lsacpid.experiments.sweep import run_sweep
    from lsacpid.experiments.sweep_trials import default_sweep_name
    from lsacpid.storage.rundir import AGGREGATE_CSV
    from lsacpid.training.progress import SweepProgress

    overrides = list(overrides or [])
    if name is not None and (name in (".", "..") or "/" in name):
        raise LsacpidError(f"--name must be a folder name, got {name!r}")  # no sweep outside --root
    sweep_dir = root / (name or default_sweep_name(overrides, seeds, trainer))
    try:
        with SweepProgress() as progress:
            report = run_sweep(
                overrides, seeds, sweep_dir, workers=workers, config_dir=config_dir, backend=backend,
                address=address, retries=retries, on_start=progress.on_start, on_result=progress.on_result,
                on_retry=progress.on_retry, trainer=trainer,
            )
    except KeyboardInterrupt:
        typer.echo(f"interrupted; rerun the same command (--name {sweep_dir.name}) to continue", err=True)
        raise typer.Exit(code=130) from None
    done = len(report.results) - len(report.failed)
    typer.echo(f"{sweep_dir}: {done}/{len(report.results)} trials done ({len(report.skipped)} skipped, "
               f"{len(report.failed)} failed); aggregate: {sweep_dir / AGGREGATE_CSV}")
    if report.failed:
        raise typer.Exit(code=1)


@app.command()
@user_errors
def baseline(
    paths: Annotated[str, typer.Argument(help="Path name(s) under configs/paths/ or YAML file(s), comma-separated.")],
    overrides: Annotated[Optional[list[str]], typer.Argument(help="Config overrides (control.omega_max=2 env.max_steps=3000).")] = None,
    gains: Annotated[Optional[str], typer.Option(help="Six comma-separated gains k_mp,k_mi,k_md,k_cp,k_ci,k_cd in physical units (default 1,0.1,0,0,0,0); the search starts from them.")] = None,
    action_space: Annotated[bool, typer.Option("--action-space", help="--gains are actions in [-1, 1] (mapped onto the gain ranges).")] = False,
    load: Annotated[Optional[Path], typer.Option(help="Gains file written by --save: each path's stored gains.")] = None,
    search: Annotated[int, typer.Option(help="Search this many candidate gain sets first (0: no search, or until --budget-steps); the study's total: a rerun resumes it.")] = 0,
    search_episodes: Annotated[int, typer.Option(help="Search trials per candidate (stops at its first failure).")] = 3,
    sampler: Annotated[str, typer.Option(help="random (the project's seeded sampler), tpe or cmaes (Optuna's).")] = "random",
    storage: Annotated[Optional[str], typer.Option(help="Study storage, e.g. sqlite:///runs/tuning/NAME.db (default: STEM.study.db beside --save, --csv or --report, else runs/tuning/baseline.db).")] = None,
    workers: Annotated[int, typer.Option(help="Parallel processes scoring candidates of the same study (with a search on the local backend); else paths run at a time, each a job.")] = 1,
    backend: Annotated[str, BACKEND_OPTION] = "local",
    address: Annotated[Optional[str], ADDRESS_OPTION] = None,
    budget_steps: Annotated[int, typer.Option(help="Stop the search once it has spent this many env steps (0: no budget).")] = 0,
    episodes: Annotated[int, typer.Option(help="Test trials (the runner's test seeds).")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the search and of the trials.")] = 0,
    save: Annotated[Optional[Path], typer.Option(help="Write the gains used per path to this YAML file.")] = None,
    report: Annotated[Optional[Path], typer.Option(help="Write a markdown results page to this file.")] = None,
    csv: Annotated[Optional[Path], typer.Option(help="Write one CSV row per path (policy, successes, mean |e_m|, steps, gains): the table `lsacpid report` reads.")] = None,
    force: Annotated[bool, typer.Option(help="Replace existing --save / --report / --csv files.")] = False,
    policy: Annotated[str, typer.Option(help="constant: the gains given, loaded or searched (default); zero: action 0 "
                                        "(the untrained actor's mean, the middle of every gain range); random: uniform "
                                        "random actions every step; schedule: the hand-written gain schedule "
                                        "(baseline.default_schedule) around the --gains or --load gains.")] = "constant",
) -> None:
    """Run the fixed-gain PID baseline (gains given, loaded or searched) on paths, or a
    reference policy (--policy zero, random, schedule) in the same controller.

    Prints successes out of --episodes, mean |e_m| and steps per lap for each path."""
    import shlex
    import sys

    from lsacpid.baselines import fixed_gains as bl

    path_list = split_list(paths, "PATHS")
    if policy not in bl.POLICIES:
        raise LsacpidError(f"--policy must be one of {', '.join(bl.POLICIES)}, got {policy!r}")
    searching = bool(search or budget_steps)
    if policy != "constant" and (searching or save is not None):
        raise LsacpidError(f"--policy {policy} takes no --search or --save")
    if search < 0:
        raise LsacpidError(f"--search must be >= 0, got {search}")
    if policy in ("zero", "random") and (gains is not None or load is not None):
        raise LsacpidError(f"--policy {policy} takes no --gains or --load")
    if policy == "schedule" and gains is None and load is None:
        raise LsacpidError("--policy schedule needs --gains or --load: the constant gains it modulates")
    if gains is not None and load is not None:
        raise LsacpidError("give --gains or --load, not both")
    outputs = [(o, f) for o, f in (("--save", save), ("--report", report), ("--csv", csv)) if f is not None]
    for i, (option, f) in enumerate(outputs):
        for other, g in outputs[i + 1:]:
            if f.resolve() == g.resolve():
                raise LsacpidError(f"{option} and {other} name the same file")
    for option, f in outputs:  # checked before the (possibly long) runs
        check_out_file(f, force, option, suffix=None)
    spec = None
    if searching:
        if storage is None:
            beside = next((f for _, f in outputs), None)
            db = Path("runs/tuning/baseline.db") if beside is None else beside.with_name(beside.stem + ".study.db")
            storage = f"sqlite:///{db}"
        spec = bl.SearchSpec(sampler, search or None, search_episodes, seed, budget_steps, storage, workers)
        spec.validate(episode_steps=0)  # the budget against an episode: once the envs exist
    of = f"/{search}" if search else ""

    def on_candidate(name: str, c: bl.Candidate, best: bl.Candidate) -> None:
        typer.echo(f"  {name} candidate {c.index + 1}{of}: {c.successes}/{c.tried} ok, progress "
                   f"{c.progress:.2f}, |e_m| {c.mean_abs_em:.3f}, {c.env_steps} steps (best: #{best.index + 1})", err=True)

    def on_result(r: bl.BaselineResult) -> None:
        if r.search is not None:
            f = r.search
            typer.echo(f"{r.path}: search cost {f.env_steps} env steps, {f.cpu_s:.1f} s CPU over {len(f.candidates)} "
                       f"candidates ({f.new} new; sampler {sampler}; study {f.study} in {f.storage})")
        typer.echo(summary_line(r.path, r.summary) + ("; gains " + " ".join(
            f"{n}={v:.3g}" for n, v in zip(bl.GAIN_NAMES, r.gains)) if policy == "constant" else f"; policy {policy}"))

    start = None if gains is None else (gains, action_space)
    as_jobs = backend != "local" or (workers > 1 and not searching)  # else in this process, as before
    if as_jobs and searching and workers > 1:
        raise LsacpidError("--workers > 1 with a search runs its candidates in local processes: not with --backend ray")
    try:
        if as_jobs:
            from lsacpid.experiments.fixed_pid import baseline_jobs

            results, entries = baseline_jobs(path_list, list(overrides or []), policy, start, load, spec, episodes,
                                             seed, workers, backend, address, on_result)
        else:
            from lsacpid.experiments.jobs import check_backend

            check_backend(backend, address)
            results, entries = bl.run_paths(path_list, list(overrides or []), policy, start, load, spec, episodes,
                                            seed, on_candidate, on_result)
    except KeyboardInterrupt:
        typer.echo(f"interrupted; rerun the same command to resume the search ({storage})", err=True)
        raise typer.Exit(code=130) from None
    if save is not None:
        save.write_text(bl.gains_file_text(entries))
        typer.echo(f"wrote {save}")
    if report is not None:
        report.write_text(bl.report_markdown(results, shlex.join(["lsacpid", *sys.argv[1:]])))
        typer.echo(f"wrote {report}")
    if csv is not None:
        from lsacpid.storage.fileio import write_csv

        write_csv(csv, bl.CSV_COLUMNS, bl.summary_rows(results))
        typer.echo(f"wrote {csv}")


@app.command("search-gains")
@user_errors
def search_gains(
    paths: Annotated[str, typer.Argument(help="Path name(s) under configs/paths/ or YAML file(s), comma-separated.")],
    overrides: Annotated[Optional[list[str]], typer.Argument(help="Config overrides of every search and test (sim=randomized: searches scored over sampled conditions; tests stay nominal).")] = None,
    samplers: Annotated[Optional[str], typer.Option(help="Comma-separated samplers of random, tpe, cmaes (default: all three).")] = None,
    sampler_from: Annotated[Optional[Path], typer.Option(help="Instead of --samplers: the best sampler of an earlier search-gains --out folder (its best.yaml).")] = None,
    seeds: Annotated[int, typer.Option(help="Search seeds per path and sampler: 0..K-1.")] = 5,
    budget_steps: Annotated[int, typer.Option(help="Env steps per search (0: give --budget-from).")] = 0,
    budget_from: Annotated[Optional[list[Path]], typer.Option(help="The learners' budget instead: the median env steps of the finished lambda = 1 trainings of these sweep or run folders (repeatable).")] = None,
    search_episodes: Annotated[int, typer.Option(help="Search trials per candidate (stops at its first failure).")] = 3,
    trials: Annotated[int, typer.Option(help="Test trials of each search's best gains (the runner's test seeds).")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the test trials.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Jobs at a time (local processes / local Ray CPUs).")] = 1,
    backend: Annotated[str, BACKEND_OPTION] = "local",
    address: Annotated[Optional[str], ADDRESS_OPTION] = None,
    out: Annotated[Path, typer.Option(help="Folder of the searches: one folder each, searches.csv, best.yaml, seed=K.yaml.")] = Path("runs/search_gains"),
    save: Annotated[Optional[Path], typer.Option(help="Also write each path's best search's gains into this file (baseline --save format; its entries of other paths, from other --out folders, are kept).")] = None,
) -> None:
    """Search constant PID gains for each path x sampler x seed at one env-step budget, and test
    each search's best gains; every search and every test is a job on the backend.

    A rerun skips finished searches and tests and resumes an interrupted search (its Optuna
    study). The best sampler and search of each path (best.yaml) follow a fixed rule: the
    highest IQM over seeds of the test success rate, ties by the lowest IQM of mean |e_m|."""
    from lsacpid.experiments import fixed_pid

    path_list = split_list(paths, "PATHS")
    if sampler_from is not None:
        if samplers is not None:
            raise LsacpidError("give --samplers or --sampler-from, not both")
        sampler_list = [fixed_pid.sampler_from(sampler_from)]
    else:
        sampler_list = split_list(samplers or "random,tpe,cmaes", "--samplers")
    if (budget_steps > 0) == bool(budget_from):
        raise LsacpidError("give --budget-steps S (> 0) or --budget-from SWEEP_OR_RUN, one of them")
    overrides = list(overrides or [])
    if budget_from:
        budget_steps, source = fixed_pid.learners_budget(budget_from)
        typer.echo(f"budget: {budget_steps} env steps per search ({source}; on a path whose episode step limit "
                   "is above it, that limit)")
    settings = fixed_pid.Settings(tuple(overrides), budget_steps, search_episodes, trials, seed, bool(budget_from))
    try:
        files = fixed_pid.run_search_gains(path_list, sampler_list, seeds, settings, out, workers, backend, address,
                                           save, typer.echo)
    except KeyboardInterrupt:
        typer.echo(f"interrupted; rerun the same command to continue ({out})", err=True)
        raise typer.Exit(code=130) from None
    best = fixed_pid.read_best(out)
    for path, b in best.items():
        typer.echo(f"{path}: best sampler {b['sampler']}, best search seed {b['seed']} ({out / b['folder']})")
    typer.echo(f"wrote {out / fixed_pid.SEARCHES_CSV}, {out / fixed_pid.BEST_FILE}"
               + "".join(f", {f}" for f in files if f.parent == out and f.name.startswith("seed="))
               + (f", {save}" if save is not None else ""))
