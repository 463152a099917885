from __future__ import annotations

from atcctl.diagnostics import Severity
from atcctl.lint.feedback import check_wider_local_bounds
from tests.lint.conftest import Builder


def test_scenario3_wider_local_speed_with_feedback(build: Builder) -> None:
    scenario = build.scenario3(local_speed=(180, 220))
    [found] = check_wider_local_bounds(scenario)
    assert (found.code, found.severity) == ("W240", Severity.WARNING)
    assert found.message == (
        "controller blc has feedback on, but local layer detailed has wider bounds than global "
        "layer rough: speed 180 .. 220 m/s against 180 .. 200 m/s"
    )
    assert found.span == scenario.bilevel_controllers()[0].setpoints.spans["feedback"]
    assert found.hint == (
        "narrow the speed bounds of layer detailed to those of layer rough, or turn feedback off"
    )


def test_same_bounds_with_feedback(build: Builder) -> None:
    assert not list(check_wider_local_bounds(build.scenario3()))


def test_wider_bounds_without_feedback(build: Builder) -> None:
    scenario = build.scenario3(local_speed=(180, 220), feedback=False)
    assert not list(check_wider_local_bounds(scenario))


def test_narrower_local_bounds_are_fine(build: Builder) -> None:
    assert not list(check_wider_local_bounds(build.scenario3(local_speed=(185, 195))))


def test_wider_turn_and_accel(build: Builder) -> None:
    rough = build.layer("rough", 300, 6, (180, 200), (-0.1, 0.1), (-0.25, 0.25))
    local = build.layer("local", 60, None, (180, 200), (-0.2, 0.1), (-0.5, 0.5))
    blc = build.bilevel("blc", rough, local, radius_km=7, feedback=True)
    [found] = check_wider_local_bounds(build.scenario([build.aircraft()], [], [blc]))
    assert found.message.endswith(
        "accel -0.2 .. 0.1 m/s² against ±0.1 m/s²; turn ±0.5 deg/s against ±0.25 deg/s"
    )
    assert found.hint is not None and found.hint.startswith("narrow the accel and turn bounds")
