from __future__ import annotations

from atcctl.diagnostics import Severity
from atcctl.lint.sampling import (
    check_local_horizon,
    check_spacing_divides,
    check_spacing_multiple,
    spacing_hint,
)
from tests.lint.conftest import Builder


def test_scenario3_as_the_thesis_writes_it(build: Builder) -> None:
    # Setpoints every 150 s with a 60 s local period: 150/60 is not a whole number.
    scenario = build.scenario3(every_s=150)
    [found] = check_spacing_multiple(scenario)
    assert (found.code, found.severity) == ("E211", Severity.ERROR)
    assert found.message == (
        "controller blc: setpoints every 150 s are not a multiple of the local period 60 s of "
        "layer detailed (c_s/c_d = 2.5; eqs. 24–26 need a whole number)"
    )
    assert found.span == scenario.bilevel_controllers()[0].setpoints.spans["every"]
    assert found.hint == "use `every 60 s` or `every 300 s` (a multiple of 60 s that divides 300 s)"
    assert not list(check_spacing_divides(scenario))  # 150 s does divide 300 s
    assert not list(check_local_horizon(scenario))  # 10 × 60 s reaches 2 × 150 s


def test_scenario3_as_examples_hold_it(build: Builder) -> None:
    scenario = build.scenario3(every_s=300)
    assert not list(check_spacing_multiple(scenario))
    assert not list(check_spacing_divides(scenario))
    assert not list(check_local_horizon(scenario))  # 10 × 60 s = 600 s = 2 × 300 s


def test_spacing_must_divide_the_global_period(build: Builder) -> None:
    rough = build.layer("rough", 300, 6)
    detailed = build.layer("detailed", 50, None)
    blc = build.bilevel("blc", rough, detailed, radius_km=7, every_s=200)
    [found] = check_spacing_divides(build.scenario([build.aircraft()], [], [blc]))
    assert (found.code, found.severity) == ("E210", Severity.ERROR)
    assert found.message == (
        "controller blc: setpoints every 200 s do not divide the global period 300 s of layer "
        "rough (c_r/c_s = 1.5; eq. 14 needs a whole number)"
    )
    assert found.span == blc.setpoints.spans["every"]
    assert found.hint is not None
    assert "`every 150 s` or `every 300 s`" in found.hint


def test_spacing_longer_than_the_global_period(build: Builder) -> None:
    rough = build.layer("rough", 120, 6)
    detailed = build.layer("detailed", 60, None)
    blc = build.bilevel("blc", rough, detailed, radius_km=7, every_s=240)
    [found] = check_spacing_divides(build.scenario([build.aircraft()], [], [blc]))
    assert "(c_r/c_s = 0.5; eq. 14 needs a whole number; it may not exceed it)" in found.message


def test_default_spacing_is_the_global_period(build: Builder) -> None:
    rough = build.layer("rough", 240, 4)
    detailed = build.layer("detailed", 60, None)
    blc = build.bilevel("blc", rough, detailed, radius_km=10)
    scenario = build.scenario([build.aircraft()], [], [blc])
    assert not list(check_spacing_divides(scenario))
    assert not list(check_spacing_multiple(scenario))
    assert not list(check_local_horizon(scenario))


def test_no_spacing_fits_when_the_local_period_does_not_divide_the_global(
    build: Builder,
) -> None:
    rough = build.layer("rough", 300, 6)
    detailed = build.layer("detailed", 70, None)
    blc = build.bilevel("blc", rough, detailed, radius_km=7)
    [found] = check_spacing_multiple(build.scenario([build.aircraft()], [], [blc]))
    assert "c_s/c_d = 4.286" in found.message
    assert found.hint is not None and "no spacing can satisfy both" in found.hint


def test_spacing_hint_names_the_nearest_when_there_are_many() -> None:
    # 3600 s / 10 s = 360 has 24 divisors; the nearest valid spacings around 250 s are 240 and 300.
    assert spacing_hint(3_600_000, 10_000, 250_000).startswith("use `every 240 s` or `every 300 s`")
    # Too many to search: the local and the global period.
    hint = spacing_hint(10**10, 1, 1500)
    assert hint.startswith("use `every 0.001 s` or `every 10000000 s`")


def test_local_horizon_does_not_reach_the_last_setpoint(build: Builder) -> None:
    # Eq. 13: N_d ≥ N_set · c_s / c_d = 2 · 300 / 60 = 10.
    rough = build.layer("rough", 300, 6)
    short = build.layer("detailed", 60, 4)
    blc = build.bilevel("blc", rough, short, radius_km=7.65, every_s=300)
    [found] = check_local_horizon(build.scenario([build.aircraft()], [], [blc]))
    assert (found.code, found.severity) == ("E212", Severity.ERROR)
    assert found.message == (
        "local layer detailed looks 4 × 60 s = 240 s ahead, short of the last setpoint at "
        "2 × 300 s = 600 s (eq. 13: N_d ≥ 10)"
    )
    assert found.span == short.spans["horizon"]
    assert found.hint == "set `horizon 10` in layer detailed, or use fewer or closer setpoints"


def test_local_horizon_exactly_reaching_the_last_setpoint(build: Builder) -> None:
    rough = build.layer("rough", 300, 6)
    exact = build.layer("detailed", 60, 10)
    blc = build.bilevel("blc", rough, exact, radius_km=7.65, every_s=300)
    assert not list(check_local_horizon(build.scenario([build.aircraft()], [], [blc])))


def test_local_horizon_from_lookahead(build: Builder) -> None:
    rough = build.layer("rough", 300, 6)
    short = build.layer("detailed", 60, None, lookahead_s=540)
    blc = build.bilevel("blc", rough, short, radius_km=7.65, every_s=300)
    [found] = check_local_horizon(build.scenario([build.aircraft()], [], [blc]))
    assert "9 × 60 s = 540 s" in found.message
    assert found.span == short.spans["lookahead"]


def test_local_horizon_shared_by_two_controllers_reported_once(build: Builder) -> None:
    rough = build.layer("rough", 300, 6)
    short = build.layer("detailed", 60, 4)
    a = build.bilevel("a", rough, short, radius_km=7.65, every_s=300)
    b = build.bilevel("b", rough, short, radius_km=5, every_s=300)
    [found] = check_local_horizon(build.scenario([build.aircraft()], [], [a, b]))
    assert found.notes == ("in controllers a, b",)
