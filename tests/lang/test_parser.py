"""The lexer: one pass over the file, however many bad characters it holds (issue 11), with the
diagnostics the old restart-from-the-start lexer gave."""

from __future__ import annotations

import time

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from lark import Token
from lark.exceptions import UnexpectedCharacters

from atcctl.diagnostics import Capped, Diagnostic
from atcctl.lang import parser
from atcctl.lang.parser import MAX_LEXICAL_ERRORS, parse


def _restarting_lex(source: str, path: str) -> tuple[list[Token], list[Diagnostic]]:
    """The lexer as it was: blank the bad character out and lex the whole file again."""
    diagnostics: list[Diagnostic] = []
    text = source
    for _ in range(MAX_LEXICAL_ERRORS + 1):
        try:
            return list(parser._lark().lex(text)), diagnostics
        except UnexpectedCharacters as e:
            if len(diagnostics) == MAX_LEXICAL_ERRORS:
                break
            pos = int(e.pos_in_stream or 0)
            diagnostics.append(parser._lexical_error(text, pos, e.line, e.column, path))
            text = parser._repair(text, pos)
    return [], [*diagnostics, "too many"]  # type: ignore[list-item]


def _one_pass_lex(source: str) -> tuple[list[Token], list[Diagnostic]]:
    sink = Capped()
    tokens = parser._lex(source, "t.atc", sink)
    listed = sink.listed()
    if listed and listed[-1].message.startswith("too many invalid characters"):
        return tokens, [*listed[:-1], "too many"]  # type: ignore[list-item]
    return tokens, listed


def _shape(tokens: list[Token]) -> list[tuple[object, ...]]:
    return [
        (t.type, str(t), t.start_pos, t.line, t.column, t.end_line, t.end_column) for t in tokens
    ]


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.sampled_from([*'ab1 .e-+"\\{}();\n\t@−“±/#', "km", "m/s", "layer "]), max_size=60
    ).map("".join)
)
@example('scenario "Head-on {\n  step 1 s }\n"x@')
@example('aircraft "ab\\ {\n}')  # repaired, then blanked: two E004 at one place
@example("a@b" * 60)
def test_one_pass_gives_the_tokens_and_diagnostics_of_the_restarting_lexer(text: str) -> None:
    old_tokens, old_diags = _restarting_lex(text, "t.atc")
    new_tokens, new_diags = _one_pass_lex(text)
    assert _shape(new_tokens) == _shape(old_tokens)
    assert new_diags == old_diags


def test_bad_characters_do_not_restart_the_lexer(monkeypatch: pytest.MonkeyPatch) -> None:
    # Issue 11: 100 KB of ';' then 50 '@' took 27 s, the file lexed again after each '@'.
    lexer = parser._lexer()
    tried: list[int] = []
    real_match = lexer.match

    def match(text: object, pos: int) -> object:
        tried.append(pos)
        return real_match(text, pos)  # type: ignore[no-untyped-call]

    monkeypatch.setattr(lexer, "match", match)
    source = ";" * 100_000 + "@" * 50
    result = parse(source, "semi.atc")
    assert [d.code for d in result.diagnostics] == ["E004"] * 50
    assert len(tried) == len(set(tried)) == 100_050  # each position once


def test_more_than_50_bad_characters_stop_reading() -> None:
    fifty = parse("@" * 50 + "\naircraft A { }", "t.atc").diagnostics
    assert [d.message for d in fifty].count("unexpected character '@'") == 50
    assert not any("too many" in d.message for d in fifty)  # exactly 50 is not "more than 50"
    more = parse("@" * 51 + "\naircraft A { }", "t.atc").diagnostics
    assert len(more) == 51 and more[-1].message.startswith("too many invalid characters")


def test_a_mebibyte_of_bad_characters_and_braces_lints_in_seconds() -> None:
    # Generous bounds far above the expected times (well under a second each here); the
    # restarting lexer took 401 s on the first, and 225 s and 9.75 GB of memory on the second.
    for source in (";" * (2**20 - 50) + "@" * 50, "}" * 200_000):
        start = time.perf_counter()
        result = parse(source, "big.atc")
        assert time.perf_counter() - start < 20
        assert len(result.diagnostics) <= 51


def test_braces_nested_too_deep_are_a_syntax_error_not_a_recursion_error() -> None:
    deep = parse("aircraft A { " + "w { " * 5000 + "}" * 5001, "t.atc")
    assert [d.code for d in deep.diagnostics] == ["E001"]
    assert deep.diagnostics[0].message == "'{' nested more than 32 deep in aircraft A"
    assert deep.broken == {("aircraft", "A")} and deep.blocks == []
    fine = parse("aircraft A { " + "w { " * 31 + "}" * 32, "t.atc")  # 32 deep: parsed
    assert fine.diagnostics == [] and len(fine.blocks) == 1
