"""Reactive controller blocks (atcctl/lang/controllers.py, ``reactive``): settings, defaults,
their bounds, and the located errors of a block that mixes them up."""

from __future__ import annotations

import math

import pytest

from atcctl.lang.compile import compile_source
from atcctl.model.resolve import NoSuchController, choose_controller, derive_controller
from atcctl.model.scenario import Bounds, Range, Reactive, ReactiveKind, Resolution

AIRCRAFT = """
aircraft AC1 { position (0, 0) km    heading 90 deg   speed 200 m/s  destination (140, 0) km }
aircraft AC2 { position (140, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
"""
LAYERS = """
layer rough { period 30 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }
layer detailed extends rough { period 10 s  horizon 6  speed 190 .. 210 m/s  accel ±0.1 m/s2 }
controller blc { global rough  local detailed  setpoints { radius 2 km } }
"""


def reactive(source: str, name: str) -> Reactive:
    compiled = compile_source(AIRCRAFT + source, "x.atc")
    assert compiled.scenario is not None, [d.message for d in compiled.diagnostics]
    spec = compiled.scenario.controller(name)
    assert isinstance(spec, Reactive)
    return spec


def errors(source: str) -> list[tuple[str, int, str]]:
    compiled = compile_source(AIRCRAFT + source, "x.atc")
    return [(d.code, d.span.line if d.span else 0, d.message) for d in compiled.diagnostics]


def test_a_reactive_block_with_every_setting() -> None:
    spec = reactive(
        "controller r { kind mvp  period 2 s  lookahead 3 min  margin 1.1  resolve heading "
        "speed 180 .. 220 m/s  accel ±0.2 m/s2  turn ±1 deg/s }",
        "r",
    )
    assert (spec.kind, spec.period_ms, spec.lookahead_ms) == (ReactiveKind.MVP, 2000, 180_000)
    assert (spec.margin, spec.resolve, spec.derived_from) == (1.1, Resolution.HEADING, None)
    assert spec.bounds is not None
    assert (spec.bounds.speed, spec.bounds.accel) == (Range(180.0, 220.0), Range(-0.2, 0.2))
    turn = spec.bounds.turn
    assert (turn.low, turn.high) == pytest.approx((-math.pi / 180, math.pi / 180))


def test_bluesky_s_defaults_and_the_bounds_of_the_default_controller() -> None:
    source = LAYERS + "controller r { kind mvp }\ncontroller straight { kind none }"
    spec = reactive(source, "r")
    assert (spec.period_ms, spec.lookahead_ms, spec.margin) == (1000, 300_000, 1.05)
    assert (spec.resolve, spec.bounds) == (Resolution.BOTH, None)
    compiled = compile_source(AIRCRAFT + source, "x.atc")
    assert compiled.scenario is not None
    for name in ("r", "straight"):
        chosen = choose_controller(compiled.scenario, name)
        assert isinstance(chosen, Reactive) and chosen.bounds is not None
        assert chosen.bounds == Bounds(Range(190.0, 210.0), Range(-0.1, 0.1), chosen.bounds.turn)
    # the file's own controller named like a built-in is the file's
    own = reactive(LAYERS + "controller mvp { kind mvp  margin 1.2 }", "mvp")
    assert own.margin == 1.2


def test_speed_without_turn_and_stray_settings_are_located_errors() -> None:
    found = errors(
        LAYERS
        + """controller a { kind mvp  speed 200 m/s }
controller b { kind none  margin 1.1 }
controller c { kind mvp  local detailed }
controller d { lookahead 5 min  layer rough }
controller e { kind mvq }
controller f { kind mvp  margin -1 }
"""
    )
    codes = {(code, line) for code, line, _ in found}
    assert ("E108", 8) in codes  # speed but no turn
    assert ("E117", 9) in codes  # margin for kind none
    assert ("E117", 10) in codes  # a layer in a reactive controller
    assert ("E117", 11) in codes  # lookahead without a kind
    assert ("E114", 12) in codes  # mvq
    assert ("E112", 13) in codes  # a negative margin
    messages = " | ".join(m for _, _, m in found)
    assert "controller a has 'speed' but no 'turn'" in messages
    assert "'margin' has no meaning for controller b: kind none never resolves" in messages
    assert "controller d sets 'lookahead', which only a reactive controller has" in messages


def test_a_built_in_name_without_a_controller_to_take_bounds_from() -> None:
    compiled = compile_source(
        AIRCRAFT + "controller r { kind none  speed 200 m/s  turn ±1 deg/s }", "x.atc"
    )
    assert compiled.scenario is not None
    assert derive_controller(compiled.scenario, "mvp") is None
    with pytest.raises(NoSuchController, match="built-in controller 'mvp' takes the speed"):
        choose_controller(compiled.scenario, "mvp")
    with pytest.raises(NoSuchController, match=r"built in: mvp, none"):
        compiled = compile_source(AIRCRAFT + LAYERS, "x.atc")
        assert compiled.scenario is not None
        choose_controller(compiled.scenario, "mvpp")
