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
    return np.array([a.position.x, a.position.y]) + a.speed_mps * u * t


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
    # ... scenario 8's: with separation on both levels it holds at the samples, and between
    # them it dips at most eq. 32's few metres
    assert min_separation(blc_sep.metrics) >= delta - 50.0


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
