"""Property: whatever is done to an example file's tokens, checking it ends in diagnostics or
success, never in an exception."""

from __future__ import annotations

import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atcctl.check import check_source
from tests.conftest import EXAMPLES

SOURCES = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.atc"))]
# Tokens and the whitespace between them, so a mutation keeps the rest of the text as written.
_PIECES = re.compile(r"\s+|#[^\n]*|[A-Za-z_][A-Za-z0-9_\-/^]*|[+-]?[\d.]+(?:[eE][+-]?\d+)?|.")


def _pieces(text: str) -> list[str]:
    return _PIECES.findall(text)


@st.composite
def mutated(draw: st.DrawFn) -> str:
    pieces = _pieces(draw(st.sampled_from(SOURCES)))
    for _ in range(draw(st.integers(1, 6))):
        if not pieces:
            break
        i = draw(st.integers(0, len(pieces) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "truncate", "insert"]))
        if op == "delete":
            del pieces[i]
        elif op == "duplicate":
            pieces.insert(i, pieces[i])
        elif op == "swap":
            j = draw(st.integers(0, len(pieces) - 1))
            pieces[i], pieces[j] = pieces[j], pieces[i]
        elif op == "truncate":
            pieces = pieces[:i]
        else:
            pieces.insert(
                i,
                draw(
                    st.sampled_from(
                        [
                            "{",
                            "}",
                            "(",
                            ")",
                            "..",
                            "±",
                            '"',
                            ";",
                            "0",
                            "-1e9",
                            "layer",
                            "extends",
                            "km",
                            "−",
                            "\x00",
                        ]
                    )
                ),
            )
    return "".join(pieces)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_examples_never_raise(source: str) -> None:
    report = check_source(source, "mutated.atc")
    if report.scenario is None:
        assert any(d.is_error for d in report.diagnostics)
    for d in report.diagnostics:
        assert d.message and d.code
        if d.span is not None:
            assert d.span.line >= 1 and d.span.column >= 1


def test_pieces_reassemble() -> None:
    for text in SOURCES:
        assert "".join(_pieces(text)) == text


def test_example_sources_exist() -> None:
    assert len(SOURCES) == 7 and all(Path(EXAMPLES).exists() for _ in SOURCES)
