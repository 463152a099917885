from __future__ import annotations

import dataclasses

from atcctl.diagnostics import Severity
from atcctl.lint import fmt
from atcctl.lint.geometry import (
    check_close_start,
    check_destination_inside,
    check_speed_bounds,
    check_starts_inside,
)
from atcctl.lint.structure import MAX_AIRCRAFT
from tests.lint.conftest import Builder


def test_aircraft_starts_inside_an_area(build: Builder) -> None:
    ac = build.aircraft("AC1", (0, 0))
    area = build.area("row1_a", (38, 0), 50)
    [found] = check_starts_inside(build.scenario([ac], [area]))
    assert (found.code, found.severity) == ("E204", Severity.ERROR)
    assert found.message == (
        "AC1 starts 12.0 km inside forbidden area row1_a (38.0 km from its centre, radius 50.0 km)"
    )
    assert found.span == ac.spans["position"]
    assert found.hint is not None and "at least 50.0 km from (38.0, 0.0) km" in found.hint
    assert found.notes == (f"forbidden area row1_a is declared at {fmt.where(area.span)}",)


def test_aircraft_on_or_outside_the_boundary(build: Builder) -> None:
    ac = build.aircraft("AC1", (0, 0))
    on_boundary = build.area("edge", (50, 0), 50)
    outside = build.area("far", (50.1, 0), 50)
    assert not list(check_starts_inside(build.scenario([ac], [on_boundary, outside])))


def test_destination_inside_an_area(build: Builder) -> None:
    ac = build.aircraft("AC1", (0, 0), destination_km=(1000, 0))
    area = build.area("F1", (1000, 30), 40)
    [found] = check_destination_inside(build.scenario([ac], [area]))
    assert (found.code, found.severity) == ("E205", Severity.ERROR)
    assert found.message == (
        "the destination of AC1 is 10.0 km inside forbidden area F1 (30.0 km from its centre, "
        "radius 40.0 km): it can never be reached"
    )
    assert found.span == ac.spans["destination"]
    assert not list(check_starts_inside(build.scenario([ac], [area])))


def test_destination_outside(build: Builder) -> None:
    ac = build.aircraft("AC1", (0, 0), destination_km=(1000, 0))
    area = build.area("F1", (1000, 41), 40)
    assert not list(check_destination_inside(build.scenario([ac], [area])))


def test_aircraft_start_too_close(build: Builder) -> None:
    ac1 = build.aircraft("AC1", (0, 0))
    ac2 = build.aircraft("AC2", (3, 4))
    ac3 = build.aircraft("AC3", (100, 0))
    [found] = check_close_start(build.scenario([ac1, ac2, ac3]))
    assert (found.code, found.severity) == ("W206", Severity.WARNING)
    assert found.message == (
        "AC1 and AC2 start 5.00 km apart, closer than the separation minimum 9.26 km"
    )
    assert found.span == ac2.spans["position"]


def test_aircraft_exactly_at_the_minimum(build: Builder) -> None:
    ac1 = build.aircraft("AC1", (0, 0))
    ac2 = build.aircraft("AC2", (9.26, 0))
    assert not list(check_close_start(build.scenario([ac1, ac2])))


def test_too_many_aircraft_skip_the_pairwise_check(build: Builder) -> None:
    crowd = [build.aircraft(f"AC{i}", (i * 0.1, 0)) for i in range(MAX_AIRCRAFT + 1)]
    assert not list(check_close_start(build.scenario(crowd)))


def test_initial_speed_outside_a_layer(build: Builder) -> None:
    ac = build.aircraft("AC1", speed_mps=250)
    slow = build.layer("slow", 60, 4, speed_mps=(180, 200), accel_mps2=(-0.1, 0.1))
    controllers = [build.single("a", slow), build.single("b", slow)]
    [found] = check_speed_bounds(build.scenario([ac], [], controllers))
    assert (found.code, found.severity) == ("W207", Severity.WARNING)
    assert found.message == (
        "the initial speed 250 m/s of AC1 is outside the speed bounds 180 .. 200 m/s of layer slow"
    )
    assert found.span == ac.spans["speed"]
    assert found.notes == (
        "at 0.1 m/s² it takes 500.0 s to reach the bounds, more than the 60 s period: "
        "the first solves are infeasible",
        "in controllers a, b",
    )


def test_initial_speed_with_fixed_speed_layer(build: Builder) -> None:
    ac = build.aircraft("AC1", speed_mps=180)
    fixed = build.layer("fixed", 60, 4, speed_mps=200)
    [found] = check_speed_bounds(build.scenario([ac], [], [build.single("a", fixed)]))
    assert "outside the speed bounds 200 m/s of layer fixed" in found.message
    assert "cannot raise the speed at all" in found.notes[0]


def test_initial_speed_recoverable_within_a_period_has_no_note(build: Builder) -> None:
    ac = build.aircraft("AC1", speed_mps=201)
    layer = build.layer("l", 60, 4, speed_mps=(180, 200), accel_mps2=(-0.1, 0.1))
    [found] = check_speed_bounds(build.scenario([ac], [], [build.single("a", layer)]))
    assert found.notes == ("in controller a",)


def test_initial_speed_within_every_layer(build: Builder) -> None:
    ac = build.aircraft("AC1", speed_mps=200)
    rough = build.layer("rough", 300, 6, speed_mps=(180, 200))
    detailed = build.layer("detailed", 60, 10, speed_mps=(180, 220))
    blc = build.bilevel("blc", rough, detailed, radius_km=7.65)
    assert not list(check_speed_bounds(build.scenario([ac], [], [blc])))


def test_initial_speed_checked_per_layer_of_a_bilevel_controller(build: Builder) -> None:
    ac = build.aircraft("AC1", speed_mps=210)
    rough = build.layer("rough", 300, 6, speed_mps=(180, 200))
    detailed = build.layer("detailed", 60, 10, speed_mps=(180, 220))
    blc = build.bilevel("blc", rough, detailed, radius_km=7.65)
    [found] = check_speed_bounds(build.scenario([ac], [], [blc]))
    assert "layer rough" in found.message


def test_aircraft_start_closer_than_a_layers_own_minimum(build: Builder) -> None:
    ac1 = build.aircraft("AC1", (0, 0))
    ac2 = build.aircraft("AC2", (15, 0))
    wide = dataclasses.replace(build.layer("wide", 30, 8, separation=True), separation_m=29_000.0)
    narrow = dataclasses.replace(
        build.layer("narrow", 30, 8, separation=True), separation_m=12_000.0
    )
    scenario = build.scenario(
        [ac1, ac2], [], [build.single("w", wide, 2), build.single("n", narrow, 2)]
    )
    [found] = check_close_start(scenario)
    assert found.message == (
        "AC1 and AC2 start 15.0 km apart, closer than the 29.0 km that layer wide keeps: its "
        "first solves cannot meet it and relax it (elastic mode)"
    )
    assert (
        found.hint == "start AC2 at least 29.0 km from AC1, or lower the separation of layer wide"
    )
