from __future__ import annotations

import time

from atcctl.diagnostics import Severity
from atcctl.lint import lint_scenario
from atcctl.lint.structure import (
    MAX_AIRCRAFT,
    MAX_HORIZON_STEPS,
    MAX_PLANT_STEPS,
    MAX_SETPOINT_COUNT,
    check_limits,
    check_no_aircraft,
    check_no_controller,
)
from tests.lint.conftest import Builder, codes, only


def test_no_aircraft_and_no_controller(build: Builder) -> None:
    scenario = build.scenario()
    [no_aircraft] = check_no_aircraft(scenario)
    [no_controller] = check_no_controller(scenario)
    assert (no_aircraft.code, no_aircraft.severity) == ("E201", Severity.ERROR)
    assert (no_controller.code, no_controller.severity) == ("E202", Severity.ERROR)
    assert "no aircraft" in no_aircraft.message
    assert "no controller" in no_controller.message
    assert no_aircraft.span == scenario.settings.span
    assert no_aircraft.hint is not None and "aircraft AC1 {" in no_aircraft.hint
    assert no_controller.hint is not None and "controller main { layer rough }" in (
        no_controller.hint
    )


def test_no_controller_hint_names_an_existing_layer(build: Builder) -> None:
    base = build.scenario([build.aircraft()])
    scenario = type(base)(
        base.path, base.source, base.settings, base.aircraft, (), (build.layer("fast", 30),), ()
    )
    [found] = check_no_controller(scenario)
    assert found.hint is not None and "`controller main { layer fast }`" in found.hint


def test_complete_file_has_neither(build: Builder) -> None:
    scenario = build.scenario1()
    assert not list(check_no_aircraft(scenario))
    assert not list(check_no_controller(scenario))


def test_horizon_limit(build: Builder) -> None:
    over = build.layer("long", 10, MAX_HORIZON_STEPS + 1)
    at = build.layer("ok", 10, MAX_HORIZON_STEPS)
    scenario = build.scenario(
        [build.aircraft()], [], [build.single("a", over), build.single("b", at)]
    )
    [found] = check_limits(scenario)
    assert (found.code, found.severity) == ("E203", Severity.ERROR)
    assert found.message == "layer long has a horizon of 501 steps (horizon); the limit is 500"
    assert found.span == over.spans["horizon"]


def test_shared_layer_over_the_limit_is_reported_once(build: Builder) -> None:
    over = build.layer("long", 10, 2000)
    scenario = build.scenario(
        [build.aircraft()], [], [build.single("a", over), build.single("b", over)]
    )
    [found] = check_limits(scenario)
    assert found.notes == ("in controllers a, b",)


def test_lookahead_horizon_over_the_limit(build: Builder) -> None:
    layer = build.layer("long", 1, None, lookahead_s=3600)
    [found] = check_limits(build.scenario([build.aircraft()], [], [build.single("a", layer)]))
    assert "3,600 steps (lookahead 3600 s / period 1 s)" in found.message
    assert found.span == layer.spans["lookahead"]


def test_derived_sl_ac_over_the_limit(build: Builder) -> None:
    rough = build.layer("rough", 240, 200)
    detailed = build.layer("detailed", 60, 4)
    blc = build.bilevel("blc", rough, detailed, radius_km=10, every_s=120)
    [found] = check_limits(build.scenario([build.aircraft()], [], [blc]))
    assert found.code == "E203"
    assert "sl-ac that compare derives from blc" in found.message
    assert "800 steps" in found.message
    assert "200 × 240 s / 60 s" in found.message
    assert found.span == blc.span


def test_derived_sl_ac_not_checked_when_the_file_defines_sl_ac(build: Builder) -> None:
    rough = build.layer("rough", 240, 200)
    detailed = build.layer("detailed", 60, 4)
    blc = build.bilevel("blc", rough, detailed, radius_km=10, every_s=120)
    own = build.single("sl-ac", build.layer("accurate", 60, 100))
    assert not list(check_limits(build.scenario([build.aircraft()], [], [blc, own])))


