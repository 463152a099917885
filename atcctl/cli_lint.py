"""``atcctl lint``: check files, render or list their diagnostics, explain a code. Imports only
the language, the design rules and rich: no numpy, no solver (docs/architecture.md)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from atcctl.check import FileReport, all_codes, check_file, check_stream
from atcctl.cli_common import (
    EXIT_ERRORS,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_USAGE,
    fail,
    internal_error,
)
from atcctl.diagnostics import did_you_mean, summary_line
from atcctl.lang.source import MAX_SOURCE_BYTES
from atcctl.report.render import render

MAX_RENDERED = 100  # diagnostics drawn per file; a garbage file must not print megabytes


def _explain(code: str, out: Console, err: Console) -> int:
    from rich.markdown import Markdown

    codes = all_codes()
    info = codes.get(code.upper())
    if info is None:
        guess = did_you_mean(code.upper(), codes)
        raise fail(
            err,
            f"unknown diagnostic code '{code}'"
            + (f"; did you mean {guess}?" if guess else "")
            + "\nknown codes: "
            + ", ".join(sorted(codes)),
        )
    out.print(f"[bold]{info.code}[/bold] ({info.name}, {info.severity}): {info.summary}\n")
    out.print(Markdown(info.explanation))
    return EXIT_OK


def lint_files(files: list[Path], as_json: bool, explain: str | None) -> None:
    # soft_wrap: a diagnostic's source line and caret must never be re-wrapped by the terminal width
    out = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    if explain is not None:
        raise typer.Exit(_explain(explain, out, err))
    if not files:
        raise fail(err, "give one or more .atc files to check (or --explain CODE)")
    reports: list[FileReport] = []
    unreadable: list[tuple[str, str]] = []
    crashed: list[tuple[str, str]] = []  # (file, the internal error's line)
    for path in files:
        try:
            if str(path) == "-":
                reports.append(check_stream(sys.stdin.buffer.read(MAX_SOURCE_BYTES + 1)))
                continue
            reports.append(check_file(path))
        except OSError as e:
            unreadable.append((str(path), e.strerror or str(e)))
        except Exception as e:  # a bug in atcctl: reported after the other files are checked
            crashed.append((str(path), internal_error(path, e)))
    for name, why in unreadable:
        err.print(f"[bold red]error[/bold red]: cannot read '{escape(name)}': {escape(why)}")
    if as_json:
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
                    "internal_errors": [{"path": p, "error": line} for p, line in crashed],
                    "errors": sum(r.errors for r in reports),
                    "warnings": sum(r.warnings for r in reports),
                }
            )
        )
    else:
        shown: list[FileReport] = []
        for r in reports:
            try:
                _print_report(r, out)
                shown.append(r)
            except Exception as e:  # drawing a diagnostic failed: a bug, like a crashed check
                crashed.append((r.path, internal_error(r.path, e)))
        all_diags = [d for r in shown for d in r.diagnostics]
        checked = f"{len(shown)} file{'s' * (len(shown) != 1)} checked"
        out.print(f"{checked}: {summary_line(all_diags)}")
    for _, line in crashed:
        fail(err, line)
    if crashed:
        raise typer.Exit(EXIT_INTERNAL)
    if unreadable:
        raise typer.Exit(EXIT_USAGE)
    raise typer.Exit(EXIT_ERRORS if any(r.errors for r in reports) else EXIT_OK)


def _print_report(r: FileReport, out: Console) -> None:
    for d in r.diagnostics[:MAX_RENDERED]:
        out.print(render(d, {r.path: r.source}))
    if len(r.diagnostics) > MAX_RENDERED:
        out.print(
            f"{escape(r.path)}: {len(r.diagnostics) - MAX_RENDERED} more diagnostics not "
            "shown (--format json lists them all)\n"
        )
