"""The ``lsacpid`` command line (Typer). Thin: parse arguments, compose configs, call the
library, turn expected errors into one-line messages with exit code 2."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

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
