"""Scenario 4 (thesis sc. 4): the c_r sweep. The thesis's U-shaped compute curve (fig. 27) is not
tested: with this project's SQP every solve takes a few milliseconds, whatever its horizon, and the
compute of BLC is about SL-AC's at every c_r (measured by hand on the full example). What is
tested: the file's `blc-60` … `blc-300` have Table VI's horizons, and every one of them stays within
eq. 28's bound for the local period c_d = 30 s and reaches its destination.

Variant: the destination at 700 km instead of 1500 km (the first two forbidden areas are still on
the way), 65 min.
"""

from __future__ import annotations

import pytest

from atcctl.model.scenario import BiLevel, SingleLevel
from atcctl.sim.run import RunResult
from tests.findings.variants import controller, eq28, eq28_bound, fly, variant

EXAMPLE = "scenario4_compute.atc"
# Table VI: c_r (s) → N_r, N_d
TABLE_VI = {60: (30, 4), 90: (20, 6), 120: (15, 8), 150: (12, 10), 180: (10, 12), 300: (6, 20)}
SWEEP = {c_r: "blc" if c_r == 120 else f"blc-{c_r}" for c_r in TABLE_VI}


@pytest.fixture(scope="module")
def runs() -> dict[str, RunResult]:
    scenario = variant(
        EXAMPLE,
        ("duration    2.5 h", "duration    65 min"),
        ("destination (1500, 0) km", "destination (700, 0) km"),
    )
    return {name: fly(scenario, name) for name in SWEEP.values()}


def test_the_sweep_has_table_vi_s_horizons() -> None:
    scenario = variant(EXAMPLE)
    for c_r, (n_r, n_d) in TABLE_VI.items():
        spec = controller(scenario, SWEEP[c_r])
        assert isinstance(spec, BiLevel)
        assert spec.global_layer.period_s == c_r
        assert (spec.global_layer.horizon, spec.local_layer.horizon) == (n_r, n_d), c_r
        assert spec.local_layer.period_s == 30.0
        assert spec.setpoints.every_ms == c_r * 1000
    sl_ac = controller(scenario, "sl-ac")
    assert isinstance(sl_ac, SingleLevel)
    assert (sl_ac.layer.period_s, sl_ac.layer.horizon) == (30.0, 60)  # 30 min look-ahead


def test_every_blc_stays_within_eq28_for_the_local_period(runs: dict[str, RunResult]) -> None:
    for name, result in runs.items():
        spec = result.controller
        assert isinstance(spec, BiLevel)
        bound = eq28_bound(result.scenario, spec.local_layer)
        assert bound == pytest.approx(eq28(75e3, 200.0, 30.0))  # 60 m
        assert result.metrics.intrusions, name  # the areas are met: the bound is at stake
        assert result.metrics.max_intrusion_m <= bound, name


def test_every_blc_reaches_its_destination(runs: dict[str, RunResult]) -> None:
    missed = [name for name, r in runs.items() if r.metrics.aircraft[0].arrival_time_s is None]
    assert missed == []
