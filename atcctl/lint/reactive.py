"""Reactive controllers (kind mvp, none): bounds to fly within, and room to resolve in."""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import first_span
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.resolve import with_bounds
from atcctl.model.scenario import Reactive, ReactiveKind, Resolution, Scenario

NO_BOUNDS = CodeInfo(
    code="E280",
    name="reactive-without-bounds",
    severity=Severity.ERROR,
    summary="a reactive controller gives no bounds and the file has no controller to take "
    "them from",
    explanation=(
        "A reactive controller (`kind mvp` or `kind none`) commands a heading and a speed and "
        "flies them within a speed range, an acceleration range and a turn-rate range, as a "
        "layer does. Without its own `speed`, `accel` and `turn` it takes those of the layer "
        "that flies the aircraft in the file's controller `blc`, else in its only bi-level "
        "controller, else in its only controller with layers (the local layer of a bi-level "
        "one), so that MVP and the model-predictive controllers are compared within the same "
        "limits. When the file has no such controller, give the bounds in the block: "
        "`controller mvp { kind mvp  speed 200 m/s  turn ±0.5 deg/s }` (`accel` defaults to "
        "0 m/s2, a constant speed)."
    ),
)

CANNOT_RESOLVE = CodeInfo(
    code="W281",
    name="mvp-cannot-resolve",
    severity=Severity.WARNING,
    summary="an MVP controller's bounds leave it nothing to resolve with",
    explanation=(
        "MVP resolves a conflict by changing the heading, the speed or both (`resolve`). A "
        "heading change needs a turn-rate range other than 0, a speed change an acceleration "
        "range other than 0 and a speed range wider than one value. When the bounds allow "
        "none of what `resolve` asks for, every resolution is clipped away and the aircraft "
        "fly straight on, as `kind none` would. Widen the bounds, or resolve by the other "
        "means (`resolve heading` with a fixed speed)."
    ),
)


def check_bounds(scenario: Scenario) -> Iterator[Diagnostic]:
    for c in scenario.controllers:
        if isinstance(c, Reactive) and with_bounds(scenario, c) is None:
            yield diagnostic(
                NO_BOUNDS,
                f"controller {c.name} (kind {c.kind}) gives no speed, acceleration or turn-rate "
                "bounds, and the file has no controller with layers to take them from",
                c.span,
                f"add them to controller {c.name}, e.g. `speed 200 m/s  turn ±0.5 deg/s`",
            )


def check_room(scenario: Scenario) -> Iterator[Diagnostic]:
    for c in scenario.controllers:
        spec = with_bounds(scenario, c) if isinstance(c, Reactive) else None
        if spec is None or spec.kind is not ReactiveKind.MVP or spec.bounds is None:
            continue
        b = spec.bounds
        turns = not (b.turn.is_fixed and b.turn.low == 0.0)
        speeds = not (b.speed.is_fixed or (b.accel.is_fixed and b.accel.low == 0.0))
        can = {
            Resolution.HEADING: turns,
            Resolution.SPEED: speeds,
            Resolution.BOTH: turns or speeds,
        }[spec.resolve]
        if can:
            continue
        means = {
            Resolution.HEADING: "heading",
            Resolution.SPEED: "speed",
            Resolution.BOTH: "heading or speed",
        }[spec.resolve]
        shown = (
            f"speed {fmt.speed_range(b.speed)}, accel {fmt.accel_range(b.accel)}, "
            f"turn {fmt.turn_range(b.turn)}"
        )
        yield diagnostic(
            CANNOT_RESOLVE,
            f"controller {c.name} resolves by {means}, but its bounds ({shown}) allow no "
            f"{means} change: it can resolve no conflict",
            first_span(c.spans.get("resolve"), c.spans.get("turn"), c.spans.get("speed"), c.span),
            "widen its turn range for heading changes, or its speed and accel ranges for speed "
            "changes",
        )


RULES = (Rule(NO_BOUNDS, check_bounds), Rule(CANNOT_RESOLVE, check_room))
