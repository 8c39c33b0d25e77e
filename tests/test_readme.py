"""The README's command reference cannot go stale: every command has a section whose synopsis
names exactly the options the command has (``lsacpid COMMAND --help``), and the summary table
lists every command."""

import re
from pathlib import Path

import pytest
import typer

from lsacpid.cli import app

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
COMMANDS = typer.main.get_command(app).commands


def _options(name: str) -> list[set[str]]:
    """Each option of a command as the set of its long names (``{--force, --no-force}``), --help
    left out."""
    found = []
    for param in COMMANDS[name].params:
        if param.param_type_name == "option" and "--help" not in param.opts:
            found.append({o for o in (*param.opts, *param.secondary_opts) if o.startswith("--")})
    return found


def _synopsis(name: str) -> str:
    """The code block under the README's ``### `lsacpid NAME` `` heading."""
    found = re.search(rf"^### `lsacpid {re.escape(name)}`\n\n```\n(.*?)\n```", README, re.M | re.S)
    assert found, f"README has no '### `lsacpid {name}`' section with a synopsis"
    return found.group(1)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_the_synopsis_names_every_option_of_the_command_and_no_other(name):
    """An on/off pair counts as named by either of its names."""
    named = set(re.findall(r"--[a-z][a-z0-9-]*", _synopsis(name)))
    options = _options(name)
    missing = [sorted(names) for names in options if not names & named]
    unknown = named - set().union(*options)
    assert not missing and not unknown, f"{name}: missing {missing}, not options {sorted(unknown)}"


def test_the_summary_table_lists_every_command():
    table = README[README.index("| command | what it does |"):].split("\n\n")[0]
    listed = set(re.findall(r"^\| `([a-z0-9-]+)` \|", table, re.M))
    assert listed == set(COMMANDS)
