"""Separation sampling: a layer enforces separation only at its samples (eqs. 31–34)."""

from __future__ import annotations

import math
from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import REL_TOL, exceeds, first_span, grouped, layer_uses, top_speed
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import BiLevel, Layer, LayerDef, Role, Scenario

SEPARATION_BETWEEN_SAMPLES = CodeInfo(
    code="W230",
    name="separation-between-samples",
    severity=Severity.WARNING,
    summary="a layer checks separation too rarely to hold it between samples",
    explanation=(
        "A layer with separation on keeps every pair δ apart only at its samples (eq. 11). Two "
        "aircraft flying head-on close at 2·v_max, so between samples they can come closer "
        "unless c ≤ δ/(2·v_max) (eq. 31; the thesis: 5 nm at 200 m/s gives 23 s); even then a "
        "pair can dip to √(δ² − (v_max·c)²) between samples (eq. 32), and pairs that turn "
        "closer still: their paths are arcs, which bow in from the chords by up to A·c²/4 "
        "together (A = √(α_max² + (v_max·β_max)²), the largest acceleration). To hold δ with a "
        "longer period the constraint needs the margin of eq. 34 with r_s = 0 widened by that "
        "bow, √((δ + A·c²/4)² + (v_max·c)²), which `separation on` keeps by itself: or write it "
        "as the layer's own minimum, `separation 11.37 km` at 30 s, 200 m/s and 0.5 deg/s (the "
        "thesis's eq. 34 alone gives 11.04 km). A layer whose own minimum "
        "is above δ is judged against eq. 34 whatever its period; one below δ is always "
        "reported. Otherwise shorten the period, enforce separation in a faster layer (a local "
        "layer with separation on, as in the thesis's scenario 8), or set `closest_approach on` "
        "in the layer: it then also keeps its minimum at each interval's closest point of "
        "approach on the predicted paths (not a thesis setting). A bi-level controller's global "
        "layer is judged with r_s, its setpoint radius (the local plans may use their circles: "
        "√((δ + 2·r_s)² + (v_max·c)²), and δ + 2·r_s with closest_approach on), and not at all "
        "when its local layer has separation on: the plant flies the local plans, which then "
        "keep separation themselves."
    ),
)

LOCAL_WITHOUT_SEPARATION = CodeInfo(
    code="W231",
    name="local-without-separation",
    severity=Severity.WARNING,
    summary="a bi-level controller's local layer does not enforce separation",
    explanation=(
        "Each local layer plans one aircraft on its own and may go anywhere within its setpoint "
        "circles (eq. 23). The global plan keeps aircraft δ_s apart at its samples (δ_s is the "
        "global layer's own minimum, or the scenario's δ), and between them as little as "
        "δ_r = √(δ_s² − (v_max·c_r)²) (eq. 32; δ_s itself with closest_approach on); two local "
        "plans at opposite edges of their circles can then come as close as δ_d = δ_r − 2·r_s "
        "(eq. 33). This is the thesis's scenario 7, where a head-on pair loses separation. Give "
        "the global layer eq. 34's margin, `separation` √((δ + 2·r_s)² + (v_max·c_r)²) "
        "(δ + 2·r_s with closest_approach on); turn `separation on` in the local layer (the "
        "aircraft are then planned together, scenario 8); or make the setpoint radius small "
        "against the separation minimum. No warning is given when δ_d ≥ δ."
    ),
)

CLOSEST_APPROACH_WITHOUT_SEPARATION = CodeInfo(
    code="W232",
    name="closest-approach-without-separation",
    severity=Severity.WARNING,
    summary="closest_approach on in a layer that does not enforce separation",
    explanation=(
        "`closest_approach on` adds separation rows at each interval's closest point of approach, "
        "so it only acts where the layer keeps aircraft apart: with separation off (explicitly, "
        "or by default for a local layer or a single aircraft in the layer) it does nothing. Turn "
        "`separation on` in the layer, or remove closest_approach."
    ),
)


