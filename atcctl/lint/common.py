"""What several rule families need: how controllers use layers, eq. 28, and merging repeats."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

from atcctl.diagnostics import Diagnostic, Span
from atcctl.model.scenario import (
    BiLevel,
    ForbiddenArea,
    Layer,
    Reactive,
    Scenario,
    Setpoints,
    SingleLevel,
)

# Relative tolerance of every "exceeds" comparison: the thesis's own figures sit exactly on some
# bounds (scenario 1: x = r_s = 10 km), and rounding in unit conversion must not tip them over.
REL_TOL = 1e-9


def exceeds(value: float, limit: float) -> bool:
    """``value > limit``, ignoring differences at the level of floating-point noise."""
    return value > limit + REL_TOL * max(abs(limit), 1.0)


def first_span(*spans: Span | None) -> Span | None:
    return next((s for s in spans if s is not None), None)


@dataclass(frozen=True)
class LayerUse:
    """One layer as one controller of the file uses it (a layer shared by two controllers is
    used twice; its resolved horizon and separation may differ between the uses)."""

    controller: SingleLevel | BiLevel  # a reactive controller has no layers to use
    layer: Layer
    setpoints: Setpoints | None  # the controller's, for a bi-level controller's layers

    @property
    def controller_name(self) -> str:
        return self.controller.name


def layer_uses(scenario: Scenario) -> Iterator[LayerUse]:
    for controller in scenario.controllers:
        if isinstance(controller, Reactive):
            continue
        setpoints = controller.setpoints if isinstance(controller, BiLevel) else None
        for layer in controller.layers:
            yield LayerUse(controller, layer, setpoints)


def grouped(findings: Iterable[tuple[Diagnostic, str]]) -> list[Diagnostic]:
    """One diagnostic per distinct finding, with a note naming every controller that shares it.

    Rules that judge a layer word their message without the controller, so that a layer shared by
    several controllers is reported once.
    """
    users: dict[Diagnostic, list[str]] = {}
    for found, controller in findings:
        names = users.setdefault(found, [])
        if controller not in names:
            names.append(controller)
    out = []
    for found, names in users.items():
        plural = "s" if len(names) > 1 else ""
        note = f"in controller{plural} {', '.join(names)}"
        out.append(replace(found, notes=(*found.notes, note)))
    return out


def top_speed(layer: Layer) -> float:
    return max(layer.speed.high, 0.0)


def intrusion_bound(radius_m: float, speed_mps: float, period_s: float) -> float:
    """Eq. 28: the deepest a straight segment between two samples ``period_s`` apart can cut
    into a circle of ``radius_m`` at ``speed_mps``; the whole radius once the half-chord v·c/2
    reaches it (the circle then fits between two samples)."""
    half_chord = speed_mps * period_s / 2.0
    if half_chord >= radius_m:
        return radius_m
    # R − √(R² − b²), written without the cancellation that form suffers when b ≪ R.
    return half_chord**2 / (radius_m + math.sqrt(radius_m**2 - half_chord**2))


def worst_intrusion(
    areas: Iterable[ForbiddenArea], speed_mps: float, period_s: float
) -> tuple[float, ForbiddenArea] | None:
    """The largest eq. 28 intrusion over the areas, and the area it is for (the first of equals).

    Not always the smallest area: an area that fits between two samples is crossed by at most its
    own radius, so the worst is the one whose radius is nearest the half-chord.
    """
    worst: tuple[float, ForbiddenArea] | None = None
    for area in areas:
        x = intrusion_bound(area.radius_m, speed_mps, period_s)
        if worst is None or x > worst[0]:
            worst = (x, area)
    return worst


def period_for_intrusion(
    areas: Iterable[ForbiddenArea], speed_mps: float, allowed_m: float
) -> float:
    """The longest period (s) whose eq. 28 intrusion stays within ``allowed_m`` for every area;
    infinite if no period can exceed it (every area's radius is within ``allowed_m``)."""
    longest = math.inf
    if speed_mps <= 0:
        return longest
    for area in areas:
        if area.radius_m > allowed_m:
            half_chord = math.sqrt(allowed_m * (2.0 * area.radius_m - allowed_m))
            longest = min(longest, 2.0 * half_chord / speed_mps)
    return longest
