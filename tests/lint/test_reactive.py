"""Reactive controllers' rules (atcctl/lint/reactive.py): E280 bounds to fly within, W281 room
to resolve in; both judged on the bounds the controller will fly, its own or its reference
layer's."""

from __future__ import annotations

from atcctl.lang.compile import compile_source
from atcctl.lint import lint_scenario
from tests.lint.conftest import codes

AIRCRAFT = """
aircraft AC1 { position (0, 0) km    heading 90 deg   speed 200 m/s  destination (140, 0) km }
aircraft AC2 { position (140, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
"""
BLC = """
layer rough { period 30 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }
layer detailed extends rough { period 10 s  horizon 6 }
controller blc { global rough  local detailed  setpoints { radius 2 km } }
"""


def found(source: str) -> list[str]:
    compiled = compile_source(AIRCRAFT + source, "x.atc")
    assert compiled.scenario is not None, [d.message for d in compiled.diagnostics]
    return [c for c in codes(lint_scenario(compiled.scenario)) if c in ("E280", "W281")]


def test_bounds_of_its_own_or_of_the_default_controller() -> None:
    assert found("controller r { kind mvp  speed 200 m/s  turn ±1 deg/s }") == []
    assert found(BLC + "controller r { kind mvp }\ncontroller d { kind none }") == []
    assert found(
        "controller r { kind mvp }\ncontroller d { kind none  speed 200 m/s  turn 0 deg/s }"
    ) == ["E280"]


def test_nothing_to_resolve_with_is_a_warning() -> None:
    # blc's local layer flies at a fixed 200 m/s: speed-only MVP cannot change anything
    assert found(BLC + "controller r { kind mvp  resolve speed }") == ["W281"]
    assert found(BLC + "controller r { kind mvp  resolve heading }") == []
    assert found("controller r { kind mvp  speed 180 .. 220 m/s  turn 0 deg/s }") == ["W281"]
    free = "controller r { kind mvp  resolve speed  speed 180 .. 220 m/s  accel ±0.5 m/s2 "
    assert found(free + " turn 0 deg/s }") == []
    # none never resolves: nothing to warn about
    assert found("controller r { kind none  speed 200 m/s  turn 0 deg/s }") == []
