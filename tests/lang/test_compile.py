"""The compiler: LANGUAGE.md's examples and every example file compile to the right SI model."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from atcctl.lang.compile import compile_source
from atcctl.model.overrides import Override
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import (
    BiLevel,
    Delay,
    DelayMode,
    Discretization,
    Role,
    Scenario,
    SingleLevel,
    Target,
)
from tests.conftest import EXAMPLES, ROOT, SPEC

FIXTURES = ROOT / "tests" / "fixtures"
DEG = math.pi / 180


def compiled(path: Path) -> Scenario:
    result = compile_source(path.read_text(encoding="utf-8"), str(path))
    assert result.scenario is not None, [d.message for d in result.diagnostics]
    assert not [d for d in result.diagnostics if d.is_error]
    return result.scenario


def from_text(text: str) -> Scenario:
    result = compile_source(text, "test.atc")
    assert result.scenario is not None, [(d.code, d.message) for d in result.diagnostics]
    return result.scenario


def test_language_md_examples_are_the_fixtures() -> None:
    """The fixtures are LANGUAGE.md's examples verbatim (checked whenever the spec is present)."""
    spec = SPEC / "LANGUAGE.md"
    if not spec.exists():
        pytest.skip("../shared/spec is not beside this checkout")
    blocks = [b for b in re.findall(r"```\n(.*?)```", spec.read_text(), re.S) if "controller" in b]
    fixtures = [FIXTURES / "language_md_scenario1.atc", FIXTURES / "language_md_head_on.atc"]
    assert [f.read_text() for f in fixtures] == blocks


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.atc")), ids=lambda p: p.name)
def test_every_example_compiles(path: Path) -> None:
    scenario = compiled(path)
    assert scenario.aircraft and scenario.controllers


def test_scenario1_si_values() -> None:
    s = compiled(FIXTURES / "language_md_scenario1.atc")
    assert s.title == "Scenario 1: static obstacle avoidance"
    assert s.settings.duration_ms == 3 * 3600 * 1000
    assert s.settings.step_ms == 1000
    assert s.settings.separation_m == pytest.approx(9260.0)  # default 5 nm
    (ac,) = s.aircraft
    assert (ac.position.x, ac.position.y) == (0.0, 0.0)
    assert ac.heading_rad == pytest.approx(math.pi / 2)
    assert ac.speed_mps == 250.0
    assert (ac.destination.x, ac.destination.y) == (2_500_000.0, 0.0)
    row1_b = s.forbidden[1]
    assert (row1_b.name, row1_b.center.x, row1_b.center.y) == ("row1_b", 400_000.0, -55_000.0)
    assert row1_b.radius_m == 50_000.0
    rough = s.layer("rough")
    assert rough is not None
    assert rough.period_ms == 240_000 and rough.horizon == 4
    assert rough.speed.low == rough.speed.high == 250.0
    assert rough.accel.low == rough.accel.high == 0.0
    assert rough.turn.low == pytest.approx(-0.5 * DEG) and rough.turn.high == pytest.approx(
        0.5 * DEG
    )
    assert rough.weights.destination == 1e-4 and rough.weights.turn == 0.0
    assert rough.model is Discretization.EXACT


def test_extends_inherits_then_overrides() -> None:
    s = compiled(FIXTURES / "language_md_scenario1.atc")
    detailed, accurate = s.layer("detailed"), s.layer("accurate")
    assert detailed is not None and accurate is not None
    assert (detailed.period_ms, detailed.horizon) == (60_000, 4)  # horizon 4 inherited
    assert (accurate.period_ms, accurate.horizon) == (60_000, 16)
    assert detailed.turn == accurate.turn and detailed.weights.destination == 1e-4


