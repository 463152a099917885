"""Level of detail: how deep a layer's straight segments between samples can cut into a forbidden
area (eq. 28, x = R − √(R² − (v·c/2)²)), for the layer's top speed and every area of the file."""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import (
    exceeds,
    first_span,
    grouped,
    layer_uses,
    period_for_intrusion,
    top_speed,
    worst_intrusion,
)
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import Role, Scenario

LARGE_INTRUSION_M = 1000.0
"""Our choice of a "large" eq. 28 intrusion for a layer that flies the aircraft itself (W221).

1 km sits between the thesis's two figures for R = 50 km at 250 m/s: 0.56 km at c = 60 s, which
the thesis accepts as the detailed level, and 10 km at c = 240 s, the rough level that cuts
through the areas."""

SETPOINTS_INSIDE = CodeInfo(
    code="W220",
    name="setpoints-may-fall-inside",
    severity=Severity.WARNING,
    summary="the global layer can cut deeper into an area than the setpoint radius",
    explanation=(
        "Between two samples the global layer's plan is a straight segment that can cut "
        "x = R − √(R² − (v·c_r/2)²) into a forbidden circle of radius R (eq. 28; x = R once "
        "v·c_r/2 ≥ R). A setpoint on such a segment can then lie x inside the area, and if x "
        "exceeds the setpoint radius r_s the whole setpoint circle is inside: the local layer "
        "has no feasible point (thesis fig. 6). The check uses the global layer's top speed and "
        "the worst area of the file; x equal to r_s is accepted, as in the thesis's scenario 1. "
        "Raise the setpoint radius to at least x, or shorten the global period."
    ),
)

COARSE_LAYER = CodeInfo(
    code="W221",
    name="coarse-layer",
    severity=Severity.WARNING,
    summary="a layer can cut deep into a forbidden area between its samples",
    explanation=(
        "A layer enforces the forbidden areas only at its samples (eq. 10); between two "
        "samples the path can cut up to x = R − √(R² − (v·c/2)²) into a circle of radius R "
        "(eq. 28), or cross it entirely once v·c/2 ≥ R. This warns when a layer that flies the "
        f"aircraft (single-level, or a bi-level controller's local layer) can intrude more than "
        f"{fmt.km(LARGE_INTRUSION_M)}, computed for the layer's top speed and the worst area of "
        "the file. This is the thesis's 'level of detail': scenario 1's SL-RC (240 s at "
        "250 m/s, R 50 km) can cut 10 km in, its SL-DC (60 s) only 0.56 km. Shorten the period "
        "(a longer horizon keeps the look-ahead), or use the layer as a bi-level controller's "
        "global layer."
    ),
)


def check_setpoints_inside(scenario: Scenario) -> Iterator[Diagnostic]:
    if not scenario.forbidden:
        return
    for blc in scenario.bilevel_controllers():
        g, sp = blc.global_layer, blc.setpoints
        v = top_speed(g)
        worst = worst_intrusion(scenario.forbidden, v, g.period_s)
        if worst is None or not exceeds(worst[0], sp.radius_m):
            continue
        x, area = worst
        longest = period_for_intrusion(scenario.forbidden, v, sp.radius_m)
        cut, radius = fmt.km_apart(x, sp.radius_m)
        yield diagnostic(
            SETPOINTS_INSIDE,
            f"controller {blc.name}: global layer {g.name} ({fmt.period(g.period_ms)} at up to "
            f"{fmt.speed(v)}) can cut {cut} into forbidden area {area.name} (radius "
            f"{fmt.km(area.radius_m)}, eq. 28), more than the setpoint radius "
            f"{radius}: a setpoint circle can fall wholly inside it",
            first_span(sp.spans.get("radius"), sp.span, blc.span),
            f"raise the setpoint radius to at least {fmt.km_ceil(x)}, or shorten the period of "
            f"layer {g.name} to at most {fmt.seconds_floor(longest)}",
        )


def check_coarse_layer(scenario: Scenario) -> Iterator[Diagnostic]:
    if not scenario.forbidden:
        return
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        if layer.role is Role.GLOBAL:
            continue  # its setpoints and the local layer absorb the intrusion (W220)
        v = top_speed(layer)
        worst = worst_intrusion(scenario.forbidden, v, layer.period_s)
        if worst is None or not exceeds(worst[0], LARGE_INTRUSION_M):
            continue
        x, area = worst
        longest = period_for_intrusion(scenario.forbidden, v, LARGE_INTRUSION_M)
        found = diagnostic(
            COARSE_LAYER,
            f"layer {layer.name} ({fmt.period(layer.period_ms)} at up to {fmt.speed(v)}) can "
            f"cut {fmt.km(x)} into forbidden area {area.name} (radius {fmt.km(area.radius_m)}) "
            "between its samples (eq. 28)",
            layer.span_of("period"),
            f"shorten the period of layer {layer.name} to at most "
            f"{fmt.seconds_floor(longest)} to keep within {fmt.km(LARGE_INTRUSION_M)}",
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


RULES = (
    Rule(SETPOINTS_INSIDE, check_setpoints_inside),
    Rule(COARSE_LAYER, check_coarse_layer),
)
