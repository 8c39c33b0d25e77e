"""The ``lsacpid`` command line (Typer). Thin: parse arguments, compose configs, call the
library, turn expected errors into one-line messages with exit code 2."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Optional, TypeVar

import typer

try:  # Typer 0.2x ships its own copy of Click; earlier releases use Click itself
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover
    from click import exceptions as click_errors

from lsacpid.errors import LsacpidError

F = TypeVar("F", bound=Callable)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="LSAC-PID line following: simulate, perceive, train, test, sweep and plot.",
)


#: Set by ``lsacpid -v``: error lines are followed by their detail (e.g. torch's message).
_OPTIONS = {"verbose": False}


@app.callback()
def main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="After an error line, print its detail (e.g. torch's message).")] = False,
) -> None:
    """LSAC-PID line following: simulate, perceive, train, test, sweep and plot."""
    _OPTIONS["verbose"] = verbose


def run() -> None:
    """Console-script entry: ``app()``, with Click's usage errors (an unknown option, a
    non-integer ``--episodes``) printed as one ``error:`` line too, exit code 2."""
    _open_closed_std_descriptors()
    try:
        code = app(standalone_mode=False)
    except click_errors.NoArgsIsHelpError as exc:
        typer.echo(exc.format_message(), err=True)  # the help text, as `lsacpid` alone prints
        sys.exit(exc.exit_code)
    except click_errors.ClickException as exc:
        typer.echo(f"error: {exc.format_message()}", err=True)
        sys.exit(exc.exit_code)
    except typer.Abort:  # end of input at a prompt (Ctrl-C is Typer's exit code 130)
        typer.echo("aborted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


def _open_closed_std_descriptors() -> None:
    """Point a closed stdin/stdout/stderr (``lsacpid ... >&-``) at /dev/null: otherwise the next
    file opened would take its descriptor and receive what C libraries print there."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            os.open(os.devnull, os.O_RDWR)  # the lowest free descriptor: this one


#: The ``--force`` option of the commands whose output files are checked by ``_check_out_file``.
ForceOption = Annotated[bool, typer.Option(help="Replace an existing --out file.")]


def _check_out_file(out: Path, force: bool, option: str = "--out", suffix: str | None = ".png") -> None:
    """An output file given as ``option`` must be a file name (``suffix``, if any) in an existing
    folder, and an existing file is replaced only with ``--force``: checked before any work, so
    that a long command does not fail at its end."""
    if not out.parent.is_dir():
        raise LsacpidError(f"{option}: folder does not exist: {out.parent}")
    if suffix is not None and out.suffix.lower() != suffix:
        raise LsacpidError(f"{option}: expected a {suffix} file name, got {out.name}")
    if out.exists() and not force:
        raise LsacpidError(f"{option}: {out} exists; pass --force to replace it")
    if out.is_dir():
        raise LsacpidError(f"{option}: {out} is a folder; give a file name")


