"""The generated examples (encounter.atc, circle.atc, traffic.atc): their straight flights conflict
where the generators put the conflict, the head-on example's controllers resolve it as they do
there (separation on both levels keeps about δ, on the global level only it is lost), and a
generated scenario flies exactly as its expansion into plain aircraft does.

Variants: the first 8 min (the encounter and the circle meet at 300 s), and 3 min of the traffic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.lang.compile import compile_source
from atcctl.lang.expand import expand_source
from atcctl.model.scenario import Aircraft, Scenario
from atcctl.sim.run import RunResult
from tests.conftest import EXAMPLES
from tests.findings.variants import fly, min_separation, variant

MEETING = ("duration    12 min", "duration    8 min")


def at(a: Aircraft, t: float) -> np.ndarray:
    """The unresolved straight flight at ``t`` s."""
    u = np.array([math.sin(a.heading_rad), math.cos(a.heading_rad)])
    p: np.ndarray = np.array([a.position.x, a.position.y]) + a.speed_mps * u * t
    return p


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str], tuple[Scenario, RunResult]]:
    out = {}
    for example in ("encounter.atc", "circle.atc"):
        scenario = variant(example, MEETING)
        for name in ("blc", "blc-sep"):
            out[(example, name)] = (scenario, fly(scenario, name))
    return out


@pytest.mark.parametrize("example", ["encounter.atc", "circle.atc"])
def test_the_straight_flights_collide_at_the_centre_at_300_s(example: str) -> None:
    scenario = variant(example, MEETING)
    for a in scenario.aircraft:
        np.testing.assert_allclose(at(a, 300.0), [0.0, 0.0], atol=1e-6)


@pytest.mark.parametrize("example", ["encounter.atc", "circle.atc"])
def test_separation_on_both_levels_resolves_what_the_global_level_alone_does_not(
    example: str, runs: dict[tuple[str, str], tuple[Scenario, RunResult]]
) -> None:
    scenario, blc = runs[(example, "blc")]
    _, blc_sep = runs[(example, "blc-sep")]
    delta = scenario.settings.separation_m
    # scenario 7's finding: the decentralised local layers lose separation (eq. 33) ...
    assert min_separation(blc.metrics) < delta - 1000.0
    # ... scenario 8's: with separation on both levels it holds, and with `separation on`'s
    # margin on the local layer (eq. 34) between the samples too
    assert min_separation(blc_sep.metrics) >= delta - 1e-3


def test_a_generated_scenario_flies_as_its_expansion() -> None:
    source = (
        (EXAMPLES / "traffic.atc").read_text().replace("duration    25 min", "duration    3 min")
    )
    expansion = expand_source(source, "traffic.atc")
    assert expansion.text is not None
    plain = compile_source(expansion.text, "traffic.expanded.atc").scenario
    generated = compile_source(source, "traffic.atc").scenario
    assert plain is not None and generated is not None and len(plain.forbidden) == 2
    a, b = fly(generated, "blc"), fly(plain, "blc")
    assert a.path.names == b.path.names
    assert np.array_equal(a.path.states, b.path.states, equal_nan=True)
    assert np.array_equal(a.path.inputs, b.path.inputs, equal_nan=True)


# --- the rules of the air's tie-break (sqp._give_way) ----------------------------------------

SYMMETRIC_60 = (
    ("duration    12 min", "duration    25 min"),
    ("angle             90 deg", "angle             60 deg"),
    ("time_to_conflict  5 min", "time_to_conflict  8 min"),
)


def crossing_times(result: RunResult) -> tuple[float, float]:
    """When each of the two aircraft reached the point where their flown paths cross (s)."""
    p = result.path.states[:, :, :2]
    t = result.path.times_ms / 1000.0
    best = (math.inf, 0, 0)
    for k in range(t.size):  # the closest pair of samples of the two paths
        if np.isnan(p[k, 0, 0]):
            continue
        d = np.linalg.norm(p[:, 1] - p[k, 0], axis=1)
        m = int(np.nanargmin(d))
        if d[m] < best[0]:
            best = (float(d[m]), k, m)
    assert best[0] < 1000.0, "the flown paths do not cross"
    return float(t[best[1]]), float(t[best[2]])


@pytest.mark.parametrize("name", ["sl-ac", "blc-sep"])
def test_a_mirror_symmetric_crossing_resolves_with_one_aircraft_passing_behind(name: str) -> None:
    """60° converging, mirror-symmetric: pair1 (heading 90°) is on pair2's right (heading
    150°, coming from the north-west), so pair2 gives way and passes behind pair1. Without the
    tie-break both turned toward the other's heading, flew side by side and crossed only near
    their destinations (sl-ac +12 % of path; blc-sep had one aircraft not arrived)."""
    scenario = variant("encounter.atc", *SYMMETRIC_60)
    result = fly(scenario, name)
    metrics = result.metrics
    assert all(a.arrival_time_s is not None for a in metrics.aircraft)
    extra = sum(a.extra_path_m or 0.0 for a in metrics.aircraft)
    direct = sum(a.direct_m or 0.0 for a in metrics.aircraft)
    assert extra < 0.015 * direct
    stands_on, gives_way = crossing_times(result)
    assert gives_way > stands_on + 10.0  # pair2 crosses pair1's path after pair1 has passed
    # and safe by default: `separation on` holds δ on the flown path (eq. 34's margin on the
    # layer that flies the aircraft), without wasting airspace
    delta = scenario.settings.separation_m
    assert not metrics.los_events
    assert metrics.min_separation_m is not None and metrics.min_separation_m <= 1.1 * delta


def test_right_of_way_off_leaves_the_symmetric_solution() -> None:
    """The same encounter with the tie-break off (every layer extends `rough`): sl-ac's two
    aircraft fly side by side and cross late, for over 10 % of extra path."""
    off = ("    separation on\n}", "    separation on\n    right_of_way off\n}")
    scenario = variant("encounter.atc", *SYMMETRIC_60, off)
    metrics = fly(scenario, "sl-ac").metrics
    extra = sum(a.extra_path_m or 0.0 for a in metrics.aircraft)
    direct = sum(a.direct_m or 0.0 for a in metrics.aircraft)
    assert extra > 0.10 * direct
