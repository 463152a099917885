"""Feedback: measured states fed back to a global layer that a freer local layer can outrun."""

from __future__ import annotations

from collections.abc import Callable, Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import first_span
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import Layer, Range, Scenario

WIDER_LOCAL_BOUNDS = CodeInfo(
    code="W240",
    name="feedback-wider-local-bounds",
    severity=Severity.WARNING,
    summary="feedback on while the local layer's bounds are wider than the global layer's",
    explanation=(
        "With `feedback on` the global layer starts each solve from the measured state, which "
        "the local layer produced. If the local layer may fly faster or slower, accelerate or "
        "turn harder than the global layer (its speed, accel or turn range is wider), it can "
        "take the aircraft to states the global plan would not reach, and the global layer "
        "must then make large corrections, possibly infeasible ones: the thesis's "
        "destabilization warning (scenarios 2 and 3; the levels oscillate between the "
        "setpoints). Give the local layer bounds within the global layer's, or turn feedback "
        "off."
    ),
)

_BOUNDS: tuple[tuple[str, Callable[[Layer], Range], Callable[[Range], str]], ...] = (
    ("speed", lambda layer: layer.speed, fmt.speed_range),
    ("accel", lambda layer: layer.accel, fmt.accel_range),
    ("turn", lambda layer: layer.turn, fmt.turn_range),
)


def check_wider_local_bounds(scenario: Scenario) -> Iterator[Diagnostic]:
    for blc in scenario.bilevel_controllers():
        sp = blc.setpoints
        if not sp.feedback:
            continue
        g, local = blc.global_layer, blc.local_layer
        wider = [
            (key, show(bound(local)), show(bound(g)))
            for key, bound, show in _BOUNDS
            if bound(local).wider_than(bound(g))
        ]
        if not wider:
            continue
        which = "; ".join(f"{key} {lo} against {gl}" for key, lo, gl in wider)
        keys = " and ".join(key for key, _, _ in wider)
        yield diagnostic(
            WIDER_LOCAL_BOUNDS,
            f"controller {blc.name} has feedback on, but local layer {local.name} has wider "
            f"bounds than global layer {g.name}: {which}",
            first_span(sp.spans.get("feedback"), sp.span, blc.span),
            f"narrow the {keys} bounds of layer {local.name} to those of layer {g.name}, "
            "or turn feedback off",
            [f"layer {local.name} is declared at {fmt.where(local.span)}"],
        )


RULES = (Rule(WIDER_LOCAL_BOUNDS, check_wider_local_bounds),)
