"""Diagnostics drawn like rustc/ruff: the message, ``--> file:line:col``, the source line with a
caret under the span, notes and ``help:``. ``Text.plain`` is the uncoloured form."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from rich.text import Text

from atcctl.diagnostics import Diagnostic, Severity

MAX_SHOWN_COLUMNS = 160  # a longer source line is shown as a window around the caret

_STYLE = {Severity.ERROR: "bold red", Severity.WARNING: "bold yellow"}


def _source_line(source: str, line: int) -> str | None:
    # Lines as the parser counts them: only "\n" ends a line (not U+2028, form feed, …).
    lines = source.split("\n")
    if not 1 <= line <= len(lines):
        return None
    return lines[line - 1].removesuffix("\r").expandtabs(1)


def render(diagnostic: Diagnostic, sources: Mapping[str, str]) -> Text:
    out = Text()
    out.append(f"{diagnostic.severity}[{diagnostic.code}]", style=_STYLE[diagnostic.severity])
    out.append(f": {diagnostic.message}\n", style="bold")
    span = diagnostic.span
    if span is not None:
        gutter = " " * len(str(span.line))
        out.append(f"{gutter}--> ", style="bold blue")
        out.append(f"{span.path}:{span.line}:{span.column}\n")
        text = _source_line(sources.get(span.path, ""), span.line)
        if text is not None:
            end = span.end_column if span.end_line == span.line else len(text) + 1
            width = max(1, min(end, len(text) + 1) - span.column)
            start = 0
            if len(text) > MAX_SHOWN_COLUMNS:
                start = max(
                    0, min(span.column - 1 - MAX_SHOWN_COLUMNS // 2, len(text) - MAX_SHOWN_COLUMNS)
                )
                text = text[start : start + MAX_SHOWN_COLUMNS]
                width = max(1, min(width, MAX_SHOWN_COLUMNS - (span.column - 1 - start)))
            out.append(f"{gutter} |\n", style="bold blue")
            out.append(f"{span.line} | ", style="bold blue")
            out.append(("…" if start else "") + f"{text}\n")
            out.append(f"{gutter} | ", style="bold blue")
            pad = span.column - 1 - start + (1 if start else 0)
            out.append(" " * pad + "^" * width + "\n", style=_STYLE[diagnostic.severity])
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
