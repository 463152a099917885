"""Scenario 2 (thesis sc. 2): BL-DC with W_f = 0 and effort weights follows the global plan without
oscillating. `blc-wf`, the same BLC with the local layer pulling toward the destination instead, is
the contrast (thesis Figs. 15–16), and shows that the measures below do see an oscillation.

Variant: the first 40 min (an exact prefix of the full run: past the first forbidden area, which
spans x = 300–400 km), at a plant step of 5 s instead of 1 s.

Measures, on the plant: the turn rate β and the acceleration α change sign at most twice per
forbidden area met (turn away and back); the plant is within r_s of every setpoint at its time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.io.mcap_log import LoggedRun, read_log
from atcctl.model.scenario import BiLevel, Scenario
from atcctl.report.measures import setpoint_distances
from atcctl.sim.run import RunResult
from tests.findings.variants import fly, sign_changes, turned_rad, variant

EXAMPLE = "scenario2_weights.atc"
TURN_THRESHOLD = math.radians(0.05)  # rad/s: smaller turn rates are flying straight
ACCEL_THRESHOLD = 0.01  # m/s²


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(
        EXAMPLE,
        ("duration    2.5 h", "duration    40 min"),
        ("step        1 s", "step        5 s"),
    )


@pytest.fixture(scope="module")
def runs(
    scenario: Scenario, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, tuple[RunResult, LoggedRun]]:
    out = {}
    for name in ("blc", "blc-wf"):
        log = tmp_path_factory.mktemp("scenario2") / f"{name}.mcap"
        out[name] = (fly(scenario, name, log), read_log(log))
    return out


def areas_met(scenario: Scenario, result: RunResult) -> int:
    """Forbidden areas whose near edge the aircraft has reached."""
    x = float(np.nanmax(result.path.states[:, 0, 0]))
    return sum(area.center.x - area.radius_m < x for area in scenario.forbidden)


def oscillation(result: RunResult) -> tuple[int, int]:
    """Sign changes of the plant's turn rate and acceleration."""
    inputs = result.path.inputs[:, 0]
    return sign_changes(inputs[:, 1], TURN_THRESHOLD), sign_changes(inputs[:, 0], ACCEL_THRESHOLD)


def test_the_variant_meets_the_first_forbidden_area(
    scenario: Scenario, runs: dict[str, tuple[RunResult, LoggedRun]]
) -> None:
    result, _ = runs["blc"]
    assert areas_met(scenario, result) == 1
    assert float(np.nanmax(result.path.states[:, 0, 0])) > 400e3  # past it
    spec = result.controller
    assert isinstance(spec, BiLevel)
    assert spec.local_layer.weights.destination == 0.0
    assert spec.local_layer.weights.accel > 0 and spec.local_layer.weights.turn > 0


def test_bl_dc_with_effort_weights_does_not_oscillate(
    scenario: Scenario, runs: dict[str, tuple[RunResult, LoggedRun]]
) -> None:
    result, _ = runs["blc"]
    turns, accels = oscillation(result)
    limit = 2 * areas_met(scenario, result)
    assert turns <= limit
    assert accels <= limit


def test_bl_dc_with_effort_weights_follows_the_global_plan(
    runs: dict[str, tuple[RunResult, LoggedRun]],
) -> None:
    result, logged = runs["blc"]
    spec = result.controller
    assert isinstance(spec, BiLevel)
    # every setpoint as last published (setpoints are published before their time)
    distances = setpoint_distances(logged)
    assert len(distances) >= 20
    assert max(distances) <= spec.setpoints.radius_m + 1.0


def test_the_contrast_blc_wf_does_oscillate(
    scenario: Scenario, runs: dict[str, tuple[RunResult, LoggedRun]]
) -> None:
    blc, _ = runs["blc"]
    wf, _ = runs["blc-wf"]
    turns, accels = oscillation(wf)
    limit = 2 * areas_met(scenario, wf)
    assert turns > 2 * limit
    assert accels > 2 * limit
    assert turned_rad(wf, 0) > 4 * turned_rad(blc, 0)