def test_head_on_controllers_and_role_defaults() -> None:
    s = compiled(FIXTURES / "language_md_head_on.atc")
    assert s.settings.step_ms == 5000 and s.settings.duration_ms == 12 * 60 * 1000
    assert s.settings.separation_m == pytest.approx(5 * 1852.0)
    assert s.aircraft[1].heading_rad == pytest.approx(-math.pi / 2)
    blc = s.controller("blc")
    assert isinstance(blc, BiLevel)
    assert blc.global_layer.role is Role.GLOBAL and blc.global_layer.separation
    assert blc.local_layer.role is Role.LOCAL and not blc.local_layer.separation
    assert blc.setpoints.count == 2 and blc.setpoints.radius_m == 2000.0
    assert blc.setpoints.every_ms == 30_000  # default: the global period
    assert blc.setpoints.target is Target.FINAL and not blc.setpoints.feedback
    sep = s.controller("blc-sep")
    assert isinstance(sep, BiLevel) and sep.local_layer.separation
    sl_ac = s.controller("sl-ac")
    assert isinstance(sl_ac, SingleLevel)
    assert (sl_ac.layer.period_ms, sl_ac.layer.horizon) == (10_000, 24)
    assert sl_ac.layer.separation  # single-level with two aircraft: on by default


def test_units_to_si() -> None:
    s = from_text(
        """
        scenario "units" { duration 90 min  step 0.5 s  separation 3 nm  arrival 2000 ft }
        aircraft A { position (0 km, 12.5 nm) heading 0.5 rad speed 400 kt destination (1, 2) km }
        forbidden F { center (10, 10) nm  radius 5 nm }
        layer L { period 1 min  horizon 8  speed 700 .. 800 km/h  accel +-0.25 m/s^2
                  turn -1 .. 2 deg/s }
        controller c { layer L }
        """
    )
    assert s.settings.duration_ms == 5_400_000 and s.settings.step_ms == 500
    assert s.settings.separation_m == pytest.approx(5556.0)
    assert s.settings.arrival_m == pytest.approx(609.6)
    a = s.aircraft[0]
    assert a.position.y == pytest.approx(23150.0) and a.heading_rad == 0.5
    assert a.speed_mps == pytest.approx(400 * 1852 / 3600)
    assert s.forbidden[0].radius_m == pytest.approx(9260.0)  # 5 nm
    layer = s.layer("L")
    assert layer is not None
    assert layer.period_ms == 60_000
    assert layer.speed.low == pytest.approx(700 / 3.6) and layer.speed.high == pytest.approx(
        800 / 3.6
    )
    assert (layer.accel.low, layer.accel.high) == (-0.25, 0.25)
    assert layer.turn.low == pytest.approx(-DEG) and layer.turn.high == pytest.approx(2 * DEG)


def test_settings_on_one_line_and_semicolons() -> None:
    s = from_text(
        "aircraft A { position (0, 0) km; heading 90 deg; speed 200 m/s; destination (9, 0) km }\n"
        "layer L { period 10 s; horizon 4 speed 200 m/s turn ±0.5 deg/s; model euler\n"
        "  sqp { mode rti  tolerance 1e-8  max_iterations 5  qp piqp } }\n"
        "controller c { layer L }"
    )
    layer = s.layer("L")
    assert layer is not None and layer.horizon == 4 and layer.model is Discretization.EULER
    assert (layer.sqp.mode.value, layer.sqp.tolerance, layer.sqp.max_iterations, layer.sqp.qp) == (
        "rti",
        1e-8,
        5,
        "piqp",
    )


def test_lookahead_and_automatic_local_horizon() -> None:
    s = compiled(EXAMPLES / "scenario4_compute.atc")
    blc = s.controller("blc")
    assert isinstance(blc, BiLevel)
    assert blc.global_layer.horizon * blc.global_layer.period_ms == 30 * 60 * 1000
    # eq. 13: N_d = count · c_s / c_d
    expected = blc.setpoints.count * blc.setpoints.every_ms // blc.local_layer.period_ms
    assert blc.local_layer.horizon == expected


