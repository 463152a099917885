"""Structure: the file declares what a run needs, and nothing so large a run cannot be done.

Every check here is O(size of file): sizes are compared as numbers, never materialized.
"""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity, Span
from atcctl.lint import fmt
from atcctl.lint.common import first_span, grouped, layer_uses
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import BiLevel, Layer, Scenario, Setpoints, SingleLevel

# Size limits (E203). Each is where one run stops being something to wait for on a workstation,
# not a hard limit of the mathematics; they also keep a typo ("horizon 1600000") from starting a
# run that would exhaust memory before it produced anything.
MAX_HORIZON_STEPS = 500
"""Prediction steps per layer: the SQP's decision vector grows with N_p times the aircraft
coupled in the layer, and its KKT system with its square."""

MAX_AIRCRAFT = 100
"""Aircraft per file: a layer with separation on has a constraint per pair (eq. 11), O(n²)."""

MAX_PLANT_STEPS = 1_000_000
"""Plant integration steps per run (duration / step): every step is simulated and logged."""

MAX_SETPOINT_COUNT = 50
"""Setpoints a local layer is constrained by (N_set); the thesis uses 2."""

_AIRCRAFT_EXAMPLE = (
    "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (100, 0) km }"
)
_LAYER_EXAMPLE = "layer rough { period 60 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }"


NO_AIRCRAFT = CodeInfo(
    code="E201",
    name="no-aircraft",
    severity=Severity.ERROR,
    summary="the file declares no aircraft",
    explanation=(
        "A scenario needs at least one `aircraft` block: every controller plans for the aircraft "
        "of the file, and every metric is measured on their simulated paths, so there is nothing "
        "to run without one. Add an aircraft block with its position, heading, speed and "
        "destination."
    ),
)

NO_CONTROLLER = CodeInfo(
    code="E202",
    name="no-controller",
    severity=Severity.ERROR,
    summary="the file declares no controller",
    explanation=(
        "A scenario needs at least one `controller` block: `run` flies the aircraft with a "
        "controller, and `compare` can only derive sl-ac, sl-rc and sl-dc from a bi-level "
        "controller the file defines. A controller is single-level (`layer NAME`) or bi-level "
        "(`global NAME  local NAME  setpoints { radius … }`), built from `layer` blocks."
    ),
)

TOO_LARGE = CodeInfo(
    code="E203",
    name="too-large",
    severity=Severity.ERROR,
    summary="the scenario exceeds a size limit beyond which a run cannot be done",
    explanation=(
        f"atcctl refuses runs that would not finish or not fit in memory: at most "
        f"{MAX_HORIZON_STEPS} prediction steps per layer (including the sl-ac that `compare` "
        f"derives from a bi-level controller, N_a = N_r·c_r/c_d by eq. 27), "
        f"{MAX_AIRCRAFT} aircraft (generated ones included; one generator block makes at most "
        f"{MAX_AIRCRAFT} aircraft and {MAX_AIRCRAFT} forbidden areas), "
        f"{fmt.count(MAX_PLANT_STEPS)} plant steps (duration / step; "
        f"without a duration the 6 h cap counts) and {MAX_SETPOINT_COUNT} setpoints per "
        "bi-level controller. A layer's optimization grows with its horizon and the aircraft it "
        "couples, and the plant is stepped and logged at every step, so these usually mean a "
        "typo or a unit slip (ms for s). Lower the value the message names: a longer period "
        "with a shorter horizon keeps the same look-ahead."
    ),
)


def check_no_aircraft(scenario: Scenario) -> Iterator[Diagnostic]:
    if not scenario.aircraft:
        yield diagnostic(
            NO_AIRCRAFT,
            "the file declares no aircraft: there is nothing to control",
            scenario.settings.span,
            f"add an aircraft block, e.g. `{_AIRCRAFT_EXAMPLE}`",
        )


def check_no_controller(scenario: Scenario) -> Iterator[Diagnostic]:
    if scenario.controllers:
        return
    if scenario.layers:
        example = f"`controller main {{ layer {scenario.layers[0].name} }}`"
    else:
        example = f"`{_LAYER_EXAMPLE}` and `controller main {{ layer rough }}`"
    yield diagnostic(
        NO_CONTROLLER,
        "the file declares no controller: there is nothing to fly the aircraft with",
        scenario.settings.span,
        f"add a controller, e.g. {example}",
    )


def _horizon_span(layer: Layer, controller: SingleLevel | BiLevel) -> Span | None:
    """Where the horizon comes from: the layer's `horizon` or `lookahead`, or, for a local layer
    that takes eq. 13's default, the setpoints that set it."""
    defn = layer.definition
    if defn.horizon is not None:
        return layer.span_of("horizon")
    if defn.lookahead_ms is not None:
        return layer.span_of("lookahead")
    if isinstance(controller, BiLevel):
        sp = controller.setpoints
        return first_span(sp.spans.get("every"), sp.spans.get("count"), sp.span, layer.span)
    return layer.span