def test_derived_sl_ac_within_the_limit(build: Builder) -> None:
    # Scenario 1: N_a = 4 · 240 s / 60 s = 16.
    assert not list(check_limits(build.scenario1()))


def test_aircraft_limit(build: Builder) -> None:
    fleet = [build.aircraft(f"AC{i}", (i * 20.0, 0)) for i in range(MAX_AIRCRAFT + 1)]
    [found] = check_limits(build.scenario(fleet))
    assert found.message == "the file declares 101 aircraft; the limit is 100"
    assert found.span == fleet[MAX_AIRCRAFT].span
    assert not list(check_limits(build.scenario(fleet[:MAX_AIRCRAFT])))


def test_plant_step_limit(build: Builder) -> None:
    scenario = build.scenario([build.aircraft()], step_s=0.001, duration_s=3 * 3600)
    [found] = check_limits(scenario)
    assert found.message == (
        "the run would take 10,800,000 plant steps (duration 3 h at a 0.001 s step); "
        "the limit is 1,000,000"
    )
    assert found.span == scenario.settings.spans["step"]
    exactly = build.scenario([build.aircraft()], step_s=0.01, duration_s=MAX_PLANT_STEPS / 100)
    assert not list(check_limits(exactly))


def test_plant_step_limit_uses_the_default_cap(build: Builder) -> None:
    # No duration: the 6 h cap counts, 21,600 s / 0.01 s = 2,160,000 steps.
    [found] = check_limits(build.scenario([build.aircraft()], step_s=0.01, duration_s=None))
    assert "2,160,000 plant steps (the default cap of 6 h" in found.message
    assert not list(check_limits(build.scenario([build.aircraft()], duration_s=None)))


def test_setpoint_count_limit(build: Builder) -> None:
    rough = build.layer("rough", 240, 4)
    detailed = build.layer("detailed", 60, None)
    over = build.bilevel("over", rough, detailed, radius_km=10, count=MAX_SETPOINT_COUNT + 1)
    at = build.bilevel("at", rough, detailed, radius_km=10, count=MAX_SETPOINT_COUNT)
    found = list(check_limits(build.scenario([build.aircraft()], [], [over, at])))
    counts = [d for d in found if "setpoints" in d.message and "uses" in d.message]
    assert [d.message for d in counts] == ["controller over uses 51 setpoints; the limit is 50"]
    assert counts[0].span == over.setpoints.spans["count"]


def test_derived_local_horizon_points_at_the_setpoints(build: Builder) -> None:
    rough = build.layer("rough", 3600, 4)
    detailed = build.layer("detailed", 1, None)
    blc = build.bilevel("blc", rough, detailed, radius_km=10, every_s=3600)
    found = [
        d
        for d in check_limits(build.scenario([build.aircraft()], [], [blc]))
        if "layer detailed" in d.message
    ]
    [local] = found
    assert "7,200 steps (eq. 13 for 2 setpoints every 3600 s at 1 s)" in local.message
    assert local.span == blc.setpoints.spans["every"]


def test_huge_horizon_is_linted_quickly(build: Builder) -> None:
    huge = build.layer("huge", 1, 10**9)
    rough = build.layer("rough", 240, 10**9)
    detailed = build.layer("detailed", 1, None)
    scenario = build.scenario(
        [build.aircraft(), build.aircraft("AC2", (50, 50))],
        [build.area("F1", (500, 0), 50)],
        [
            build.single("sl", huge, n_aircraft=2),
            build.bilevel("blc", rough, detailed, radius_km=10, n_aircraft=2, count=10**6),
        ],
        step_s=0.001,
        duration_s=10**9,
    )
    start = time.perf_counter()
    found = lint_scenario(scenario)
    assert time.perf_counter() - start < 1.0
    e203 = only(found, "E203")
    assert any("1,000,000,000 steps" in d.message for d in e203)
    assert any("plant steps" in d.message for d in e203)
    assert "E203" in codes(found)