def test_nested_blocks_merge_through_extends() -> None:
    s = from_text(
        "aircraft A { position (0, 0) km heading 90 deg speed 200 m/s destination (9, 0) km }\n"
        "layer a { period 10 s horizon 4 speed 200 m/s turn ±0.5 deg/s\n"
        "          weights { destination 1e-4 turn 3 } }\n"
        "layer b extends a { weights { turn 10 } }\n"
        "controller c { layer b }"
    )
    b = s.layer("b")
    assert b is not None and (b.weights.destination, b.weights.turn) == (1e-4, 10.0)


def test_derived_controllers() -> None:
    s = from_text(
        "aircraft A { position (0, 0) km heading 90 deg speed 200 m/s destination (99, 0) km }\n"
        "aircraft B { position (0, 50) km heading 90 deg speed 200 m/s destination (99, 50) km }\n"
        "layer r { period 30 s horizon 8 speed 200 m/s turn ±0.5 deg/s }\n"
        "layer d { period 10 s speed 200 m/s turn ±0.5 deg/s }\n"
        "controller mine { global r local d setpoints { count 2 radius 2 km } }\n"
    )
    own = derive_controller(s, "mine")
    assert own is not None and own.derived_from is None
    sl_ac = derive_controller(s, "sl-ac")
    assert isinstance(sl_ac, SingleLevel) and sl_ac.derived_from == "mine"
    assert (sl_ac.layer.period_ms, sl_ac.layer.horizon) == (10_000, 24)  # eq. 27: 8 · 30/10
    assert sl_ac.layer.separation
    sl_rc = derive_controller(s, "sl-rc")
    assert isinstance(sl_rc, SingleLevel) and (sl_rc.layer.period_ms, sl_rc.layer.horizon) == (
        30_000,
        8,
    )
    sl_dc = derive_controller(s, "sl-dc")
    assert isinstance(sl_dc, SingleLevel)
    assert sl_dc.layer.horizon == 6 and not sl_dc.layer.separation  # as the local layer has it
    blc = derive_controller(s, "blc")
    assert isinstance(blc, BiLevel) and blc.derived_from == "mine"
    assert derive_controller(s, "nonsense") is None


FOUR_PROBLEMS = """\
aircraft AC1 {
    position (0, 0) km
    hedding 90 deg
    speed 200 m/s
    destination (100, 0) km
}
layer rough {
    period 30 km
    horizon 8
    speed 200 m/s;  turn ±0.5 deg/s
layer detailed extends rough { period 10 s }
controller blc { global rough  local detialed  setpoints { radius 2 km } }
"""


def test_four_problems_all_reported_with_positions() -> None:
    result = compile_source(FOUR_PROBLEMS, "four.atc")
    assert result.scenario is None
    found = {(d.code, d.span.line, d.span.column) for d in result.diagnostics if d.span}
    assert found == {
        ("E102", 3, 5),  # hedding
        ("E002", 7, 13),  # the '{' of layer rough is never closed
        ("E103", 8, 15),  # 30 km for a period
        ("E110", 12, 38),  # detialed
    }
    messages = " ".join(d.message for d in result.diagnostics)
    assert "did you mean 'heading'" in messages and "did you mean 'detailed'" in messages


AC = "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (100, 0) km }\n"


def codes_of(text: str) -> list[tuple[str, str]]:
    return [(d.code, d.message) for d in compile_source(text, "t.atc").diagnostics]


def test_times_below_a_millisecond_are_errors_not_zero() -> None:
    found = codes_of(
        AC + "layer g { period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s }\n"
        "layer d { period 1e-10 s speed 200 m/s turn ±0.5 deg/s }\n"
        "controller c { global g local d setpoints { radius 1 km } }\n"
    )
    assert [c for c, _ in found] == ["E112"]
    assert "whole number of milliseconds from 1 ms" in found[0][1]
    assert [c for c, _ in codes_of(AC + 'scenario "s" { step 1000.0004 s }')] == ["E112"]


