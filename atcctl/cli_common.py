"""What the command-line modules (atcctl.cli and its cli_* modules) share: exit codes, consoles,
the one way a command ends with an error (:func:`fail`) and the checks of files it will write."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from rich.console import Console


EXIT_OK = 0
EXIT_ERRORS = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3  # atcctl itself failed on a file (a bug): never the status of a finding
EXIT_INTERRUPTED = 130  # as a shell reports a command ended by SIGINT


def consoles(width: int = 132) -> tuple[Console, Console]:
    """stdout and stderr; in files and pipes stdout is ``width`` wide, so tables stay readable."""
    from rich.console import Console

    out = Console(highlight=False)
    if not out.is_terminal:
        out = Console(highlight=False, width=width)
    return out, Console(stderr=True, highlight=False, soft_wrap=True)


def fail(err: Console, message: str, code: int = EXIT_USAGE) -> typer.Exit:
    """Say what went wrong; the exit to raise with its status: ``raise fail(err, "…")``. Every
    command that ends with an error ends here. The message is text, not rich markup."""
    from rich.markup import escape

    err.print(f"[bold red]error[/bold red]: {escape(message)}")
    return typer.Exit(code)


def read_or_fail(file: Path, err: Console) -> str:
    """The text of the scenario ``file``; unreadable (exit 2) or not text (exit 1), the command
    ends with the reason."""
    from atcctl.lang.source import read_source

    try:
        source, problems = read_source(file)
    except OSError as e:
        raise fail(err, f"cannot read '{file}': {e.strerror or e}") from None
    if source is None:
        raise fail(err, problems[0].message, EXIT_ERRORS)
    return source


def internal_error(path: object, exc: BaseException) -> str:
    """The one line that reports an exception atcctl raised on a file (with ``fail``, and
    ``EXIT_INTERNAL``): the file, the exception's type and its message."""
    message = " ".join(str(exc).split()) or "(no message)"
    return f"internal error, please report: {path}: {type(exc).__name__}: {message}"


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
