"""Scenario 1 (thesis sc. 1): the level of detail. SL-RC cuts into the forbidden areas between
its 240 s samples; BLC and SL-AC, at 60 s, stay within eq. 28's bound; BLC's path is shorter than
SL-DC's.

Variant: the destination at 1200 km instead of 2500 km (both walls of circles, at 400 and 900 km,
are still on the way) and the plant step 5 s instead of 1 s (the plant flies exact arcs and the
metrics are taken on them, so the step changes no metric here).
"""

from __future__ import annotations

import numpy as np
import pytest

from atcctl.model.scenario import Scenario
from atcctl.sim.run import RunResult
from tests.findings.variants import eq28, eq28_bound, fly, plant_layer, sample_index, variant

EXAMPLE = "scenario1_static.atc"
NAMES = ("blc", "sl-ac", "sl-rc", "sl-dc")


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(
        EXAMPLE,
        ("duration    3 h", "duration    90 min"),
        ("step        1 s", "step        5 s"),
        ("destination (2500, 0) km", "destination (1200, 0) km"),
    )


@pytest.fixture(scope="module")
def runs(scenario: Scenario) -> dict[str, RunResult]:
    return {name: fly(scenario, name) for name in NAMES}


def test_eq28_gives_the_thesis_s_figures() -> None:
    assert eq28(50e3, 250.0, 240.0) == pytest.approx(10.0e3, abs=50.0)
    assert eq28(50e3, 250.0, 60.0) == pytest.approx(0.56e3, abs=10.0)


def test_every_controller_arrives(runs: dict[str, RunResult]) -> None:
    for name, result in runs.items():
        assert result.metrics.aircraft[0].arrival_time_s is not None, name


def test_sl_rc_cuts_into_the_areas_between_its_samples(
    scenario: Scenario, runs: dict[str, RunResult]
) -> None:
    result = runs["sl-rc"]
    layer = plant_layer(result.controller)
    bound = eq28_bound(scenario, layer)
    assert bound == pytest.approx(10.0e3, abs=50.0)
    assert 500.0 < result.metrics.max_intrusion_m <= bound
    # ... between its samples: at every 240 s sample the plant is outside every area
    index = sample_index(result)
    samples = [index[t] for t in range(0, int(result.path.times_ms[-1]) + 1, layer.period_ms)]
    xy = result.path.states[samples, 0, :2]
    for area in scenario.forbidden:
        depth = area.radius_m - np.hypot(xy[:, 0] - area.center.x, xy[:, 1] - area.center.y)
        assert np.nanmax(depth) < 1.0, area.name


@pytest.mark.parametrize("name", ["blc", "sl-ac"])
def test_blc_and_sl_ac_stay_within_eq28_for_60_s(
    scenario: Scenario, runs: dict[str, RunResult], name: str
) -> None:
    result = runs[name]
    layer = plant_layer(result.controller)
    assert layer.period_s == 60.0
    bound = eq28_bound(scenario, layer)
    assert bound == pytest.approx(0.566e3, abs=1.0)
    assert result.metrics.max_intrusion_m <= bound


def test_blc_s_path_is_shorter_than_sl_dc_s_and_close_to_sl_ac_s(
    runs: dict[str, RunResult],
) -> None:
    length = {name: r.metrics.aircraft[0].path_length_m for name, r in runs.items()}
    assert length["blc"] < length["sl-dc"]
    assert length["blc"] == pytest.approx(length["sl-ac"], rel=0.02)  # SCENARIOS.md
