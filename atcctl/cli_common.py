"""What the command-line modules (atcctl.cli, atcctl.cli_sweep) share: exit codes, consoles and
the message for a controller the file does not have."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from atcctl.diagnostics import did_you_mean
from atcctl.model.resolve import DERIVABLE
from atcctl.model.scenario import Scenario

EXIT_OK = 0
EXIT_ERRORS = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # as a shell reports a command ended by SIGINT


def consoles(width: int = 132) -> tuple[Console, Console]:
    """stdout and stderr; in files and pipes stdout is ``width`` wide, so tables stay readable."""
    out = Console(highlight=False)
    if not out.is_terminal:
        out = Console(highlight=False, width=width)
    return out, Console(stderr=True, highlight=False, soft_wrap=True)


def no_such_controller(scenario: Scenario, name: str) -> str:
    known = [c.name for c in scenario.controllers]
    lone = len(scenario.bilevel_controllers()) == 1
    guess = did_you_mean(name, known + (list(DERIVABLE) if lone else []))
    return (
        f"the file has no controller '{name}'"
        + (f"; did you mean '{guess}'?" if guess else "")
        + f" (defined: {', '.join(known)}"
        + (f"; derivable: {', '.join(DERIVABLE)}" if lone else "")
        + ")"
    )


def fail(err: Console, message: str, code: int = EXIT_USAGE) -> typer.Exit:
    """Say what went wrong; the exit to raise with its status: ``raise fail(err, "…")``."""
    err.print(f"[bold red]error[/bold red]: {message}")
    return typer.Exit(code)


def ensure_directory(path: Path, what: str, err: Console) -> None:
    """Make sure ``path`` is (or can be) a directory before anything runs."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise fail(err, f"{what} '{path}' cannot be a directory: {e.strerror or e}") from None


def check_file_target(path: Path, err: Console, named: str, example: str, directory: str) -> None:
    """Make sure a file the command will write (``named`` in messages) is not a directory and
    that its directory can be, before the work that writes it starts."""
    if path.is_dir():
        raise fail(err, f"{named} is a directory; give a file name, e.g. {example}")
    ensure_directory(path.parent, directory, err)


def check_picture(path: Path, err: Console) -> None:
    """Make sure the picture ``path`` can be written before the work that draws it starts."""
    check_file_target(path, err, f"'{path}'", str(path / "plot.png"), "the picture's directory")