def _horizon_source(layer: Layer, setpoints: Setpoints | None) -> str:
    defn = layer.definition
    if defn.horizon is not None:
        return "horizon"
    if defn.lookahead_ms is not None:
        return f"lookahead {fmt.period(defn.lookahead_ms)} / period {fmt.period(layer.period_ms)}"
    if setpoints is not None:
        return (
            f"eq. 13 for {setpoints.count} setpoints every {fmt.period(setpoints.every_ms)} "
            f"at {fmt.period(layer.period_ms)}"
        )
    return "horizon"


def _check_horizons(scenario: Scenario) -> Iterator[Diagnostic]:
    findings = []
    for use in layer_uses(scenario):
        layer = use.layer
        if layer.horizon <= MAX_HORIZON_STEPS:
            continue
        found = diagnostic(
            TOO_LARGE,
            f"layer {layer.name} has a horizon of {fmt.count(layer.horizon)} steps "
            f"({_horizon_source(layer, use.setpoints)}); the limit is {MAX_HORIZON_STEPS}",
            _horizon_span(layer, use.controller),
            f"keep the horizon of layer {layer.name} within {MAX_HORIZON_STEPS} steps; a longer "
            "period keeps the look-ahead with fewer steps",
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)

    # `compare` derives sl-ac from the file's only bi-level controller (eq. 27); its horizon is
    # N_r·c_r/c_d, which can be far beyond either layer's own.
    bilevels = scenario.bilevel_controllers()
    if scenario.controller("sl-ac") is not None or len(bilevels) != 1:
        return
    if bilevels[0].local_layer.period_ms <= 0:
        return  # the compiler has reported it; eq. 27 would divide by zero
    derived = derive_controller(scenario, "sl-ac")
    if not isinstance(derived, SingleLevel) or derived.layer.horizon <= MAX_HORIZON_STEPS:
        return
    blc = bilevels[0]
    g, loc = blc.global_layer, blc.local_layer
    yield diagnostic(
        TOO_LARGE,
        f"the sl-ac that compare derives from {blc.name} would have a horizon of "
        f"{fmt.count(derived.layer.horizon)} steps (eq. 27: N_a = N_r·c_r/c_d = "
        f"{g.horizon} × {fmt.period(g.period_ms)} / {fmt.period(loc.period_ms)}); "
        f"the limit is {MAX_HORIZON_STEPS}",
        first_span(blc.span, g.span_of("horizon")),
        "define `controller sl-ac { layer … }` with a shorter horizon, or shorten the global "
        "look-ahead",
    )


def check_limits(scenario: Scenario) -> Iterator[Diagnostic]:
    settings = scenario.settings
    n_aircraft = len(scenario.aircraft)
    if n_aircraft > MAX_AIRCRAFT:
        yield diagnostic(
            TOO_LARGE,
            f"the file declares {fmt.count(n_aircraft)} aircraft; the limit is {MAX_AIRCRAFT}",
            first_span(scenario.aircraft[MAX_AIRCRAFT].span, settings.span),
            f"split the traffic into scenarios of at most {MAX_AIRCRAFT} aircraft",
        )

    if settings.step_ms > 0:
        cap_ms = settings.duration_cap_ms
        steps = -(-cap_ms // settings.step_ms)
        if steps > MAX_PLANT_STEPS:
            length = (
                f"duration {fmt.duration(cap_ms)}"
                if settings.duration_ms is not None
                else f"the default cap of {fmt.duration(cap_ms)}"
            )
            yield diagnostic(
                TOO_LARGE,
                f"the run would take {fmt.count(steps)} plant steps ({length} at a "
                f"{fmt.period(settings.step_ms)} step); the limit is {fmt.count(MAX_PLANT_STEPS)}",
                first_span(
                    settings.spans.get("step"), settings.spans.get("duration"), settings.span
                ),
                "use a longer `step` or a shorter `duration` in the scenario block",
            )

    yield from _check_horizons(scenario)

    for blc in scenario.bilevel_controllers():
        sp = blc.setpoints
        if sp.count > MAX_SETPOINT_COUNT:
            yield diagnostic(
                TOO_LARGE,
                f"controller {blc.name} uses {fmt.count(sp.count)} setpoints; "
                f"the limit is {MAX_SETPOINT_COUNT}",
                first_span(sp.spans.get("count"), sp.span, blc.span),
                "use a few setpoints (the thesis uses 2) and let the global plan do the rest",
            )


RULES = (
    Rule(NO_AIRCRAFT, check_no_aircraft),
    Rule(NO_CONTROLLER, check_no_controller),
    Rule(TOO_LARGE, check_limits),
)
