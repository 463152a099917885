"""The findings' measures on hand-made logs whose answers are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.io.mcap_log import LoggedRun
from atcctl.model.records import Plan, SetpointUpdate
from atcctl.report.measures import (
    bow,
    farthest_from_setpoints,
    level_disagreement,
    turn_reversals,
    turning_deg,
    y_at_x,
)

STEP_MS = 10_000


def logged(
    xy: list[tuple[float, float]],
    inputs: list[tuple[float, float]] | None = None,
    plans: list[Plan] | None = None,
    setpoints: list[SetpointUpdate] | None = None,
) -> LoggedRun:
    """One aircraft at positions ``xy`` (m), one every 10 s, with these inputs (α, β)."""
    n = len(xy)
    states = np.zeros((n, 1, 4))
    states[:, 0, :2] = xy
    applied = np.zeros((n, 1, 2)) if inputs is None else np.array(inputs, dtype=float)[:, None]
    return LoggedRun(
        source="", path="t.atc", overrides=(), controller="blc", derived_from=None, layers=(),
        model={}, plant_times_ms=np.arange(n) * STEP_MS, names=["AC1"], states=states,
        inputs=applied, plans=plans or [], setpoints=setpoints or [], solves=[], events=[],
        metrics=None, complete=True,
    )  # fmt: skip


def update(times_ms: list[int], positions: list[list[float]]) -> SetpointUpdate:
    """One aircraft's setpoints at these times."""
    return SetpointUpdate(0, ("AC1",), tuple(times_ms), np.array([positions]), 2000.0)


def test_bow_of_an_arc_is_its_sagitta_and_the_setpoints_offset() -> None:
    # a 10 km arc of a 100 km circle: its sagitta from the chord is R(1 − cos(θ/2))
    radius, angles = 100e3, np.linspace(-0.05, 0.05, 11)
    xy = [(radius * math.sin(a), radius * math.cos(a) - radius) for a in angles]
    setpoints = [update([20_000, 50_000], [[0.0, 300.0], [0.0, -50.0]])]
    path_bow, asked = bow(logged(xy, setpoints=setpoints), 0, 100_000)
    assert path_bow == pytest.approx(radius * (1 - math.cos(0.05)), rel=1e-9)
    # the chord lies at y = R(cos 0.05 − 1); the setpoint at y = 300 m is furthest from it
    assert asked == pytest.approx(300.0 - radius * (math.cos(0.05) - 1.0), rel=1e-9)
    straight = [(1000.0 * k, 0.0) for k in range(11)]
    assert bow(logged(straight, setpoints=setpoints), 0, 100_000)[0] == pytest.approx(0.0)
    with pytest.raises(ValueError, match="no plant path or no setpoints"):
        bow(logged(straight), 0, 100_000)


def test_the_latest_setpoint_update_is_the_one_in_force() -> None:
    straight = [(1000.0 * k, 0.0) for k in range(5)]
    setpoints = [
        update([20_000], [[2000.0, 900.0]]),
        update([20_000], [[2000.0, 40.0]]),  # a later update, same time
    ]
    run = logged(straight, setpoints=setpoints)
    assert farthest_from_setpoints(run) == pytest.approx(40.0)
    assert bow(run, 0, 40_000)[1] == pytest.approx(40.0)
    with pytest.raises(ValueError, match="no setpoint was reached"):
        farthest_from_setpoints(logged(straight))


def plan(t_ms: int, accel: float) -> Plan:
    return Plan(
        t_ms, "rough", "global", 20_000, ("AC1",), np.zeros((1, 2, 4)), np.array([[[accel, 0.0]]])
    )


def test_level_disagreement_counts_the_periods_the_local_layer_did_not_follow() -> None:
    # global periods of 20 s: [0, 20) asks −0.05 and gets −0.04 (followed); [20, 40) asks −0.05
    # and gets 0 (not); [40, 60) asks nothing; the last plan starts no full period
    inputs = [(-0.04, 0.0), (-0.04, 0.0), (0.0, 0.0), (0.0, 0.0), (0.02, 0.0), (0.02, 0.0), (0, 0)]
    plans = [plan(0, -0.05), plan(20_000, -0.05), plan(40_000, 0.0), plan(60_000, 0.3)]
    run = logged([(0.0, 0.0)] * 7, inputs=inputs, plans=plans)
    assert level_disagreement(run) == (1, 2)
    assert level_disagreement(run, asked_mps2=0.06) == (0, 0)


def test_turning_and_reversals() -> None:
    beta = math.radians(0.1)
    inputs = [(0.0, beta), (0.0, beta), (0.0, -beta), (0.0, 0.0), (0.0, beta), (0.0, 0.0)]
    run = logged([(0.0, 0.0)] * 6, inputs=inputs)
    assert turning_deg(run) == pytest.approx(0.1 * 10 * 4)  # four 10 s steps at 0.1 deg/s
    assert turn_reversals(run) == 2  # right, left, right (the straight step does not count)


def test_y_where_the_path_crosses_x() -> None:
    run = logged([(0.0, 0.0), (1000.0, 100.0), (2000.0, 300.0)])
    assert y_at_x(run, 0, 1500.0) == pytest.approx(200.0)
    assert y_at_x(run, 0, 5000.0) is None
