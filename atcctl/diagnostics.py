"""Diagnostics as data: a code, a severity, a one-line message, a source span and a hint.

Pure data (``atcctl.report.render`` draws them rustc/ruff style: ``error[E101]: …``,
``--> file:line:col``, the source line, a caret under the span, ``help: …``; ``to_dict`` is the
JSON form). Library code returns diagnostics; only the CLI prints them.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any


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
    # Findings of this code in this file that this one stands for and that are not listed (a
    # file's diagnostics of one code are capped: :class:`Capped`); a note says how many.
    more: int = 0

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    @property
    def count(self) -> int:
        """How many findings this diagnostic stands for: itself and those not listed."""
        return 1 + self.more

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "code": self.code,
            "severity": str(self.severity),
            "message": self.message,
            "span": self.span.to_dict() if self.span else None,
            "hint": self.hint,
            "notes": list(self.notes),
        }
        if self.more:
            out["more"] = self.more
        return out


@dataclass(frozen=True)
class CodeInfo:
    """What ``atcctl lint --explain CODE`` shows."""

    code: str
    name: str
    severity: Severity
    summary: str
    explanation: str


MAX_PER_CODE = 50  # diagnostics of one code listed per file; the rest are counted


class Capped:
    """A file's diagnostics, at most ``limit`` of each code: past that they are only counted, and
    the first of them stands for the rest (its ``more``, and a note that says how many). So a file
    of 200,000 '}' costs the memory and output of a short one. A single diagnostic past the
    limit is listed as itself: a summary never stands for just one."""

    def __init__(self, limit: int = MAX_PER_CODE) -> None:
        self.limit = limit
        self._listed: list[Diagnostic] = []
        self._per_code: dict[str, int] = {}
        self._past: dict[str, tuple[Diagnostic, int]] = {}  # code: the first past the limit, count

    def append(self, d: Diagnostic) -> None:
        n = self._per_code.get(d.code, 0)
        if n < self.limit and not d.more:
            self._per_code[d.code] = n + 1
            self._listed.append(d)
            return
        first, count = self._past.get(d.code, (d, 0))
        self._past[d.code] = (first, count + d.count)

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        for d in diagnostics:
            self.append(d)

    def listed(self) -> list[Diagnostic]:
        """The diagnostics kept, in the order they came, then one per code that was capped."""
        out = list(self._listed)
        for first, count in self._past.values():
            if count == 1:
                out.append(first)
                continue
            notes = first.notes[:-1] if first.more else first.notes  # a summary summarised again
            note = (
                f"and {count - 1:,} more {first.code} like it in this file, not listed "
                f"(atcctl lists at most {self.limit} of one code per file)"
            )
            out.append(replace(first, notes=(*notes, note), more=count - 1))
        return out


def capped(diagnostics: Iterable[Diagnostic], limit: int = MAX_PER_CODE) -> list[Diagnostic]:
    sink = Capped(limit)
    sink.extend(diagnostics)
    return sink.listed()


def sort_key(d: Diagnostic) -> tuple[str, int, int, str]:
    if d.span is None:
        return ("", 0, 0, d.code)
    return (d.span.path, d.span.line, d.span.column, d.code)


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """The closest candidate to a misspelt word, if one is close enough."""
    matches = difflib.get_close_matches(word, sorted(set(candidates)), n=1, cutoff=0.6)
    return matches[0] if matches else None


def summary_line(diagnostics: Sequence[Diagnostic]) -> str:
    errors = sum(d.count for d in diagnostics if d.is_error)
    warnings = sum(d.count for d in diagnostics) - errors
    return f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}"
