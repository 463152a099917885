"""Scenario 6 (thesis sc. 6): four aircraft from the four compass points around one forbidden area.
BLC and SL-AC keep them separated and out of the area, within eq. 28's bound. Measured between
samples, the thesis's configurations with a 5 nm constraint lose separation (strict xfails below),
as the thesis's own analysis predicts (eqs. 31–33). With the thesis's remedy, eq. 34's margin
kept at the samples (`blc-margin`: the decentralised BLC, its global layer at 29 km;
`sl-ac-margin`: 11.37 km, eq. 34 with the arcs' bow), they keep it. So do the `-cpa` variants
(separation also at each interval's closest point of approach, not a thesis setting; blc-cpa's
local layer plans the four aircraft together).

Variant: the first 12 min (an exact prefix of the full run): every pair has met and every aircraft
is past the area by about 9 min (the full run's last loss of separation ends at 537 s).
"""

from __future__ import annotations

import pytest

from atcctl.model.scenario import Scenario
from atcctl.sim.metrics import BOUNDARY_M
from atcctl.sim.run import RunResult
from tests.findings.variants import eq28, eq28_bound, fly, min_separation, plant_layer, variant

EXAMPLE = "scenario6_four_aircraft.atc"
NAMES = ("blc", "sl-ac", "blc-margin", "sl-ac-margin", "blc-cpa", "sl-ac-cpa")

# measured on this variant and on the full example alike (the variant is a prefix of it)
SEPARATION = {
    "blc": (
        "BLC loses separation four times: AC2-AC4 782 m, AC1-AC2 717 m, AC3-AC4 960 m, "
        "AC1-AC3 1965 m (between 247 s and 524 s)"
    ),
    "sl-ac": (
        "SL-AC loses separation three times: AC2-AC4 9083 m, AC3-AC4 9236 m, AC1-AC4 8203 m "
        "(between 270 s and 510 s)"
    ),
}


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(EXAMPLE, ("duration    45 min", "duration    12 min"))


@pytest.fixture(scope="module")
def runs(scenario: Scenario) -> dict[str, RunResult]:
    return {name: fly(scenario, name) for name in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_no_intrusion_beyond_eq28(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    result = runs[name]
    assert len(result.path.names) == 4
    layer = plant_layer(result.controller)
    bound = eq28_bound(scenario, layer)
    assert bound == pytest.approx(eq28(25e3, 200.0, 30.0))  # 0.18 km
    assert result.metrics.max_intrusion_m <= bound


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=r)) for n, r in SEPARATION.items()]
    + ["blc-margin", "sl-ac-margin", "blc-cpa", "sl-ac-cpa"],
)
def test_no_loss_of_separation(scenario: Scenario, runs: dict[str, RunResult], name: str) -> None:
    metrics = runs[name].metrics
    assert metrics.los_events == ()
    # to the metrics' precision: blc-cpa keeps δ exactly, grazing it by 9 nm between samples
    assert min_separation(metrics) >= scenario.settings.separation_m - BOUNDARY_M