def test_infinite_numbers_are_errors() -> None:
    found = codes_of(
        "aircraft AC1 { position (1e400, 0) km heading 90 deg speed 200 m/s "
        "destination (100, 0) km }\n"
        "layer L { period 30 s horizon 4 speed 200 m/s turn ±1e400 deg/s }\n"
        "controller c { layer L }\n"
    )
    assert [c for c, _ in found] == ["E112", "E112"]
    assert all("not a finite number" in m for _, m in found)


def test_a_long_extends_chain_compiles_without_recursion() -> None:
    layers = "".join(f"layer l{i} extends l{i - 1} {{ }}\n" for i in range(1500, 0, -1))
    s = from_text(
        AC + layers + "layer l0 { period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s }\n"
        "controller c { layer l1500 }\n"
    )
    layer = s.layer("l1500")
    assert layer is not None and layer.horizon == 4


def test_a_child_horizon_replaces_the_parents_lookahead() -> None:
    s = from_text(
        AC + "layer rough { period 120 s lookahead 30 min speed 200 m/s turn ±0.5 deg/s }\n"
        "layer fine extends rough { period 30 s horizon 10 }\n"
        "controller c { layer fine }\n"
    )
    fine = s.layer("fine")
    assert fine is not None and (fine.horizon, fine.lookahead_ms) == (10, None)


def test_a_misspelt_setting_after_a_bare_number_is_an_unknown_setting() -> None:
    found = codes_of(
        AC + "layer L { period 30 s speed 200 m/s turn ±0.5 deg/s horizon 4 "
        "separaton on }\ncontroller c { layer L }\n"
    )
    assert found == [
        ("E102", "unknown setting 'separaton' in layer L — did you mean 'separation'?")
    ]


def test_articles_and_the_superscript_unit() -> None:
    found = codes_of(
        AC + "layer L { period 30 s horizon 4 speed 200 m/s accel ±0.1 m "
        "turn ±0.5 deg/s }\ncontroller c { layer L }\n"
    )
    assert found == [("E103", "'accel' in layer L expects an acceleration, found 'm' (a length)")]
    ok = from_text(
        AC + "layer L { period 30 s horizon 4 speed 200 m/s accel ±0.1 m/s² "
        "turn ±0.5 deg/s }\ncontroller c { layer L }\n"
    )
    layer = ok.layer("L")
    assert layer is not None and layer.accel.high == 0.1


def test_a_misspelt_bilevel_key_is_reported_once() -> None:
    found = codes_of(
        AC + "layer g { period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s }\n"
        "controller c { globl g  local g  setpoints { radius 1 km } }\n"
    )
    assert [c for c, _ in found] == ["E102"]


def test_plus_minus_takes_an_unsigned_number() -> None:
    found = codes_of(
        AC + "layer L { period 30 s horizon 4 speed 200 m/s turn ±-0.5 deg/s }\n"
        "controller c { layer L }\n"
    )
    assert found == [("E112", "'turn' in layer L: ± takes an unsigned number, found ±-0.5")]


def test_extend_gets_a_did_you_mean() -> None:
    result = compile_source(AC + "layer d extend g { period 1 s }\n", "t.atc")
    (d,) = [d for d in result.diagnostics if d.code == "E005"]
    assert d.hint == "did you mean 'extends'?"


def test_closest_approach_is_off_unless_set_and_inherited_through_extends() -> None:
    scenario = from_text(
        "aircraft A { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (100, 0) km }\n"
        "layer a { period 10 s  horizon 4  speed 200 m/s  turn ±0.5 deg/s }\n"
        "layer b extends a { closest_approach on }\n"
        "layer c extends b { period 20 s }\n"
        "layer d extends c { closest_approach off }\n"
        "controller x { layer a }\n"
    )
    flags = {layer.name: layer.closest_approach for layer in scenario.layers}
    assert flags == {"a": False, "b": True, "c": True, "d": False}