def eq34_margin(delta_m: float, radius_m: float, layer: Layer) -> float:
    """The minimum a layer must keep at its samples (its closest points of approach with
    closest_approach on) so that aircraft stay ``delta_m`` apart when each may still move
    ``radius_m`` away from its plan (eq. 34; eq. 33 alone with closest_approach on). A plan
    that is flown (``radius_m`` 0) needs the arcs' bow too: the margin `separation on` gives
    such a layer (Layer.flown_margin_m)."""
    if layer.closest_approach:
        return delta_m + 2.0 * radius_m
    if radius_m == 0.0:
        return layer.flown_margin_m(delta_m)
    return math.hypot(delta_m + 2.0 * radius_m, top_speed(layer) * layer.period_s)


def check_separation_sampling(scenario: Scenario) -> Iterator[Diagnostic]:
    if len(scenario.aircraft) < 2:
        return
    delta = scenario.settings.separation_m
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        v = top_speed(layer)
        if not layer.separation or v <= 0:
            continue
        r_s = 0.0
        if isinstance(use.controller, BiLevel) and layer.role is Role.GLOBAL:
            if use.controller.local_layer.separation:
                continue  # the plant flies the local plans, and they keep separation themselves
            r_s = use.controller.setpoints.radius_m  # the local plans may use their circles
        # its own minimum, or the margin `separation on` gives a layer that flies the aircraft
        kept = layer.sample_minimum_m(delta)
        own = layer.separation_m if layer.separation_m is not None or kept == delta else kept
        note = inheritance_note(scenario, layer)
        inherit = f" ({note})" if note else ""
        if own is not None and own < delta * (1.0 - REL_TOL):
            found = diagnostic(
                SEPARATION_BETWEEN_SAMPLES,
                f"layer {layer.name} keeps only {fmt.km(own)}, less than the "
                f"{fmt.km(delta)} separation minimum the runs are measured against",
                layer.span_of("separation"),
                f"set separation {fmt.km_ceil(eq34_margin(delta, r_s, layer))} in layer "
                f"{layer.name} (eq. 34{'; ' + note if note else ''}), or separation on",
            )
            findings.append((found, use.controller_name))
            continue
        if layer.closest_approach:
            continue  # it keeps its minimum between samples too; W231 adds the circles, if any
        needed = eq34_margin(delta, r_s, layer)
        margin = f"eq. 34 with r_s = {fmt.km(r_s)}" if r_s else "eq. 34 with the arcs' bow"
        fixes = (
            f"set separation {fmt.km_ceil(needed)} in layer {layer.name}{inherit}, "
            "enforce separation in a faster layer, or set closest_approach on"
        )
        if own is not None and own > delta * (1.0 + REL_TOL):
            # a margin: judged against eq. 34 whatever the period
            if own >= needed * (1.0 - REL_TOL):
                continue
            between = math.sqrt(max(own**2 - (v * layer.period_s) ** 2, 0.0))  # eq. 32
            turning = ""
            if not r_s:  # the plan is flown: its arcs bow in from the chords (eq34_margin)
                between = max(between - layer.arc_bow_m, 0.0)
                turning = f" less the arcs' bow, {layer.arc_bow_m:.0f} m, when both turn"
            found = diagnostic(
                SEPARATION_BETWEEN_SAMPLES,
                f"layer {layer.name} keeps {fmt.km(own)} at its samples every "
                f"{fmt.period(layer.period_ms)}, and between them a head-on pair at "
                f"{fmt.speed(v)} may close to {fmt.km(between)} (eq. 32{turning}); holding "
                f"{fmt.km(delta)} needs {needed / 1000:.2f} km ({margin})",
                layer.span_of("separation"),
                fixes.replace(", enforce separation in a faster layer", ", shorten its period"),
            )
            findings.append((found, use.controller_name))
            continue
        bound_s = delta / (2.0 * v)  # eq. 31
        if not exceeds(layer.period_s, bound_s):
            continue
        found = diagnostic(
            SEPARATION_BETWEEN_SAMPLES,
            f"layer {layer.name} checks separation every {fmt.period(layer.period_ms)}, more "
            f"than δ/(2·v_max) = {fmt.seconds(bound_s)} at {fmt.speed(v)} (eq. 31): aircraft "
            f"can lose separation between samples; holding {fmt.km(delta)} would need a "
            f"{needed / 1000:.2f} km constraint ({margin})",
            layer.span_of("period"),
            f"shorten the period of layer {layer.name} to at most "
            f"{fmt.seconds_floor(bound_s)}, " + fixes,
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


def inheritance_note(scenario: Scenario, layer: Layer) -> str:
    """For a hint: that a separation written in ``layer`` reaches the layers that extend it
    without setting their own (a local layer among them would then plan the aircraft together);
    empty when none does."""
    heirs = [
        other.name
        for other in scenario.layers
        if extends(scenario, other, layer.name)
        and other.spans.get("separation") in (None, layer.definition.spans.get("separation"))
    ]
    if not heirs:
        return ""
    names = ", ".join(heirs)
    them = "it" if len(heirs) == 1 else "them"
    return (
        f"layer{'s' if len(heirs) > 1 else ''} {names} extend{'' if len(heirs) > 1 else 's'} "
        f"it and would inherit the value: write separation in {them} too, or put the margin in "
        f"a new layer that extends {layer.name}"
    )


def extends(scenario: Scenario, defn: LayerDef, ancestor: str) -> bool:
    """Whether layer ``defn`` copies the settings of layer ``ancestor`` through ``extends``."""
    seen = {defn.name}
    parent = defn.extends
    while parent is not None and parent not in seen:
        if parent == ancestor:
            return True
        seen.add(parent)
        found = scenario.layer(parent)
        parent = found.extends if found is not None else None
    return False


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
        kept = g.separation_m or delta
        if g.closest_approach:
            delta_r = kept
            between = (
                f"the global plan of layer {g.name} keeps them δ_r = {fmt.km(kept)} apart also "
                "between its samples (closest_approach on)"
            )
        else:
            v_c = top_speed(g) * g.period_s
            delta_r = math.sqrt(max(kept**2 - v_c**2, 0.0))  # eq. 32
            between = (
                f"δ_r = √(δ_s² − (v_max·c_r)²) = {fmt.km(delta_r)} is how close the global plan "
                f"of layer {g.name} may bring them between its samples (eq. 32, δ_s = "
                f"{fmt.km(kept)})"
                if v_c < kept
                else f"the global plan of layer {g.name} may pass a head-on pair through each "
                f"other between its samples: v_max·c_r = {fmt.km(v_c)} is not below δ_s = "
                f"{fmt.km(kept)}, so eq. 32 has no δ_r"
            )
        delta_d = delta_r - 2.0 * r_s  # eq. 33
        if delta_d >= delta * (1.0 - REL_TOL):
            continue
        formula = f"eq. 33: δ_d = δ_r − 2·r_s = {fmt.km(delta_r)} − 2 × {fmt.km(r_s)}"
        if delta_r <= 0:
            closest = "arbitrarily close (eq. 32 has no δ_r: see the note)"
        elif delta_d > 0:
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
            f"set separation {fmt.km_ceil(eq34_margin(delta, r_s, g))} in layer {g.name} "
            f"(eq. 34{'; ' + heirs if (heirs := inheritance_note(scenario, g)) else ''}), or turn "
            "`separation on` in layer "
            f"{local.name}: the aircraft "
            "are then planned together on the local level too (the thesis's scenario 8)",
            [between],
        )


def check_closest_approach_use(scenario: Scenario) -> Iterator[Diagnostic]:
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        if not layer.closest_approach or (layer.separation and len(scenario.aircraft) > 1):
            continue
        if len(scenario.aircraft) < 2:
            why = "there is only one aircraft"
        elif "separation" in layer.definition.spans:
            why = "the layer has separation off"
        else:
            why = f"the layer has separation off (the default for a {layer.role} layer)"
        found = diagnostic(
            CLOSEST_APPROACH_WITHOUT_SEPARATION,
            f"layer {layer.name} has closest_approach on, which does nothing here: {why}",
            layer.span_of("closest_approach"),
            "remove closest_approach"
            if len(scenario.aircraft) < 2
            else f"turn `separation on` in layer {layer.name}, or remove closest_approach",
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


RULES = (
    Rule(SEPARATION_BETWEEN_SAMPLES, check_separation_sampling),
    Rule(LOCAL_WITHOUT_SEPARATION, check_local_separation),
    Rule(CLOSEST_APPROACH_WITHOUT_SEPARATION, check_closest_approach_use),
)
