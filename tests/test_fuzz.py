"""Property: whatever is done to an example file's tokens, checking it ends in diagnostics or
success, never in an exception, and in time linear in its length.

The inputs are made by :func:`mutated`, :func:`extreme` and :func:`long_input`, which draw their
choices from a :class:`Chooser`: here hypothesis, in ``benchmarks/fuzz_lint.py`` (the long fuzz
run by hand) a seeded random generator. ``extreme`` and ``long_input`` found issue 11: values
finite as written that overflow once in SI units, and a lexer quadratic in bad characters.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, TypeVar

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atcctl.check import check_source
from tests.conftest import EXAMPLES

T = TypeVar("T")

SOURCES = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.atc"))]
# Tokens and the whitespace between them, so a mutation keeps the rest of the text as written.
_PIECES = re.compile(r"\s+|#[^\n]*|[A-Za-z_][A-Za-z0-9_\-/^]*|[+-]?[\d.]+(?:[eE][+-]?\d+)?|.")
_NUMBER = re.compile(r"[+-]?[\d.]+(?:[eE][+-]?\d+)?")

INSERTED = ["{", "}", "(", ")", "..", "±", '"', ";", "0", "-1e9", "layer", "extends", "km", "−"]
INSERTED += ["\x00"]
# Numbers at the edges: finite as written but huge once in SI units, at and beyond the limits,
# below a millisecond, subnormal, signed zero, long.
EXTREME_NUMBERS = [
    "1e299",
    "-1e299",
    "9.99e299",
    "1e300",
    "1e308",
    "1e400",
    "1e160",
    "-1e160",
    "1e9",
    "1000000001",
    "1e12",
    "1e13",
    "1e6",
    "1e7",
    "1e-300",
    "5e-324",
    "0.0005",
    "0",
    "-0",
    "+0.0",
    "1" + "0" * 299,
    "0." + "0" * 400 + "1",
    "4503599627370497",
    "1e-9",
]
UNIT_WORDS = ["nm", "ft", "ms", "s", "h", "min", "kt", "km/h", "m/s", "rad", "deg", "rad/s"]
UNIT_WORDS += ["deg/s", "m/s2", "km", "m"]
# What a long input is made of: runs of one piece (the lexer's and the block splitter's worst
# cases), deep nesting, many blocks, one huge token, pieces of every example.
RUNS = [";", "}", "{", "@", "−", '"', "(", "..", "±", "#", "\n", " ", "0", "x", "{}", "} {"]
RUNS += ["aircraft A { ", "layer L extends L { } ", "@\n", '"\n', "1e299 nm "]


class Chooser(Protocol):
    """Where a generator's choices come from."""

    def pick(self, options: Sequence[T]) -> T:
        """One of ``options``."""

    def integer(self, low: int, high: int) -> int:
        """A whole number from ``low`` to ``high``, both included."""


def pieces(text: str) -> list[str]:
    return _PIECES.findall(text)


def mutated(c: Chooser) -> str:
    """An example with a few of its tokens deleted, duplicated, swapped or inserted, or cut off."""
    parts = pieces(c.pick(SOURCES))
    for _ in range(c.integer(1, 6)):
        if not parts:
            break
        i = c.integer(0, len(parts) - 1)
        op = c.pick(["delete", "duplicate", "swap", "truncate", "insert"])
        if op == "delete":
            del parts[i]
        elif op == "duplicate":
            parts.insert(i, parts[i])
        elif op == "swap":
            j = c.integer(0, len(parts) - 1)
            parts[i], parts[j] = parts[j], parts[i]
        elif op == "truncate":
            parts = parts[:i]
        else:
            parts.insert(i, c.pick(INSERTED))
    return "".join(parts)


def extreme(c: Chooser) -> str:
    """An example with some of its numbers made extreme and some units changed."""
    parts = pieces(c.pick(SOURCES))
    numbers = [i for i, p in enumerate(parts) if _NUMBER.fullmatch(p)]
    units = [i for i, p in enumerate(parts) if p in UNIT_WORDS]
    # Mostly one change: the more values are broken, the likelier the file fails to compile,
    # and the design rules (whose arithmetic overflowed) only run on a file that compiles.
    for _ in range(c.pick([1, 1, 1, 2, 2, 3, 5])):
        if units and c.integer(0, 3) == 0:
            parts[c.pick(units)] = c.pick(UNIT_WORDS)
        elif numbers:
            parts[c.pick(numbers)] = c.pick(EXTREME_NUMBERS)
    return "".join(parts)


