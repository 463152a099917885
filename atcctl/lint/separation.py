"""Separation sampling: a layer enforces separation only at its samples (eqs. 31–34)."""

from __future__ import annotations

import math
from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import exceeds, first_span, grouped, layer_uses, top_speed
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import Role, Scenario

SEPARATION_BETWEEN_SAMPLES = CodeInfo(
    code="W230",
    name="separation-between-samples",
    severity=Severity.WARNING,
    summary="a layer checks separation too rarely to hold it between samples",
    explanation=(
        "A layer with separation on keeps every pair δ apart only at its samples (eq. 11). Two "
        "aircraft flying head-on close at 2·v_max, so between samples they can come closer "
        "unless c ≤ δ/(2·v_max) (eq. 31; the thesis: 5 nm at 200 m/s gives 23 s). To hold δ "
        "with a longer period the constraint would need the margin of eq. 34, "
        "√((δ + 2·r_s)² + (v_max·c)²), where r_s is the setpoint radius when the layer is a "
        "bi-level controller's global layer (the local plans may use it) and 0 otherwise. "
        "Shorten the period, enforce separation in a faster layer (a local layer with "
        "separation on, as in the thesis's scenario 8), or set `closest_approach on` in the "
        "layer: it then also keeps δ at each interval's closest point of approach on the "
        "predicted paths (not a thesis setting; this warning is then not given)."
    ),
)

LOCAL_WITHOUT_SEPARATION = CodeInfo(
    code="W231",
    name="local-without-separation",
    severity=Severity.WARNING,
    summary="a bi-level controller's local layer does not enforce separation",
    explanation=(
        "Each local layer plans one aircraft on its own and may go anywhere within its setpoint "
        "circles (eq. 23). The global plan keeps aircraft δ apart at its samples, and between "
        "them as little as δ_r = √(δ² − (v_max·c_r)²) (eq. 32); two local plans at opposite "
        "edges of their circles can then come as close as δ_d = δ_r − 2·r_s (eq. 33). This is "
        "the thesis's scenario 7, where a head-on pair loses separation. Turn `separation on` "
        "in the local layer (the aircraft are then planned together, scenario 8), or make the "
        "setpoint radius small against the separation minimum."
    ),
)


def check_separation_sampling(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) < 2:
        return
    delta = scenario.settings.separation_m
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        v = top_speed(layer)
        if not layer.separation or layer.closest_approach or v <= 0:
            continue
        bound_s = delta / (2.0 * v)  # eq. 31
        if not exceeds(layer.period_s, bound_s):
            continue
        r_s = use.setpoints.radius_m if use.setpoints and layer.role is Role.GLOBAL else 0.0
        needed = math.hypot(delta + 2.0 * r_s, v * layer.period_s)  # eq. 34
        margin = f"eq. 34 with r_s = {fmt.km(r_s)}" if r_s else "eq. 34"
        found = diagnostic(
            SEPARATION_BETWEEN_SAMPLES,
            f"layer {layer.name} checks separation every {fmt.period(layer.period_ms)}, more "
            f"than δ/(2·v_max) = {fmt.seconds(bound_s)} at {fmt.speed(v)} (eq. 31): aircraft "
            f"can lose separation between samples; holding {fmt.km(delta)} would need a "
            f"{fmt.km(needed)} constraint ({margin})",
            layer.span_of("period"),
            f"shorten the period of layer {layer.name} to at most "
            f"{fmt.seconds_floor(bound_s)}, enforce separation in a faster layer, or set "
            "closest_approach on",
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


def check_local_separation(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) < 2:
        return
    delta = scenario.settings.separation_m
    for blc in scenario.bilevel_controllers():
        g, local, r_s = blc.global_layer, blc.local_layer, blc.setpoints.radius_m
        if local.separation:
            continue
        # An explicit `separation off` is the thing to change; a defaulted one is the choice of
        # this local layer in this controller.
        span = first_span(
            local.definition.spans.get("separation"), blc.spans.get("local"), blc.span
        )
        hint = (
            f"turn `separation on` in layer {local.name}: the aircraft are then planned "
            "together on the local level too (the thesis's scenario 8)"
        )
        if not g.separation:
            yield diagnostic(
                LOCAL_WITHOUT_SEPARATION,
                f"controller {blc.name}: neither global layer {g.name} nor local layer "
                f"{local.name} enforces separation: nothing keeps the aircraft "
                f"{fmt.km(delta)} apart",
                span,
                f"turn `separation on` in layer {g.name} or in layer {local.name}",
            )
            continue
        v_c = top_speed(g) * g.period_s
        delta_r = math.sqrt(max(delta**2 - v_c**2, 0.0))  # eq. 32
        delta_d = delta_r - 2.0 * r_s  # eq. 33
        formula = f"eq. 33: δ_d = δ_r − 2·r_s = {fmt.km(delta_r)} − 2 × {fmt.km(r_s)}"
        if delta_d > 0:
            closest = (
                f"within {fmt.km(delta_d)} of each other ({formula}), below the "
                f"{fmt.km(delta)} minimum"
            )
        else:
            closest = f"arbitrarily close ({formula} ≤ 0)"
        yield diagnostic(
            LOCAL_WITHOUT_SEPARATION,
            f"controller {blc.name}: local layer {local.name} does not enforce separation, so "
            f"aircraft may come {closest}",
            span,
            hint,
            [
                f"δ_r = √(δ² − (v_max·c_r)²) = {fmt.km(delta_r)} is how close the global plan "
                f"of layer {g.name} may bring them between its samples (eq. 32)"
            ],
        )


RULES = (
    Rule(SEPARATION_BETWEEN_SAMPLES, check_separation_sampling),
    Rule(LOCAL_WITHOUT_SEPARATION, check_local_separation),
)
