"""The ``lsacpid`` command line (Typer). Thin: parse arguments, compose configs, call the
library, turn expected errors into one-line messages with exit code 2."""

from __future__ import annotations

import typer

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="LSAC-PID line following: simulate, perceive, train, test, sweep and plot.",
)


@app.callback()
def main() -> None:
    """LSAC-PID line following: simulate, perceive, train, test, sweep and plot."""


# Commands are registered below, one function each, grouped by the module they call.
