"""Scenarios 7 and 8 (thesis): head-on, no forbidden area. BLC without separation on its local layer
loses separation (scenario 7); with it (`blc-sep`) it keeps it (scenario 8); the exactly symmetric
start resolves by both aircraft turning right. Measured between samples, blc-sep comes 1.6 m short
(a strict xfail below): its local layer keeps δ only at its 10 s samples, and eq. 32 allows a dip
between them. Two ways to keep it there: `blc-sep-margin`, the thesis's remedy, whose local layer
keeps eq. 34's √(δ² + (v·c_d)²) = 9.47 km, widened by the arcs' bow, at its samples
(`separation 9.52 km`); and
`blc-sep-cpa`, whose local layer also keeps δ at each interval's closest point of approach
(`closest_approach on`, not a thesis setting). With eq. 34's margin on the global layer instead
(`blc-margin`, 14.6 km), scenario 7's decentralised BLC keeps separation too.

Variant: the first 8 min (an exact prefix of the full run); the aircraft meet at about 350 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from atcctl.model.scenario import Scenario
from atcctl.sim.run import RunResult
from tests.findings.variants import fly, min_separation, variant

EXAMPLE = "head_on.atc"
NAMES = ("blc", "blc-sep", "blc-sep-cpa", "blc-sep-margin", "blc-margin")


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(EXAMPLE, ("duration    15 min", "duration    8 min"))


@pytest.fixture(scope="module")
def runs(scenario: Scenario) -> dict[str, RunResult]:
    return {name: fly(scenario, name) for name in NAMES}


def test_scenario7_blc_without_local_separation_loses_it(
    scenario: Scenario, runs: dict[str, RunResult]
) -> None:
    metrics = runs["blc"].metrics
    assert metrics.los_events
    assert min_separation(metrics) < scenario.settings.separation_m  # 9.26 km


@pytest.mark.xfail(
    strict=True,
    reason=(
        "blc-sep comes 1.6 m short: minimum 9258.4 m (5 nm = 9260 m) for about 1 s just before "
        "350 s, between the local layer's 10 s samples (SL-AC likewise: 9253.9 m)"
    ),
)
def test_scenario8_blc_with_local_separation_keeps_it(
    scenario: Scenario, runs: dict[str, RunResult]
) -> None:
    metrics = runs["blc-sep"].metrics
    assert metrics.los_events == ()
    assert min_separation(metrics) >= scenario.settings.separation_m


@pytest.mark.parametrize("name", ["blc-sep-margin", "blc-sep-cpa", "blc-margin"])
def test_separation_kept_between_samples(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    metrics = runs[name].metrics
    assert metrics.los_events == ()
    assert min_separation(metrics) >= scenario.settings.separation_m


def test_eq34s_margin_costs_no_more_airspace_than_it_asks(
    scenario: Scenario, runs: dict[str, RunResult]
) -> None:
    """The local plans keep 9.52 km at their samples: the plant's minimum lies between 5 nm and
    that margin (the aircraft do not pass further apart than the margin asks)."""
    smallest = min_separation(runs["blc-sep-margin"].metrics)
    assert scenario.settings.separation_m <= smallest <= 9520.0 + 50.0


def test_scenario8_local_separation_restores_separation_but_for_a_metre_or_two(
    scenario: Scenario, runs: dict[str, RunResult]
) -> None:
    """What does hold: local separation lifts the minimum from under half of 5 nm to within 0.1 %
    of it, and any shortfall lasts no longer than a plant step."""
    separation = scenario.settings.separation_m
    assert min_separation(runs["blc"].metrics) < 0.5 * separation
    metrics = runs["blc-sep"].metrics
    assert min_separation(metrics) >= 0.999 * separation
    for event in metrics.los_events:
        assert event.end_s - event.start_s <= scenario.settings.step_s


@pytest.mark.parametrize("name", NAMES)
def test_the_symmetric_start_resolves_by_both_turning_right(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    ac1, ac2 = scenario.aircraft
    assert (ac1.position.y, ac2.position.y) == (0.0, 0.0)
    assert ac1.destination.x == ac2.position.x and ac2.destination.x == ac1.position.x
    y = runs[name].path.states[:, :, 1]
    # AC1 flies east: its right is south (y < 0); AC2 flies west: its right is north
    assert np.nanmax(y[:, 0]) <= 1.0 and np.nanmin(y[:, 1]) >= -1.0
    xy = runs[name].path.states[:, :, :2]
    closest = int(np.nanargmin(np.linalg.norm(xy[:, 0] - xy[:, 1], axis=1)))
    assert y[closest, 0] < -1000.0 and y[closest, 1] > 1000.0
    # and the two resolve it as mirror images
    np.testing.assert_allclose(y[:, 0], -y[:, 1], atol=1.0)
