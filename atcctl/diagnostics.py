"""Diagnostics as data: a code, a severity, a one-line message, a source span and a hint.

One object renders as text (rustc/ruff style: ``error[E101]: …``, ``--> file:line:col``, the
source line, a caret under the span, ``help: …``) and as JSON. Library code returns diagnostics;
only the CLI prints them.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from rich.text import Text


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"


@dataclass(frozen=True, order=True)
class Span:
    """A region of a source file; lines and columns are 1-based, the end column is exclusive."""

    path: str
    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(path: str, line: int, column: int, width: int = 1) -> Span:
        return Span(path, line, column, line, column + max(width, 1))

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }


@dataclass(frozen=True)
class Diagnostic:
    code: str
    severity: Severity
    message: str
    span: Span | None
    hint: str | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def to_dict(self) -> dict[str, Any]:
        return {
            "code": self.code,
            "severity": str(self.severity),
            "message": self.message,
            "span": self.span.to_dict() if self.span else None,
            "hint": self.hint,
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class CodeInfo:
    """What ``atcctl lint --explain CODE`` shows."""

    code: str
    name: str
    severity: Severity
    summary: str
    explanation: str


def sort_key(d: Diagnostic) -> tuple[str, int, int, str]:
    if d.span is None:
        return ("", 0, 0, d.code)
    return (d.span.path, d.span.line, d.span.column, d.code)


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """The closest candidate to a misspelt word, if one is close enough."""
    matches = difflib.get_close_matches(word, sorted(set(candidates)), n=1, cutoff=0.6)
    return matches[0] if matches else None


_STYLE = {Severity.ERROR: "bold red", Severity.WARNING: "bold yellow"}


def render(diagnostic: Diagnostic, sources: Mapping[str, str]) -> Text:
    """Render one diagnostic like rustc/ruff; ``Text.plain`` is the uncoloured form."""
    out = Text()
    out.append(f"{diagnostic.severity}[{diagnostic.code}]", style=_STYLE[diagnostic.severity])
    out.append(f": {diagnostic.message}\n", style="bold")
    span = diagnostic.span
    if span is not None:
        lines = sources.get(span.path, "").splitlines()
        gutter = " " * len(str(span.line))
        out.append(f"{gutter}--> ", style="bold blue")
        out.append(f"{span.path}:{span.line}:{span.column}\n")
        if 1 <= span.line <= len(lines):
            source_line = lines[span.line - 1].expandtabs(1)
            end = span.end_column if span.end_line == span.line else len(source_line) + 1
            width = max(1, min(end, len(source_line) + 1) - span.column)
            out.append(f"{gutter} |\n", style="bold blue")
            out.append(f"{span.line} | ", style="bold blue")
            out.append(f"{source_line}\n")
            out.append(f"{gutter} | ", style="bold blue")
            out.append(
                " " * (span.column - 1) + "^" * width + "\n", style=_STYLE[diagnostic.severity]
            )
            out.append(f"{gutter} |\n", style="bold blue")
    for note in diagnostic.notes:
        out.append("note", style="bold")
        out.append(f": {note}\n")
    if diagnostic.hint:
        out.append("help", style="bold cyan")
        out.append(f": {diagnostic.hint}\n")
    return out


def render_all(diagnostics: Sequence[Diagnostic], sources: Mapping[str, str]) -> Text:
    out = Text()
    for d in diagnostics:
        out.append_text(render(d, sources))
        out.append("\n")
    return out


def summary_line(diagnostics: Sequence[Diagnostic]) -> str:
    errors = sum(d.is_error for d in diagnostics)
    warnings = len(diagnostics) - errors
    return f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}"
