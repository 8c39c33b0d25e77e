"""The ``lsacpid`` command line (Typer). Thin: parse arguments, compose configs, call the
library, turn expected errors into one-line messages with exit code 2."""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Optional, TypeVar

import typer

from lsacpid.errors import LsacpidError

F = TypeVar("F", bound=Callable)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="LSAC-PID line following: simulate, perceive, train, test, sweep and plot.",
)


@app.callback()
def main() -> None:
    """LSAC-PID line following: simulate, perceive, train, test, sweep and plot."""


def user_errors(fn: F) -> F:
    """Turn an ``LsacpidError`` (and a missing file) into one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (LsacpidError, FileNotFoundError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(code=2) from None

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
    config_dir: Annotated[Optional[str], typer.Option(help="Extra config folder searched before the packaged one.")] = None,
    backend: Annotated[str, typer.Option(help="local (process pool) or ray.")] = "local",
    address: Annotated[Optional[str], typer.Option(help="Ray address (auto, host:port, ray://...); local or none starts one.")] = None,
) -> None:
    """Train configs x seeds (one run folder per trial), skip finished trials on a rerun, and
    write trials.csv and aggregate.csv (mean and 95 % CI per swept value)."""
    from rich.console import Console

    from lsacpid.sweep import AGGREGATE_CSV, SweepProgress, default_sweep_name, run_sweep

    overrides = list(overrides or [])
    sweep_dir = root / (name or default_sweep_name(overrides, seeds))
    console = Console()
    with SweepProgress(console) as progress:
        report = run_sweep(
            overrides, seeds, sweep_dir, workers=workers, config_dir=config_dir, backend=backend,
            address=address, on_start=progress.on_start, on_result=progress.on_result,
        )
    done = len(report.results) - len(report.failed)
    console.print(
        f"{sweep_dir}: {done}/{len(report.results)} trials done ({len(report.skipped)} skipped, "
        f"{len(report.failed)} failed); aggregate: {sweep_dir / AGGREGATE_CSV}",
        highlight=False, markup=False,
    )
    if report.failed:
        raise typer.Exit(code=1)


@app.command()
@user_errors
def plot(
    paths: Annotated[list[Path], typer.Argument(help="Run folders (metrics.csv) and/or sweep folders (sweep.yaml).")],
    out: Annotated[Optional[Path], typer.Option(help="Output folder (default: RUN_DIR/plots, SWEEP/plots, or plots/ for a comparison).")] = None,
    smooth: Annotated[Optional[int], typer.Option(help="Moving-average window in episodes (default: 1/20 of the run).")] = None,
) -> None:
    """Reward, tracking-error and success-rate figures (PNG and PDF); an LSAC-vs-SAC comparison
    for several runs; the λ-sensitivity figures for a sweep folder."""
    from lsacpid.plots import plot_paths

    for path in plot_paths(paths, out, smooth):
        typer.echo(str(path))
