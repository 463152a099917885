"""The typed value accessors: each gives its precise SI type, or None after one diagnostic."""

from __future__ import annotations

import math

import pytest

from atcctl.lang.parser import parse
from atcctl.lang.settings import Collector
from atcctl.lang.values import Bound, Switch, Values
from atcctl.model.scenario import Range, Vec2

DEG = math.pi / 180


def read(kind: str, settings: str) -> tuple[Values, Collector]:
    parsed = parse(f"{kind} x {{ {settings} }}", "t.atc")
    assert not parsed.diagnostics, parsed.diagnostics
    c = Collector()
    owner = f"{kind} x"
    return c.values(c.collect(parsed.blocks[0].body, kind, owner), kind, owner), c


def codes(c: Collector) -> list[str]:
    return [d.code for d in c.diagnostics]


def test_quantity_is_si_and_absent_is_none_without_diagnostics() -> None:
    v, c = read("aircraft", "heading 90 deg  speed 486 kt")
    assert v.quantity("heading") == pytest.approx(math.pi / 2)
    assert v.quantity("speed", Bound.POSITIVE) == pytest.approx(486 * 1852 / 3600)
    assert v.vector("position") is None
    assert c.diagnostics == []


@pytest.mark.parametrize(
    ("text", "code"),
    [
        ("speed 0 m/s", "E112"),
        ("speed 250", "E104"),
        ("speed 250 km", "E103"),
        ("speed (1, 2)", "E106"),
    ],
)
def test_a_broken_quantity_is_none_after_one_diagnostic(text: str, code: str) -> None:
    v, c = read("aircraft", text)
    assert v.quantity("speed", Bound.POSITIVE) is None
    assert codes(c) == [code]


def test_millis_is_exact_integer_milliseconds() -> None:
    v, c = read("layer", "period 1.5 s  lookahead 0.0005 s")
    assert v.millis("period") == 1500
    assert v.millis("lookahead") is None
    assert codes(c) == ["E112"]


def test_range_takes_bounds_plus_minus_or_one_value() -> None:
    v, c = read("layer", "speed 200 m/s  turn ±0.5 deg/s  accel 1 .. 0.5 m/s2")
    assert v.range("speed") == Range(200.0, 200.0)
    turn = v.range("turn")
    assert turn is not None
    assert (turn.low, turn.high) == pytest.approx((-0.5 * DEG, 0.5 * DEG))
    assert v.range("accel") is None
    assert codes(c) == ["E113"]


def test_vector_applies_a_trailing_unit_to_both_coordinates() -> None:
    v, c = read("forbidden", "center (1, 2.5) km  radius (1, 2) km")
    assert v.vector("center") == Vec2(1000.0, 2500.0)
    assert v.quantity("radius") is None
    assert codes(c) == ["E106"]


def test_count_and_number() -> None:
    v, c = read("sqp", "max_iterations 30  tolerance 1e-6")
    assert v.count("max_iterations") == 30
    assert v.number("tolerance", Bound.POSITIVE) == 1e-6
    v, c = read("sqp", "max_iterations 2.5  tolerance 1 s")
    assert v.count("max_iterations") is None
    assert v.number("tolerance", Bound.POSITIVE) is None
    assert codes(c) == ["E112", "E103"]


def test_number_bounds() -> None:
    v, c = read("weights", "destination 0  accel -1")
    assert v.number("destination", Bound.NON_NEGATIVE) == 0.0
    assert v.number("accel", Bound.NON_NEGATIVE) is None
    assert [d.message for d in c.diagnostics] == [
        "'accel' in weights x must be non-negative, found -1"
    ]


def test_flag_switch_choice_word_and_ref() -> None:
    v, c = read("layer", "closest_approach on  separation 11 km  model euler")
    assert v.flag("closest_approach") is True
    assert v.switch("separation") == Switch(True, 11000.0)
    assert v.choice("model") == "euler"
    v, c = read("layer", "separation off  model eular  closest_approach maybe")
    assert v.switch("separation") == Switch(False, None)
    assert v.choice("model") is None
    assert v.flag("closest_approach") is None
    assert codes(c) == ["E114", "E114"]
    assert c.diagnostics[0].hint == "did you mean 'euler'?"
    v, c = read("sqp", "qp piqp")
    assert v.word("qp") == "piqp"
    v, c = read("controller", "global rough  local 5 km")
    assert v.ref("global") == "rough"
    assert v.ref("local") is None
    assert codes(c) == ["E106"]


def test_nested_reads_the_inner_block_under_its_own_owner() -> None:
    v, c = read("layer", "weights { turn -1 }")
    weights = v.nested("weights")
    assert weights.owner == "weights of layer x"
    assert weights.number("turn", Bound.NON_NEGATIVE) is None
    assert v.nested("sqp").raw == {}
    assert [d.message for d in c.diagnostics] == [
        "'turn' in weights of layer x must be non-negative, found -1"
    ]


def test_broken_is_a_written_key_that_gave_no_value() -> None:
    v, _ = read("setpoints", "count 0")
    assert v.broken({"count": v.count("count"), "every": v.millis("every")})
    assert not v.broken({"every": v.millis("every")})


def test_an_accessor_of_the_wrong_kind_is_a_programming_error() -> None:
    v, _ = read("aircraft", "heading 90 deg")
    with pytest.raises(AssertionError):
        v.range("heading")


@pytest.mark.parametrize(
    ("kind", "text", "accessor"),
    [
        ("forbidden", "radius 1e160 m", "quantity"),  # issue 11: squared in eq. 28, overflowed
        ("scenario", "separation 1e299 nm", "quantity"),  # finite as written, not in metres
        ("layer", "speed 1e299 m/s", "range"),
        ("layer", "speed 100 .. 1e7 m/s", "range"),  # a range's end
        ("aircraft", "position (1e299, 0) nm", "vector"),  # a vector's coordinate
        ("layer", "separation 2e9 m", "switch"),  # a switch's length
        ("layer", "turn -1e7 .. 1 rad/s", "range"),
    ],
)
def test_a_value_beyond_the_largest_magnitude_is_e112(kind: str, text: str, accessor: str) -> None:
    v, c = read(kind, text)
    key = text.split()[0]
    got: object
    if accessor == "quantity":
        got = v.quantity(key, Bound.POSITIVE)
    elif accessor == "range":
        got = v.range(key)
    elif accessor == "vector":
        got = v.vector(key)
    else:
        got = v.switch(key)
    assert got is None
    assert codes(c) == ["E112"]
    assert "is beyond the largest" in c.diagnostics[0].message


def test_the_largest_magnitudes_themselves_are_allowed() -> None:
    v, c = read("layer", "separation 1000000 km  speed 0 .. 1e6 m/s  turn ±1e6 rad/s")
    assert v.switch("separation") == Switch(True, 1e9)
    assert v.range("speed") == Range(0.0, 1e6)
    assert v.range("turn") == Range(-1e6, 1e6)
    assert c.diagnostics == []


def test_a_count_beyond_a_billion_is_e112() -> None:
    v, c = read("layer", "horizon 1e299")
    assert v.count("horizon") is None
    assert codes(c) == ["E112"]
    assert "positive whole number up to 1,000,000,000, found 1e299" in c.diagnostics[0].message
