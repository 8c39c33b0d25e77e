"""``test``, ``cross-validate`` and ``real-tables``: trained controllers tested on paths."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from lsacpid.cli.common import (
    ADDRESS_OPTION,
    BACKEND_OPTION,
    TestOverrides,
    app,
    split_list,
    summary_line,
    tested_on,
    trial_progress,
    user_errors,
)
from lsacpid.errors import LsacpidError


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

    from lsacpid.experiments import testing

    bar, on_trial = trial_progress(f"test {run_dir}", episodes)
    with bar:
        summary, out, cached = testing.test_run(run_dir, path, episodes, seed, list(overrides or []), on_trial)
    typer.echo(summary_line(tested_on(summary["path"], summary), summary) + f" ({out}{', cached' if cached else ''})")


@app.command("cross-validate")
@user_errors
def cross_validate(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run folders (Model 1, 2, ...), then test overrides as for test.")],
    paths: Annotated[str, typer.Option(help="Comma-separated path names or YAML files.")] = "path1,path2,path3",
    episodes: Annotated[int, typer.Option(help="Trials per model and path.")] = 20,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the trials.")] = 0,
    out: Annotated[Path, typer.Option(help="Output stem: writes OUT.csv and OUT.md.")] = Path("runs/cross_validation"),
    workers: Annotated[int, typer.Option(min=1, help="Tests run in parallel (local processes, each its own).")] = 1,
    backend: Annotated[str, BACKEND_OPTION] = "local",
    address: Annotated[Optional[str], ADDRESS_OPTION] = None,
) -> None:
    """Test every model on every path: the success-rate matrix of the paper's Tables 2-3.

    RUN_DIR... may end with test overrides, as for test (robot=mecanum
    env.image_noise_std=8). Tests are cached per run as for test; the
    model x path matrix is written as CSV and as markdown."""
    from lsacpid.experiments import testing
    from lsacpid.experiments.testcache import check_test_overrides

    is_override = [not a.is_dir() and "=" in str(a) for a in run_dirs]  # sweep trial folders have '=' too
    overrides = check_test_overrides([str(a) for a, o in zip(run_dirs, is_override) if o])
    run_dirs = [a for a, o in zip(run_dirs, is_override) if not o]
    if not run_dirs:
        raise LsacpidError("no run folder given")
    path_list = split_list(paths, "--paths")
    bars = []

    def on_job(job: tuple[Path, str]):  # trial progress of the serial tests, one bar per job
        for bar in bars:
            bar.close()
        bar, on_trial = trial_progress(f"test {job[0]} on {Path(job[1]).stem}", episodes)
        bars[:] = [bar]
        return on_trial

    def on_result(label: str, path: str, summary: dict) -> None:
        typer.echo(f"{label}, " + summary_line(tested_on(path, summary), summary))

    try:
        csv_path, md_path = testing.cross_validate(run_dirs, path_list, episodes, seed, out, workers, overrides,
                                                   on_job, on_result, backend, address)
    finally:
        for bar in bars:
            bar.close()
    typer.echo(md_path.read_text() + f"\nwritten: {csv_path}, {md_path}")


@app.command("real-tables")
@user_errors
def real_tables(
    lsac: Annotated[Path, typer.Argument(help="The LSAC-PID Model 2 run folder (trained on path 2 with the P3-AT).")],
    sac: Annotated[Path, typer.Argument(help="The SAC-PID (lambda = 0) Model 2 run folder.")],
    baseline_gains: Annotated[Optional[Path], typer.Option(help="Gains file of `lsacpid baseline --save` (tuned on the P3-AT): its entry for the models' training path is the fixed-gain row.")] = None,
    trials: Annotated[int, typer.Option(min=1, help="Trials per controller and path (the paper: 10).")] = 10,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the trials.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Model tests run in parallel (local processes, each its own).")] = 1,
    out: Annotated[Path, typer.Option(help="Output stem: OUT.csv, OUT.md, OUT_traces.csv, OUT_tracking_error.{png,pdf}.")] = Path("runs/real_tables"),
    backend: Annotated[str, BACKEND_OPTION] = "local",
    address: Annotated[Optional[str], ADDRESS_OPTION] = None,
) -> None:
    """The paper's Tables 4 and 5 and its real-environment tracking-error figure, on the
    mecanum robot (robot=mecanum) and the grey paths real1-real4.

    Both Model 2 runs are tested like `test RUN --path realN robot=mecanum` (cached in the
    run folders: a rerun reads finished tests back), the fixed-gain baseline runs the given
    gains unchanged on the same trials, and one trial per model on real1 and real2 is
    recorded step by step for the figure."""
    from lsacpid.config import load_run_config
    from lsacpid.experiments import real_tables as rt
    from lsacpid.task.control import load_gains

    rt.output_files(out)  # an output of something else: refused before anything runs
    gains = None
    if baseline_gains is not None:
        cfg = load_run_config(lsac)
        gains = load_gains(baseline_gains, Path(cfg.path).stem, cfg.control)

    def report(controller: str, path: str, summary: dict) -> None:
        about = {"robot": "mecanum", "overrides": " ".join(rt.OVERRIDES), **summary}
        typer.echo(f"{controller}, " + summary_line(tested_on(path, about), summary))

    rows, trace_rows = rt.real_tables(lsac, sac, gains, trials, seed, workers, report, backend, address)
    files = rt.write_outputs(out, rows, trace_rows)
    typer.echo(files[1].read_text() + "\nwritten: " + ", ".join(map(str, files)))
