"""Shortened or coarsened versions of the example scenarios, and measures of their runs.

A variant is the example file's own text with a few exact edits, so the tests follow the examples
as they change. Cutting only the duration keeps the run an exact prefix of the full example's run
(no controller knows the duration): what happens before the cut is the full example's, to the bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from atcctl.lang.compile import compile_source
from atcctl.model.resolve import derive_controller, flying_layer
from atcctl.model.results import RunMetrics
from atcctl.model.scenario import Controller, Layer, Scenario
from atcctl.sim.run import RunResult, run
from tests.conftest import EXAMPLES

Array = NDArray[np.float64]


def variant(example: str, *edits: tuple[str, str]) -> Scenario:
    """The example with each ``(old, new)`` edit made; each ``old`` must occur exactly once."""
    source = (EXAMPLES / example).read_text()
    for old, new in edits:
        count = source.count(old)
        assert count == 1, f"{example}: {old!r} occurs {count} times, expected once"
        source = source.replace(old, new)
    compiled = compile_source(source, example)
    assert compiled.scenario is not None, [d.message for d in compiled.diagnostics]
    return compiled.scenario


def controller(scenario: Scenario, name: str) -> Controller:
    spec = derive_controller(scenario, name)
    assert spec is not None, f"no controller {name!r} in {scenario.path}"
    return spec


def fly(scenario: Scenario, name: str, log: Path | None = None) -> RunResult:
    return run(scenario, controller(scenario, name), log_path=log)


def eq28(radius_m: float, speed_mps: float, period_s: float) -> float:
    """Eq. 28: how deep the chord between two samples outside a circle can cut into it."""
    half_chord = speed_mps * period_s / 2.0
    return radius_m - math.sqrt(radius_m**2 - half_chord**2)


def plant_layer(spec: Controller) -> Layer:
    """The layer whose inputs the plant flies: the local one of a bi-level controller."""
    layer = flying_layer(spec)
    assert layer is not None, f"{spec.name} has no layers"
    return layer


def eq28_bound(scenario: Scenario, layer: Layer) -> float:
    """Eq. 28 for ``layer`` at its top speed, for the scenario's largest forbidden area."""
    radius = max(area.radius_m for area in scenario.forbidden)
    return eq28(radius, layer.speed.high, layer.period_s)


def sign_changes(values: Array, threshold: float) -> int:
    """How often ``values`` change sign, ignoring those within ``threshold`` of zero (and NaN)."""
    signs = np.sign(values[np.abs(values) > threshold])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def turned_rad(result: RunResult, aircraft: int) -> float:
    """The plant's total heading change ∫|β| dt: how much the path curves."""
    dt = np.diff(result.path.times_ms) / 1000.0
    beta = result.path.inputs[:-1, aircraft, 1]
    return float(np.nansum(np.abs(beta) * dt))


def sample_index(result: RunResult) -> dict[int, int]:
    """Plant sample index by time (ms)."""
    return {int(t): k for k, t in enumerate(result.path.times_ms)}


def y_extent_m(scenario: Scenario) -> float:
    """How far from y = 0 the forbidden areas reach."""
    return max(abs(area.center.y) + area.radius_m for area in scenario.forbidden)


def min_separation(metrics: RunMetrics) -> float:
    """The smallest separation of a run of two or more aircraft."""
    assert metrics.min_separation_m is not None
    return metrics.min_separation_m