def user_errors(fn: F) -> F:
    """Turn an ``LsacpidError``, and a file or folder that cannot be read or written (missing,
    a folder where a file is expected, no permission, disk full), into one line on stderr and
    exit code 2, or 1 for a fault of the machine rather than of the input (``fileio.WRITE_FAULTS``:
    disk full, no permission, read-only). A closed stdout (``| head``) is left to Typer, which
    exits quietly."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        detail, code = None, 2
        try:
            return fn(*args, **kwargs)
        except LsacpidError as exc:
            message, detail = str(exc), exc.detail
        except OSError as exc:
            if isinstance(exc, BrokenPipeError):
                raise
            from lsacpid.fileio import WRITE_FAULTS

            message = f"{exc.filename}: {exc.strerror}" if exc.filename and exc.strerror else str(exc)
            code = 1 if exc.errno in WRITE_FAULTS else 2
        typer.echo(f"error: {message}", err=True)
        if detail and _OPTIONS["verbose"]:
            typer.echo(f"detail: {detail}", err=True)
        raise typer.Exit(code=code)

    return wrapper  # type: ignore[return-value]


# Commands are registered below, one function each, grouped by the module they call;
# decorate each with @app.command() then @user_errors.


# ---- sweep-lambda and plot (lsacpid.sweep, lsacpid.plots)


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
) -> None:
    """Train configs x seeds; aggregate convergence, success rate and steps per lap.

    One run folder per trial; a rerun skips finished trials; writes
    trials.csv and aggregate.csv (mean and 95 % CI per swept value)."""
    from lsacpid.progress import SweepProgress
    from lsacpid.rundir import AGGREGATE_CSV
    from lsacpid.sweep import run_sweep
    from lsacpid.sweep_trials import default_sweep_name

    overrides = list(overrides or [])
    if name is not None and (name in (".", "..") or "/" in name):
        raise LsacpidError(f"--name must be a folder name, got {name!r}")  # no sweep outside --root
    sweep_dir = root / (name or default_sweep_name(overrides, seeds))
    try:
        with SweepProgress() as progress:
            report = run_sweep(
                overrides, seeds, sweep_dir, workers=workers, config_dir=config_dir, backend=backend,
                address=address, retries=retries, on_start=progress.on_start, on_result=progress.on_result,
                on_retry=progress.on_retry,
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
def plot(
    paths: Annotated[list[Path], typer.Argument(help="Run folders (metrics.csv) and/or sweep folders (sweep.yaml).")],
    out: Annotated[Optional[Path], typer.Option(help="Output folder (default: RUN_DIR/plots, SWEEP/plots, or plots/ for a comparison).")] = None,
    smooth: Annotated[Optional[int], typer.Option(help="Moving-average window in episodes (default: 1/20 of the run).")] = None,
) -> None:
    """Plot training curves, an LSAC-vs-SAC comparison, or a sweep's λ-sensitivity.

    Reward, tracking-error and success-rate figures (PNG and PDF) per run;
    a comparison figure for several runs; the λ-sensitivity figures for a
    sweep folder."""
    from lsacpid.plots import plot_paths

    for path in plot_paths(paths, out, smooth, warn=lambda text: typer.echo(f"warning: {text}", err=True)):
        typer.echo(str(path))


@app.command("plot-gains")
@user_errors
def plot_gains(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run folders (train or train-sb3): LSAC, SAC, ...")],
    out: Annotated[Path, typer.Option(help="The figure to write (.png); the step-by-step traces go beside it (.csv).")],
    path: Annotated[Optional[str], typer.Option(help="Path of the test lap (default: the first run's training path).")] = None,
    baseline_gains: Annotated[Optional[Path], typer.Option(help="Gains file of `lsacpid baseline --save` (e.g. docs/baseline_plant/search_gains.yaml): its entry for the path adds the fixed PID.")] = None,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the test trials; the lap is the first trial.")] = 0,
    force: ForceOption = False,
) -> None:
    """What the agent does with the gains: the six gains along one deterministic test lap
    per model (against arc length, with the path curvature and e_m beneath) and the
    trajectories on the map, for each run and the fixed PID; prints each gain's Spearman ρ
    with |curvature| along the lap."""
    from lsacpid.fileio import write_csv
    from lsacpid.gain_laps import TRACE_COLUMNS, curvature_correlation, format_rho, gain_laps, trace_rows
    from lsacpid.plots import plot_gain_laps

    traces = out.with_suffix(".csv")
    _check_out_file(out, force)
    _check_out_file(traces, force, "--out", suffix=None)
    track, laps = gain_laps(run_dirs, path, baseline_gains, seed)
    for lap in laps:
        r = lap.result
        rhos = ", ".join(f"{name} {format_rho(rho)}" for name, rho in curvature_correlation(lap).items())
        typer.echo(f"{lap.label}: {'lap done' if r['success'] else r['fail_reason']} in {r['steps']} steps, "
                   f"mean |e_m| {r['mean_abs_em']:.3f}; Spearman ρ(gain, |curvature|): {rhos}")
    plot_gain_laps(track, laps, out)
    write_csv(traces, TRACE_COLUMNS, trace_rows(laps))
    typer.echo(f"wrote {out}, {traces}")


@app.command()
@user_errors
def report(
    inputs: Annotated[list[Path], typer.Argument(help="Sweep folders, run folders, folders of run folders, table CSVs "
                                                      "(cross-validate, real-tables, baseline --csv) and PNG figures.")],
    out: Annotated[Path, typer.Option(help="The markdown document; its figures go to OUT_figures/ beside it.")] = Path("RESULTS.md"),
    force: Annotated[bool, typer.Option(help="Replace an existing --out (and its figures folder).")] = False,
) -> None:
    """Write one results document from run and sweep folders and table CSVs: every table with
    the paper's number beside ours, the statistics over seeds (rliable), every figure, the
    compute used and the git commit."""
    from lsacpid.report import write_report

    for path in write_report(inputs, out, force):
        typer.echo(str(path))


# ---- train, test, cross-validate (lsacpid.config, lsacpid.runner)

ConfigDirOption = Annotated[Optional[Path], typer.Option(help="Extra config folder searched after the shipped configs/.")]
ResumeOption = Annotated[Optional[Path], typer.Option(
    help="Continue this run folder from its latest checkpoint (overrides: only run.episodes / run.env_steps).")]
ProgressOption = Annotated[bool, typer.Option(help="Progress bar on stderr.")]


@app.command()
@user_errors
def train(
    overrides: Annotated[
        Optional[list[str]],
        typer.Argument(help="Hydra overrides: key=value, group=option (path=path2 algo=sac seed=3 run.name=m2)."),
    ] = None,
    config_dir: ConfigDirOption = None,
    resume: ResumeOption = None,
    progress: ProgressOption = True,
) -> None:
    """Train an LSAC-PID agent (Algorithm 1) into runs/<run.name>/.

    Writes config.yaml, metrics.csv, eval.csv, checkpoints/latest.pt and best.pt.
    SIGTERM or Ctrl-C stops at the end of the episode with a checkpoint (exit
    128 + signal); a file that cannot be written is one line, exit 1."""
    _train_command("train", list(overrides or []), config_dir, resume, progress)


@app.command("train-sb3")
@user_errors
def train_sb3(
    overrides: Annotated[
        Optional[list[str]],
        typer.Argument(help="Hydra overrides, as for train (path=path2 algo=sac seed=3 run.episodes=200)."),
    ] = None,
    config_dir: ConfigDirOption = None,
    resume: ResumeOption = None,
    progress: ProgressOption = True,
) -> None:
    """Train Stable-Baselines3's SAC on lsacpid/LineFollow-v0 with the run config's width,
    batch, lr, gamma, tau, buffer, warm-up, temperature, reward scale, budget and seeds.

    An independent implementation beside `train` (SB3's V-less SAC; docs/agent.md).
    Default folder runs/<path>_sb3_<algo>_s<seed>/: config.yaml, metrics.csv,
    eval.csv, sb3_model.zip, checkpoints/sb3_latest.pt and sb3_best.zip; `test`,
    `cross-validate` and `plot` read it as any run. Resume, stop and faults as train."""
    _train_command("train-sb3", list(overrides or []), config_dir, resume, progress)


def _train_command(command: str, overrides: list[str], config_dir: Path | None, resume: Path | None, progress: bool) -> None:
    """``train`` and ``train-sb3``: compose (or read back) the config, train, print the summary line."""
    from lsacpid import runner
    from lsacpid.config import compose, load_run_config

    sb3 = command == "train-sb3"
    if resume is not None:
        if config_dir is not None:
            raise LsacpidError("--config-dir cannot be combined with --resume (the run folder holds its config)")
        budget = [f"run.{k}" for k in runner.RESUMABLE_KEYS]
        for key in (o.split("=", 1)[0].lstrip("+~") for o in overrides):  # checked before any merge
            if key not in budget:
                raise LsacpidError(f"cannot change {key} when resuming {resume} (only {', '.join(budget)})")
        cfg = load_run_config(resume, overrides)
        run_dir = resume
    else:
        if sb3 and not any(o.split("=", 1)[0].lstrip("+~") == "run.name" for o in overrides):
            probe = compose(overrides, None if config_dir is None else str(config_dir))
            overrides = [*overrides, f"run.name={Path(probe.path).stem}_sb3_{probe.algo.name}_s{probe.seed}"]
        cfg = compose(overrides, None if config_dir is None else str(config_dir))
        run_dir = Path(cfg.run.out_dir) / cfg.run.name
    if sb3:
        from lsacpid.sb3_sac import train_sb3 as trainer
    else:
        trainer = runner.train
    try:
        s = trainer(cfg, run_dir, resume=resume is not None, progress=progress)
    except runner.TrainingStopped as stop:  # SIGTERM / SIGINT: a checkpoint was written
        typer.echo(str(stop), err=True)
        raise typer.Exit(code=128 + stop.signum) from None
    except runner.TrainingWriteError as exc:  # not bad input: the disk or its permissions
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from None
    conv = s["convergence_episode"]
    if s["updates"] == 0:  # the rolling success of an untrained policy "converges" at once
        learned = (f"; the policy never trained (all {s['env_steps']} steps were warm-up: "
                   f"algo.warmup_steps={cfg.algo.warmup_steps})")
    else:
        learned = f", stable from episode {conv}" if conv else ""
    resumed = s["resumed_from"]
    files = "metrics.csv, eval.csv, sb3_model.zip, checkpoints/" if sb3 else "metrics.csv, eval.csv, checkpoints/"
    typer.echo(
        f"{run_dir}: {s['episodes']} episodes, {s['env_steps']} steps in {s['wall_s'] / 60:.1f} min"
        + (f" (resumed from episode {resumed['episode']})" if resumed else "")
        + f"; rolling success rate {s['success_rate']:.0%}{learned}"
        + f"; results in {run_dir}/ ({files})"
    )


@app.command("config")
@user_errors
def show_config(
    overrides: Annotated[Optional[list[str]], typer.Argument(help="Hydra overrides, as for train.")] = None,
    config_dir: Annotated[Optional[Path], typer.Option(help="Extra config folder searched after the shipped configs/.")] = None,
) -> None:
    """Print the resolved, validated config that `train` with these overrides would use."""
    from lsacpid.config import compose, to_yaml

    typer.echo(to_yaml(compose(list(overrides or []), None if config_dir is None else str(config_dir))), nl=False)


def _summary_line(name: str, s: dict) -> str:
    steps = "-" if s["mean_steps"] != s["mean_steps"] else f"{s['mean_steps']:.0f}"
    return (f"{name}: {s['successes']}/{s['trials']} success, mean |e_m| {s['mean_abs_em']:.3f}, "
            f"mean steps {steps}")


def _trial_progress(label: str, episodes: int):
    """A ``Progress`` over a test's trials and the ``on_trial`` callback that feeds it."""
    from lsacpid.progress import Progress

    bar, ok = Progress(label, episodes, "trial"), []

    def on_trial(i: int, row: dict) -> None:
        ok.append(row["success"])
        bar.update(i, f"{sum(ok)} succeeded")

    return bar, on_trial


def _tested_on(path: str, s: dict) -> str:
    """"path3 on mecanum [robot=mecanum env.v_noise_std=0.05]": the path, robot and overrides of a test."""
    return f"{Path(path).stem} on {s['robot']}" + (f" [{s['overrides']}]" if s["overrides"] else "")


TestOverrides = Annotated[
    Optional[list[str]],
    typer.Argument(help="Test under another robot, floor or sensor noise: robot=NAME, robot.*, sim=NAME, sim.*, env.* "
                        "(e.g. robot=mecanum env.image_noise_std=0.05); algo.*, control.* and the rest are the trained model's."),
]


@app.command()
@user_errors
def test(
    run_dir: Annotated[Path, typer.Argument(help="A run folder written by `lsacpid train`.")],
    overrides: TestOverrides = None,
    path: Annotated[Optional[str], typer.Option(help="Path name (configs/paths/) or YAML file; default: the training path.")] = None,
    episodes: Annotated[int, typer.Option(help="Seeded trials of the deterministic policy.")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the trials' start perturbations and noise.")] = 0,
) -> None:
    """Test a trained policy on a path: N seeded trials and a summary line.

    Per-trial CSV RUN_DIR/test_<path>.csv for the default test (20 trials,
    seed 0, no overrides), test_<path>__<overrides>__seed=S__trials=N.csv
    otherwise; the same test again is read back. Existing CSVs are never
    changed. The summary gives successes, mean |e_m| and the mean steps of
    the successful laps."""
    from lsacpid import runner

    bar, on_trial = _trial_progress(f"test {run_dir}", episodes)
    with bar:
        summary, out, cached = runner.test_run(run_dir, path, episodes, seed, list(overrides or []), on_trial)
    typer.echo(_summary_line(_tested_on(summary["path"], summary), summary) + f" ({out}{', cached' if cached else ''})")


def _cross_validation_files(out: Path) -> tuple[Path, Path]:
    """``OUT.csv`` and ``OUT.md``: ``--out`` must name a file, and an existing one is replaced
    only if cross-validate wrote it (``--out runs/model1/metrics`` replaces no run's file)."""
    from lsacpid.rundir import XV_COLUMNS

    if out.name in ("", ".", ".."):
        raise LsacpidError(f"--out: expected a file stem such as runs/cross_validation, got '{out}'")
    files = out.with_suffix(".csv"), out.with_suffix(".md")
    for f, head in zip(files, (",".join(XV_COLUMNS[:8]), "| Model |")):
        if f.exists():
            with open(f, errors="replace") as fh:
                if not fh.readline().startswith(head):
                    raise LsacpidError(f"--out: {f} exists and is not a cross-validation table; choose another --out")
    return files


@app.command("cross-validate")
@user_errors
def cross_validate(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run folders (Model 1, 2, ...), then test overrides as for test.")],
    paths: Annotated[str, typer.Option(help="Comma-separated path names or YAML files.")] = "path1,path2,path3",
    episodes: Annotated[int, typer.Option(help="Trials per model and path.")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the trials.")] = 0,
    out: Annotated[Path, typer.Option(help="Output stem: writes OUT.csv and OUT.md.")] = Path("runs/cross_validation"),
    workers: Annotated[int, typer.Option(min=1, help="Tests run in parallel (local processes).")] = 1,
) -> None:
    """Test every model on every path: the success-rate matrix of the paper's Tables 2-3.

    RUN_DIR... may end with test overrides, as for test (robot=mecanum
    env.image_noise_std=0.05). Tests are cached per run as for test; the
    model x path matrix is written as CSV and as markdown."""
    from lsacpid import rundir, runner
    from lsacpid.testcache import check_test_overrides
    from lsacpid.track import load_path

    is_override = [not a.is_dir() and "=" in str(a) for a in run_dirs]  # sweep trial folders have '=' too
    overrides = check_test_overrides([str(a) for a, o in zip(run_dirs, is_override) if o])
    run_dirs = [a for a, o in zip(run_dirs, is_override) if not o]
    if not run_dirs:
        raise LsacpidError("no run folder given")

    path_list = [p.strip() for p in paths.split(",") if p.strip()]
    if not path_list:
        raise LsacpidError("--paths is empty")
    for p in path_list:  # every path, run folder and output is checked before anything is tested
        load_path(p)
    labels = runner.model_labels(run_dirs)
    csv_path, md_path = _cross_validation_files(out)
    jobs = [(run_dir, p) for run_dir in run_dirs for p in path_list]
    bars = []

    def on_job(k: int):  # trial progress of the serial tests, one bar per job
        for bar in bars:
            bar.close()
        bar, on_trial = _trial_progress(f"test {jobs[k][0]} on {Path(jobs[k][1]).stem}", episodes)
        bars[:] = [bar]
        return on_trial

    summaries = runner.test_runs(jobs, episodes, seed, workers, overrides, on_job)
    results, rows = [], []
    for label, run_dir in zip(labels, run_dirs):
        row = []
        for p in path_list:
            summary = next(summaries)
            typer.echo(f"{label}, " + _summary_line(_tested_on(p, summary), summary))
            row.append(summary)
            rows.append({"model": label, "run_dir": str(run_dir), "path": Path(p).stem, **summary})
        results.append(row)
    for bar in bars:
        bar.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    runner.write_csv(csv_path, rundir.XV_COLUMNS, rows)
    robots = sorted({r["robot"] for r in rows})
    note = f"\nTested on robot {', '.join(robots)}" + (f" under {' '.join(overrides)}" if overrides else "") + ".\n"
    md_path.write_text(runner.cross_validation_tables(labels, path_list, results) + note)
    typer.echo(md_path.read_text() + f"\nwritten: {csv_path}, {md_path}")


@app.command("real-tables")
@user_errors
def real_tables(
    lsac: Annotated[Path, typer.Argument(help="The LSAC-PID Model 2 run folder (trained on path 2 with the P3-AT).")],
    sac: Annotated[Path, typer.Argument(help="The SAC-PID (lambda = 0) Model 2 run folder.")],
    baseline_gains: Annotated[Optional[Path], typer.Option(help="Gains file of `lsacpid baseline --save` (tuned on the P3-AT): its entry for the models' training path is the fixed-gain row.")] = None,
    trials: Annotated[int, typer.Option(min=1, help="Trials per controller and path (the paper: 10).")] = 10,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the trials.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Model tests run in parallel (local processes).")] = 1,
    out: Annotated[Path, typer.Option(help="Output stem: OUT.csv, OUT.md, OUT_traces.csv, OUT_tracking_error.{png,pdf}.")] = Path("runs/real_tables"),
) -> None:
    """The paper's Tables 4 and 5 and its real-environment tracking-error figure, on the
    mecanum robot (robot=mecanum) and the grey paths real1-real4.

    Both Model 2 runs are tested like `test RUN --path realN robot=mecanum` (cached in the
    run folders: a rerun reads finished tests back), the fixed-gain baseline runs the given
    gains unchanged on the same trials, and one trial per model on real1 and real2 is
    recorded step by step for the figure."""
    from lsacpid import real_tables as rt
    from lsacpid.baseline import load_gains
    from lsacpid.config import load_run_config

    rt.output_files(out)  # an output of something else: refused before anything runs
    gains = None
    if baseline_gains is not None:
        cfg = load_run_config(lsac)
        gains = load_gains(baseline_gains, Path(cfg.path).stem, cfg.control)

    def report(controller: str, path: str, summary: dict) -> None:
        about = {"robot": "mecanum", "overrides": " ".join(rt.OVERRIDES), **summary}
        typer.echo(f"{controller}, " + _summary_line(_tested_on(path, about), summary))

    rows, trace_rows = rt.real_tables(lsac, sac, gains, trials, seed, workers, report)
    files = rt.write_outputs(out, rows, trace_rows)
    typer.echo(files[1].read_text() + "\nwritten: " + ", ".join(map(str, files)))


# ---- baseline (lsacpid.baseline)


@app.command()
@user_errors
def baseline(
    paths: Annotated[str, typer.Argument(help="Path name(s) under configs/paths/ or YAML file(s), comma-separated.")],
    overrides: Annotated[Optional[list[str]], typer.Argument(help="Config overrides (control.omega_max=2 env.max_steps=3000).")] = None,
    gains: Annotated[Optional[str], typer.Option(help="Six comma-separated gains k_mp,k_mi,k_md,k_cp,k_ci,k_cd in physical units (default 1,0.1,0,0,0,0); the search starts from them.")] = None,
    action_space: Annotated[bool, typer.Option("--action-space", help="--gains are actions in [-1, 1] (mapped onto the gain ranges).")] = False,
    load: Annotated[Optional[Path], typer.Option(help="Gains file written by --save: each path's stored gains.")] = None,
    search: Annotated[int, typer.Option(help="Search this many candidate gain sets first (0: no search).")] = 0,
    search_episodes: Annotated[int, typer.Option(help="Search trials per candidate (stops at its first failure).")] = 3,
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

    from lsacpid import baseline as bl
    from lsacpid.config import compose, env_config
    from lsacpid.env import LineFollowEnv

    path_list = [p.strip() for p in paths.split(",") if p.strip()]
    if not path_list:
        raise LsacpidError("PATHS is empty")
    if policy not in bl.POLICIES:
        raise LsacpidError(f"--policy must be one of {', '.join(bl.POLICIES)}, got {policy!r}")
    if policy != "constant" and (search or save is not None):
        raise LsacpidError(f"--policy {policy} takes no --search or --save")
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
        _check_out_file(f, force, option, suffix=None)
    results, entries = [], {}
    for p in path_list:
        cfg = compose([f"path={p}", *(overrides or [])])
        name = Path(cfg.path).stem
        if load is not None:
            start = bl.load_gains(load, name, cfg.control)
        elif gains is not None:
            start = bl.parse_gains(gains, cfg.control, action_space)
        else:
            start = bl.DEFAULT_GAINS

        def progress(c, best, name=name):
            typer.echo(f"  {name} candidate {c.index + 1}/{search}: {c.successes}/{c.tried} ok, progress "
                       f"{c.progress:.2f}, |e_m| {c.mean_abs_em:.3f} (best: #{best.index + 1})", err=True)

        env = LineFollowEnv(env_config(cfg))
        try:
            if policy == "constant":
                r = bl.run_baseline(env, name, start, episodes, seed, search, search_episodes, progress)
            else:
                r = bl.run_policy(env, name, bl.make_policy(policy, cfg.control, seed, start), episodes, seed, policy)
        finally:
            env.close()
        results.append(r)
        if policy == "constant":
            entries[name] = bl.gains_entry(r, {"candidates": search, "episodes": search_episodes, "seed": seed})
        typer.echo(_summary_line(name, r.summary) + ("; gains " + " ".join(
            f"{n}={v:.3g}" for n, v in zip(bl.GAIN_NAMES, r.gains)) if policy == "constant" else f"; policy {policy}"))
    if save is not None:
        save.write_text(bl.gains_file_text(entries))
        typer.echo(f"wrote {save}")
    if report is not None:
        report.write_text(bl.report_markdown(results, shlex.join(["lsacpid", *sys.argv[1:]])))
        typer.echo(f"wrote {report}")
    if csv is not None:
        from lsacpid.fileio import write_csv

        write_csv(csv, bl.CSV_COLUMNS, bl.summary_rows(results))
        typer.echo(f"wrote {csv}")


# ---- show-path (lsacpid.track, lsacpid.sim)


@app.command("show-path")
@user_errors
def show_path(
    path: Annotated[str, typer.Argument(help="A path name under configs/paths/ (path1-path3, real1-real4) or a YAML file.")],
    out: Annotated[Optional[Path], typer.Option(help="PNG to write: the top-down map and the camera frame at --at.")] = None,
    overrides: Annotated[
        Optional[list[str]],
        typer.Argument(help="Config overrides for the sim and robot (robot.camera.pitch_deg=60 sim.background_gray=128)."),
    ] = None,
    frame: Annotated[Optional[Path], typer.Option(help="PNG to write: the raw camera frame at --at, the input `lsacpid perceive` takes.")] = None,
    at: Annotated[float, typer.Option(help="Arc length s [m] along the path of the robot pose (on the centre-line, heading along it).")] = 0.0,
    force: ForceOption = False,
) -> None:
    """Draw a path (forks and interference marked) beside the camera frame at a pose on it;
    --frame writes that raw frame (the robot's camera image) for `lsacpid perceive`."""
    import cv2

    from lsacpid.config import compose
    from lsacpid.sim import Simulation
    from lsacpid.sim.preview import path_preview
    from lsacpid.track import load_path

    if out is None and frame is None:
        raise LsacpidError("give --out FILE.png (map and frame) and/or --frame FRAME.png (the raw camera frame)")
    for option, f in (("--out", out), ("--frame", frame)):
        if f is not None:
            _check_out_file(f, force, option)
    if out is not None and frame is not None and out.resolve() == frame.resolve():
        raise LsacpidError("--out and --frame name the same file")
    track = load_path(path)
    if not 0 <= at <= track.length:
        raise LsacpidError(f"--at {at:g} is outside the path (0 to {track.length:.2f} m)")
    cfg = compose(list(overrides or []))
    pose = track.point_at(at) if at else track.start_pose
    with Simulation(track, cfg.sim, cfg.robot) as sim:
        if out is not None:
            path_preview(sim, pose, at).savefig(out, dpi=110)
        if frame is not None:
            sim.reset(pose)
            ok, png = cv2.imencode(".png", sim.camera_image())
            if not ok:
                raise LsacpidError(f"--frame: could not encode {frame}")
            frame.write_bytes(png.tobytes())
    cam = cfg.robot.camera
    typer.echo(f"{track.name}: {track.length:.2f} m, {len(track.forks)} forks, "
               f"{len(track.interference)} interference items; wrote "
               + ", ".join(f"{f} ({what})" for f, what in ((out, "map and frame"),
                                                           (frame, f"{cam.width}x{cam.height} camera frame at s={at:g} m"))
                           if f is not None))


# ---- perceive (lsacpid.perception)


def _camera_from_yaml(path: Path):
    """A ``CameraConfig`` from a YAML file of its fields, flat or under a ``camera:`` key (so a
    robot option's file, configs/robot/NAME.yaml, works too); unstated fields keep the defaults."""
    import dataclasses

    import yaml

    from lsacpid.errors import ConfigError
    from lsacpid.fileio import read_text
    from lsacpid.sim.camera import CameraConfig

    try:
        data = yaml.safe_load(read_text(path))
    except OSError as exc:
        raise LsacpidError(f"--camera: cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--camera: {path}: malformed YAML ({str(exc).splitlines()[0]})") from None
    data = {} if data is None else data
    if isinstance(data, dict) and "camera" in data:
        data = data["camera"]
    if not isinstance(data, dict):
        raise ConfigError(f"--camera: {path}: expected a mapping of camera fields")
    types = {f.name: f.type for f in dataclasses.fields(CameraConfig)}
    values = {}
    for key, value in data.items():
        if key not in types:
            raise ConfigError(f"--camera: {path}: unknown key '{key}' (expected: {', '.join(types)})")
        cast = int if types[key] in (int, "int") else float
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (cast is int and value != int(value)):
            raise ConfigError(f"--camera: {path}: {key} must be a number ({cast.__name__}), got {value!r}")
        values[key] = cast(value)
    return CameraConfig(**values)  # checked on construction


@app.command()
@user_errors
def perceive(
    image: Annotated[Path, typer.Argument(help="A camera frame (PNG or any image OpenCV reads; read as grayscale).")],
    camera: Annotated[
        Optional[Path],
        typer.Option(help="YAML of CameraConfig fields (flat or under 'camera:'); default: the default camera."),
    ] = None,
    out: Annotated[
        Optional[Path], typer.Option(help="PNG to write: the frame upscaled, grown region, seed and five points drawn.")
    ] = None,
    force: ForceOption = False,
) -> None:
    """Find the line in one camera frame; print the five points, e_m and c_path as JSON."""
    import json

    import cv2

    from lsacpid.perception import PerceptionConfig, draw_perception
    from lsacpid.perception import perceive as run_perception
    from lsacpid.sim.camera import CameraConfig, ground_from_pixel

    if not image.is_file():
        raise LsacpidError(f"image not found: {image}")
    gray = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise LsacpidError(f"cannot read image: {image}")
    if out is not None:
        _check_out_file(out, force)
    cam = _camera_from_yaml(camera) if camera is not None else CameraConfig()
    h, w = gray.shape
    if (cam.width, cam.height) != (w, h):  # another picture (a figure, a photo): its pixels are no camera's rays
        raise LsacpidError(
            f"{image} is {w}x{h} but the camera ({camera or 'default'}) is {cam.width}x{cam.height}: give a frame "
            f"of the camera's size (lsacpid show-path P --frame FRAME.png) or a --camera with width {w} and height {h}")
    p = run_perception(gray, PerceptionConfig(), ground_from_pixel(cam))
    result = {
        "image": str(image),
        "size": [w, h],
        "found": p.found,
        "reason": p.reason,
        "e_m": round(p.e_m, 6),
        "c_path": round(p.c_path, 6),
        "points": [[round(float(x), 6), round(float(y), 6)] for x, y in p.points],
        "points_px": [[round(float(u), 3), round(float(v), 3)] for u, v in p.points_px],
        "seed_px": [round(float(c), 3) for c in p.seed],
        "grown_rows": len(p.seed_points),
        "threshold": p.threshold,
    }
    typer.echo(json.dumps(result))
    if out is not None:  # written by Python: a failed cv2.imwrite also prints its own WARN line
        ok, png = cv2.imencode(".png", draw_perception(gray, p, max(1, 640 // w)))
        if not ok:
            raise LsacpidError(f"--out: could not encode {out}")
        out.write_bytes(png.tobytes())
