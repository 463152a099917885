"""Scenario 5 (thesis sc. 5): two aircraft head-on toward a 2 km gap between two forbidden areas.
BLC and SL-AC keep separation, because their (centralised) layer sends one aircraft around the
areas; SL-DC alone, whose aircraft do not know each other, loses it.

Variant: the first 20 min (an exact prefix of the full run). The aircraft meet at the gap at about
350 s; going around takes an aircraft past |y| = 61 km well before 20 min.

"Goes around": the aircraft's path reaches further from y = 0 than the areas do (61 km); the other
one takes the gap.
"""

from __future__ import annotations

import numpy as np
import pytest

from atcctl.model.scenario import Scenario
from atcctl.sim.run import RunResult
from tests.findings.variants import fly, min_separation, variant, y_extent_m

EXAMPLE = "scenario5_two_aircraft.atc"
NAMES = ("blc", "sl-ac", "sl-dc")


# measured on this variant and on the full example alike (the variant is a prefix of it)
@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(EXAMPLE, ("duration    45 min", "duration    20 min"))


@pytest.fixture(scope="module")
def runs(scenario: Scenario) -> dict[str, RunResult]:
    return {name: fly(scenario, name) for name in NAMES}


def test_the_gap_is_too_narrow_for_two(scenario: Scenario) -> None:
    north, south = scenario.forbidden
    gap = north.center.distance_to(south.center) - north.radius_m - south.radius_m
    assert gap == pytest.approx(2e3)
    assert gap < scenario.settings.separation_m


def test_sl_dc_loses_separation(scenario: Scenario, runs: dict[str, RunResult]) -> None:
    metrics = runs["sl-dc"].metrics
    assert metrics.los_events
    assert min_separation(metrics) < scenario.settings.separation_m


@pytest.mark.parametrize("name", ["blc", "sl-ac"])
def test_blc_and_sl_ac_keep_separation(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    metrics = runs[name].metrics
    assert metrics.los_events == ()
    assert min_separation(metrics) >= scenario.settings.separation_m


@pytest.mark.parametrize("name", ["blc", "sl-ac"])
def test_one_aircraft_goes_around(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    y = runs[name].path.states[:, :, 1]
    farthest = np.nanmax(np.abs(y), axis=0)
    # going around, the path hugs the far side of an area: it reaches the areas' extent (to
    # within the 0.1 km a hugging path may stay short of it), the other stays in the gap
    assert sorted(farthest > y_extent_m(scenario) - 100.0) == [False, True]
    assert min(farthest) < 2_000.0
