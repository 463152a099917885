"""Geometry: where the aircraft start and end, against the areas, each other and the layers.

Checks over aircraft are skipped when the file has more aircraft than E203 allows: the run cannot
be done anyway, and pairwise checks would grow with the square of the file.
"""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import REL_TOL, first_span, grouped, layer_uses
from atcctl.lint.rule import Rule, diagnostic
from atcctl.lint.structure import MAX_AIRCRAFT
from atcctl.model.scenario import Aircraft, ForbiddenArea, Layer, Scenario, Vec2

STARTS_INSIDE = CodeInfo(
    code="E204",
    name="starts-inside-area",
    severity=Severity.ERROR,
    summary="an aircraft starts inside a forbidden area",
    explanation=(
        "Every layer constrains the predicted positions to stay out of each forbidden circle "
        "(eq. 10: ‖p − c‖ ≥ R at every step). An aircraft that starts inside a circle makes "
        "every first step infeasible: the solver can only run in elastic mode and the metrics "
        "report an intrusion from time zero. Move the aircraft's position out of the area, or "
        "move or shrink the area."
    ),
)

DESTINATION_INSIDE = CodeInfo(
    code="E205",
    name="destination-inside-area",
    severity=Severity.ERROR,
    summary="an aircraft's destination is inside a forbidden area",
    explanation=(
        "The cost pulls each aircraft toward its destination (eq. 6) while eq. 10 keeps it out "
        "of every forbidden circle, so a destination inside a circle can never be reached: the "
        "aircraft circles the boundary and never arrives. Move the destination out of the area, "
        "or move or shrink the area."
    ),
)

CLOSE_START = CodeInfo(
    code="W206",
    name="close-start",
    severity=Severity.WARNING,
    summary="two aircraft start closer than the separation minimum",
    explanation=(
        "The scenario's `separation` is the minimum distance δ between any two aircraft "
        "(eq. 11). Two aircraft that start closer are in loss of separation from time zero: a "
        "layer with separation on starts infeasible, and the metrics count a loss-of-separation "
        "interval the controller could not have avoided. Move the aircraft apart, or lower the "
        "separation minimum if that is what the study means. Likewise for a layer that keeps a "
        "larger minimum of its own (`separation 29 km`): aircraft that start closer than it make "
        "its first solves infeasible, and the solver relaxes the constraint (elastic mode)."
    ),
)

SPEED_OUT_OF_BOUNDS = CodeInfo(
    code="W207",
    name="speed-out-of-bounds",
    severity=Severity.WARNING,
    summary="an aircraft's initial speed is outside a layer's speed bounds",
    explanation=(
        "A layer whose acceleration is free bounds the predicted speed at every step (eqs. 9 "
        "and 21). An aircraft whose initial speed lies outside the range must first accelerate "
        "into it; if its acceleration bound cannot do so within one period the layer's first "
        "solves are infeasible (elastic mode). With a fixed speed (accel 0) the bounds are no "
        "constraint: the aircraft keeps its initial speed, outside the range the layer and its "
        "lint rules assume (they use the range's top speed). Start the aircraft within the "
        "range, or widen the layer's speed bounds."
    ),
)


def _inside(point: Vec2, area: ForbiddenArea) -> tuple[float, float] | None:
    """(depth inside, distance to centre), if the point is inside by more than rounding."""
    distance = area.center.distance_to(point)
    depth = area.radius_m - distance
    return (depth, distance) if depth > REL_TOL * area.radius_m else None


def _area_note(area: ForbiddenArea) -> str:
    return f"forbidden area {area.name} is declared at {fmt.where(area.span)}"


def check_starts_inside(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) > MAX_AIRCRAFT:
        return
    for ac in scenario.aircraft:
        for area in scenario.forbidden:
            inside = _inside(ac.position, area)
            if inside is None:
                continue
            depth, distance = inside
            yield diagnostic(
                STARTS_INSIDE,
                f"{ac.name} starts {fmt.km(depth)} inside forbidden area {area.name} "
                f"({fmt.km(distance)} from its centre, radius {fmt.km(area.radius_m)})",
                first_span(ac.spans.get("position"), ac.span),
                f"start {ac.name} at least {fmt.km(area.radius_m)} from "
                f"{fmt.point_km(area.center)}, or move or shrink {area.name}",
                [_area_note(area)],
            )