def test_a_layers_own_separation_minimum() -> None:
    scenario = from_text(
        AC + "aircraft AC2 { position (140, 0) km  heading -90 deg  speed 200 m/s"
        "  destination (0, 0) km }\n"
        "layer a { period 30 s  horizon 4  speed 200 m/s  turn ±0.5 deg/s }\n"
        "layer b extends a { separation 29 km }\n"
        "layer c extends b { period 20 s }\n"
        "layer d extends c { separation off }\n"
        "layer e extends c { separation 8 nm }\n"
        "layer f extends c { separation on }\n"
        "controller x { layer c }\n"
    )
    found = {layer.name: (layer.separation, layer.separation_m) for layer in scenario.layers}
    assert found == {
        "a": (None, None),  # the role's default, at the scenario's δ
        "b": (True, 29_000.0),
        "c": (True, 29_000.0),
        "d": (False, None),
        "e": (True, pytest.approx(8 * 1852.0)),
        "f": (True, None),  # on, at the scenario's δ: the child's value replaces the parent's
    }
    spec = scenario.controller("x")
    assert isinstance(spec, SingleLevel)
    assert (spec.layer.separation, spec.layer.separation_m) == (True, 29_000.0)


@pytest.mark.parametrize(
    ("value", "code", "says"),
    [
        ("-3 km", "E112", "'separation' in layer L must be positive, found -3 km"),
        ("0 km", "E112", "'separation' in layer L must be positive, found 0 km"),
        ("maybe", "E114", "'separation' in layer L is on, off, samples or a length, found 'maybe'"),
        ("5 s", "E103", "'separation' in layer L expects a length, found 's' (a time)"),
        ("5", "E104", "expected a unit after 5"),
    ],
)
def test_a_bad_layer_separation_is_an_error(value: str, code: str, says: str) -> None:
    found = codes_of(
        AC
        + f"layer L {{ period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s separation {value} }}\n"
        "controller c { layer L }\n"
    )
    assert [c for c, _ in found] == [code]
    assert says in found[0][1]


def test_derived_single_level_controllers_drop_the_global_layers_margin() -> None:
    """A global layer's own minimum pads for the local plans' setpoint circles (eq. 34): the
    derived SL-AC and SL-RC, which have none, keep the scenario's δ, as the thesis's do."""
    s = from_text(
        "aircraft A { position (0, 0) km heading 90 deg speed 200 m/s destination (99, 0) km }\n"
        "aircraft B { position (0, 50) km heading 90 deg speed 200 m/s destination (99, 50) km }\n"
        "layer r { period 30 s horizon 8 speed 200 m/s turn ±0.5 deg/s separation 14.6 km }\n"
        "layer d { period 10 s speed 200 m/s turn ±0.5 deg/s separation 9.48 km }\n"
        "controller mine { global r local d setpoints { count 2 radius 2 km } }\n"
    )
    for name in ("sl-ac", "sl-rc"):
        spec = derive_controller(s, name)
        assert isinstance(spec, SingleLevel)
        assert (spec.layer.separation, spec.layer.separation_m) == (True, None), name
    sl_dc = derive_controller(s, "sl-dc")  # the local layer's own minimum is for its own period
    assert isinstance(sl_dc, SingleLevel) and sl_dc.layer.separation_m == 9480.0
    blc = derive_controller(s, "blc")
    assert isinstance(blc, BiLevel) and blc.global_layer.separation_m == 14_600.0