def long_input(c: Chooser, max_bytes: int) -> str:
    """A long input of up to ``max_bytes`` characters (sizes spread over powers of two)."""
    size = 1 << c.integer(10, max(10, int(math.log2(max_bytes))))
    source = c.pick(SOURCES)
    kind = c.pick(["run", "repeat", "nest", "blocks", "token", "mixed"])
    if kind == "run":  # a run of one piece somewhere in an example
        run = c.pick(RUNS)
        at = c.integer(0, len(source))
        return source[:at] + run * (size // len(run)) + source[at:]
    if kind == "repeat":  # a slice of an example again and again
        parts = pieces(source)
        i = c.integer(0, len(parts) - 1)
        chunk = "".join(parts[i : i + c.integer(1, 40)]) or " "
        return chunk * (size // len(chunk))
    if kind == "nest":
        depth = size // 4
        closed = c.integer(0, depth)
        return source + "\naircraft N { " + "w { " * depth + "}" * closed
    if kind == "blocks":  # many aircraft, areas and layers, named apart, layers in a chain
        blocks = [
            f"aircraft AC{i} {{ position ({i}, 0) km heading 90 deg speed 200 m/s "
            f"destination ({i}, 90) km }}\n"
            f"forbidden F{i} {{ center ({i}, 50) km radius 1 km }}\n"
            f"layer L{i} extends L{i + 1} {{ period {10 + i % 7} s }}\n"
            for i in range(size // 220 + 1)
        ]
        return source + "".join(blocks)
    if kind == "token":  # one huge name, number, title or comment inside an example
        token = c.pick(["x" * size, "1" * size, '"' + "t" * size + '"', "#" + "c" * size])
        at = c.integer(0, len(source))
        return source[:at] + " " + token + " " + source[at:]
    # pieces of every example, in any order
    every = [p for s in SOURCES for p in pieces(s)]
    out: list[str] = []
    length = 0
    while length < size:
        p = c.pick(every)
        out.append(p)
        length += len(p)
    return "".join(out)


class _Hypothesis:
    def __init__(self, draw: st.DrawFn) -> None:
        self.draw = draw

    def pick(self, options: Sequence[T]) -> T:
        return self.draw(st.sampled_from(options))

    def integer(self, low: int, high: int) -> int:
        return self.draw(st.integers(low, high))


@st.composite
def _mutated(draw: st.DrawFn) -> str:
    return mutated(_Hypothesis(draw))


@st.composite
def _extreme(draw: st.DrawFn) -> str:
    return extreme(_Hypothesis(draw))


@st.composite
def _long(draw: st.DrawFn) -> str:
    return long_input(_Hypothesis(draw), 64 * 1024)  # the suite stays fast; the script: 1 MiB


def _never_raises(source: str) -> None:
    report = check_source(source, "mutated.atc")
    if report.scenario is None:
        assert any(d.is_error for d in report.diagnostics)
    for d in report.diagnostics:
        assert d.message and d.code
        if d.span is not None:
            assert d.span.line >= 1 and d.span.column >= 1
    # at most 50 of a code are listed, and the one past them stands for the rest
    codes = [d.code for d in report.diagnostics]
    assert all(codes.count(code) <= 51 for code in codes)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_mutated_examples_never_raise(source: str) -> None:
    _never_raises(source)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_extreme())
def test_extreme_values_never_raise(source: str) -> None:
    _never_raises(source)


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(_long())
def test_long_inputs_never_raise(source: str) -> None:
    _never_raises(source)


def test_pieces_reassemble() -> None:
    for text in SOURCES:
        assert "".join(pieces(text)) == text


def test_example_sources_exist() -> None:
    assert len(SOURCES) == 10 and all(Path(EXAMPLES).exists() for _ in SOURCES)


def test_every_number_of_every_example_made_huge_never_raises() -> None:
    # Systematic, not random: each number of each example in turn made 1e160 (its square
    # overflows) or -1e299, everything else left valid, so that the design rules do run.
    for source in SOURCES:
        parts = pieces(source)
        for i, p in enumerate(parts):
            if _NUMBER.fullmatch(p):
                for huge in ("1e160", "-1e299"):
                    _never_raises("".join([*parts[:i], huge, *parts[i + 1 :]]))