def check_destination_inside(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) > MAX_AIRCRAFT:
        return
    for ac in scenario.aircraft:
        for area in scenario.forbidden:
            inside = _inside(ac.destination, area)
            if inside is None:
                continue
            depth, distance = inside
            yield diagnostic(
                DESTINATION_INSIDE,
                f"the destination of {ac.name} is {fmt.km(depth)} inside forbidden area "
                f"{area.name} ({fmt.km(distance)} from its centre, radius "
                f"{fmt.km(area.radius_m)}): it can never be reached",
                first_span(ac.spans.get("destination"), ac.span),
                f"put the destination at least {fmt.km(area.radius_m)} from "
                f"{fmt.point_km(area.center)}, or move or shrink {area.name}",
                [_area_note(area)],
            )


def check_close_start(scenario: Scenario) -> Iterator[Diagnostic]:
    aircraft = scenario.aircraft
    if len(aircraft) > MAX_AIRCRAFT:
        return
    minimum = scenario.settings.separation_m
    # layers that keep a larger minimum of their own (`separation 29 km`), by name
    margins = {
        use.layer.name: (use.layer.separation_m, use.layer)
        for use in layer_uses(scenario)
        if use.layer.separation and (use.layer.separation_m or 0.0) > minimum
    }
    for j, later in enumerate(aircraft):
        for earlier in aircraft[:j]:
            distance = earlier.position.distance_to(later.position)
            if minimum - distance <= REL_TOL * minimum:
                for name, (own, layer) in margins.items():
                    assert own is not None
                    if own - distance <= REL_TOL * own:
                        continue
                    yield diagnostic(
                        CLOSE_START,
                        f"{earlier.name} and {later.name} start {fmt.km(distance)} apart, closer "
                        f"than the {fmt.km(own)} that layer {name} keeps: its first solves "
                        "cannot meet it and relax it (elastic mode)",
                        first_span(later.spans.get("position"), later.span),
                        f"start {later.name} at least {fmt.km(own)} from {earlier.name}, or "
                        f"lower the separation of layer {name}",
                        [f"layer {name} sets it at {fmt.where(layer.span_of('separation'))}"],
                    )
                continue
            yield diagnostic(
                CLOSE_START,
                f"{earlier.name} and {later.name} start {fmt.km(distance)} apart, closer than "
                f"the separation minimum {fmt.km(minimum)}",
                first_span(later.spans.get("position"), later.span),
                f"start {later.name} at least {fmt.km(minimum)} from {earlier.name}",
                [f"{earlier.name} is declared at {fmt.where(earlier.span)}"],
            )


def _recovery_note(ac: Aircraft, layer: Layer) -> str | None:
    """Whether the layer can bring the speed into range by its first step, and if not, why."""
    v0, bounds = ac.speed_mps, layer.speed
    if v0 < bounds.low:
        gap, accel, direction = bounds.low - v0, layer.accel.high, "raise"
    else:
        gap, accel, direction = v0 - bounds.high, -layer.accel.low, "lower"
    if accel <= 0:
        return (
            f"the accel bounds {fmt.accel_range(layer.accel)} of layer {layer.name} cannot "
            f"{direction} the speed at all: every solve of the layer is infeasible"
        )
    needed_s = gap / accel
    if needed_s > layer.period_s:
        return (
            f"at {fmt.plain(accel)} m/s² it takes {fmt.seconds(needed_s)} to reach the bounds, "
            f"more than the {fmt.period(layer.period_ms)} period: the first solves are infeasible"
        )
    return None


def check_speed_bounds(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) > MAX_AIRCRAFT:
        return
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        for ac in scenario.aircraft:
            if layer.speed.contains(ac.speed_mps):
                continue
            note = _recovery_note(ac, layer)
            found = diagnostic(
                SPEED_OUT_OF_BOUNDS,
                f"the initial speed {fmt.speed(ac.speed_mps)} of {ac.name} is outside the speed "
                f"bounds {fmt.speed_range(layer.speed)} of layer {layer.name}",
                first_span(ac.spans.get("speed"), ac.span),
                f"start {ac.name} within {fmt.speed_range(layer.speed)}, or widen the speed "
                f"bounds of layer {layer.name}",
                [note] if note else [],
            )
            findings.append((found, use.controller_name))
    yield from grouped(findings)


RULES = (
    Rule(STARTS_INSIDE, check_starts_inside),
    Rule(DESTINATION_INSIDE, check_destination_inside),
    Rule(CLOSE_START, check_close_start),
    Rule(SPEED_OUT_OF_BOUNDS, check_speed_bounds),
)