def delay_layer(value: str) -> str:
    return (
        AC + f"layer L {{ period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s delay {value} }}\n"
        "controller c { layer L }\n"
    )


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("off", Delay()),
        ("measured", Delay(DelayMode.MEASURED)),
        ("2 s", Delay(DelayMode.FIXED, 2000)),
        ("250ms", Delay(DelayMode.FIXED, 250)),
        ("1 min", Delay(DelayMode.FIXED, 60_000)),
    ],
)
def test_a_layers_delay(value: str, expected: Delay) -> None:
    s = from_text(delay_layer(value))
    spec = s.controllers[0]
    assert isinstance(spec, SingleLevel)
    assert s.layers[0].delay == expected and spec.layer.delay == expected


def test_delay_is_off_unless_set_and_inherited_through_extends() -> None:
    s = from_text(
        AC + "layer a { period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s }\n"
        "layer b extends a { delay 2 s }\n"
        "layer c extends b { period 10 s }\n"
        "layer d extends c { delay off }\n"
        "controller blc { global a local b setpoints { radius 2 km } }\n"
    )
    found = {layer.name: layer.delay for layer in s.layers}
    assert found == {
        "a": Delay(),
        "b": Delay(DelayMode.FIXED, 2000),
        "c": Delay(DelayMode.FIXED, 2000),
        "d": Delay(),
    }
    for name in ("sl-dc", "sl-ac", "sl-rc"):  # derived layers keep their layer's delay
        spec = derive_controller(s, name)
        assert isinstance(spec, SingleLevel)
        assert spec.layer.delay == (found["b"] if name == "sl-dc" else Delay()), name


def test_a_delay_override_is_in_seconds_or_a_word() -> None:
    cases = (("2", Delay(DelayMode.FIXED, 2000)), ("measured", Delay(DelayMode.MEASURED)))
    for value, expected in cases:
        s = compile_source(delay_layer("off"), "t.atc", [Override("L", ("delay",), value)]).scenario
        assert s is not None and s.layers[0].delay == expected


@pytest.mark.parametrize(
    ("value", "code", "says", "hint"),
    [
        (
            "fast",
            "E114",
            "'delay' in layer L is 'off', 'measured' or a time, found 'fast'",
            "write delay off, delay measured, or a time: delay 2 s",
        ),
        ("mesured", "E114", "found 'mesured'", "did you mean 'measured'?"),
        (
            "-1 s",
            "E112",
            "'delay' in layer L must be positive, found -1 s",
            "use a time greater than zero, or write delay off",
        ),
        ("0 s", "E112", "'delay' in layer L must be positive, found 0 s", None),
        ("1.5 ms", "E112", "must be a whole number of milliseconds", None),
        ("2 km", "E103", "'delay' in layer L expects a time, found 'km' (a length)", None),
        ("2", "E104", "expected a unit after 2", None),
        ("1 .. 2 s", "E106", "'delay' in layer L expects 'off', 'measured' or a time", None),
    ],
)
def test_a_bad_delay_is_an_error_at_its_value(
    value: str, code: str, says: str, hint: str | None
) -> None:
    (d,) = compile_source(delay_layer(value), "t.atc").diagnostics
    assert d.code == code and says in d.message
    assert hint is None or d.hint == hint
    assert d.span is not None and (d.span.path, d.span.line) == ("t.atc", 2)
    column = 1 + len("layer L { period 30 s horizon 4 speed 200 m/s turn ±0.5 deg/s delay ")
    assert d.span.column == (column + value.index(" ") + 1 if code == "E103" else column)


def test_a_unit_error_s_hint_keeps_the_value_written() -> None:
    """The fix in the hint is the user's own number (issue 14's friction: `horizon 12 s` was
    told "remove the unit: horizon 16", `period 10` "write period 60 s")."""
    text = AC + "layer L { period 10  horizon 12 s  speed 200 m/s  turn ±0.5 deg/s }\n"
    hints = {
        d.code: d.hint for d in compile_source(text + "controller c { layer L }\n", "t").diagnostics
    }
    assert hints["E104"] == "'period' in layer L is a time: write period 10 s"
    assert hints["E103"] == "remove the unit: horizon 12"
