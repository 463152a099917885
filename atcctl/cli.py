"""The ``atcctl`` command line. Only this module prints or chooses exit codes."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markdown import Markdown

from atcctl import __version__
from atcctl.check import FileReport, all_codes, check_file
from atcctl.diagnostics import did_you_mean, render, summary_line

EXIT_OK = 0
EXIT_ERRORS = 1
EXIT_USAGE = 2

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Air-traffic-control research with bi-level model predictive control.",
    rich_markup_mode=None,
)


class OutputFormat(StrEnum):
    TEXT = "text"
    JSON = "json"


def _version(value: bool) -> None:
    if value:
        typer.echo(f"atcctl {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """atcctl: compile, check, run and compare air-traffic scenarios (.atc files)."""


def _explain(code: str, out: Console) -> int:
    codes = all_codes()
    info = codes.get(code.upper())
    if info is None:
        guess = did_you_mean(code.upper(), codes)
        out.print(
            f"error: unknown diagnostic code '{code}'"
            + (f"; did you mean {guess}?" if guess else "")
        )
        out.print("known codes: " + ", ".join(sorted(codes)))
        return EXIT_USAGE
    out.print(f"[bold]{info.code}[/bold] ({info.name}, {info.severity}): {info.summary}\n")
    out.print(Markdown(info.explanation))
    return EXIT_OK


@app.command()
def lint(
    files: Annotated[
        list[Path] | None,
        typer.Argument(help="Scenario files (.atc) to check.", show_default=False),
    ] = None,
    output_format: Annotated[
        OutputFormat, typer.Option("--format", help="text (rendered) or json.")
    ] = OutputFormat.TEXT,
    explain: Annotated[
        str | None,
        typer.Option("--explain", metavar="CODE", help="Explain a diagnostic code and exit."),
    ] = None,
) -> None:
    """Check scenario files: syntax, units, names and the thesis's design rules.

    Exit status: 0 when no file has errors (warnings are allowed), 1 when any has, 2 for usage
    errors such as a missing file.
    """
    # soft_wrap: a diagnostic's source line and caret must never be re-wrapped by the terminal width
    out = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    if explain is not None:
        raise typer.Exit(_explain(explain, out))
    if not files:
        err.print("error: give one or more .atc files to check (or --explain CODE)")
        raise typer.Exit(EXIT_USAGE)
    reports: list[FileReport] = []
    unreadable: list[tuple[str, str]] = []
    for path in files:
        try:
            reports.append(check_file(path))
        except OSError as e:
            unreadable.append((str(path), e.strerror or str(e)))
    for name, why in unreadable:
        err.print(f"[bold red]error[/bold red]: cannot read '{name}': {why}")
    if output_format is OutputFormat.JSON:
        out.print_json(
            json.dumps(
                {
                    "files": [
                        {
                            "path": r.path,
                            "errors": r.errors,
                            "warnings": r.warnings,
                            "diagnostics": [d.to_dict() for d in r.diagnostics],
                        }
                        for r in reports
                    ],
                    "unreadable": [{"path": p, "reason": why} for p, why in unreadable],
                    "errors": sum(r.errors for r in reports),
                    "warnings": sum(r.warnings for r in reports),
                }
            )
        )
    else:
        for r in reports:
            for d in r.diagnostics:
                out.print(render(d, {r.path: r.source}))
        all_diags = [d for r in reports for d in r.diagnostics]
        checked = f"{len(reports)} file{'s' * (len(reports) != 1)} checked"
        out.print(f"{checked}: {summary_line(all_diags)}")
    if unreadable:
        raise typer.Exit(EXIT_USAGE)
    raise typer.Exit(EXIT_ERRORS if any(r.errors for r in reports) else EXIT_OK)


def main() -> None:
    app()
