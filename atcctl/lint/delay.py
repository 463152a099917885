"""Compute in the loop: a layer's `delay` (docs/control.md, "Compute delay")."""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import DelayMode, Scenario

MEASURED = CodeInfo(
    code="W270",
    name="delay-measured",
    severity=Severity.WARNING,
    summary="a layer's delay is measured: the run is not reproducible",
    explanation=(
        "With `delay measured` each plan of the layer takes effect after its solve's CPU time "
        "(the solving thread's, SqpResult.total_cpu_time, the figure `compare` reports as CPU), "
        "measured as the run goes. That time depends on the machine, on what else runs on it "
        "and on the solver's version, so the same file flies differently from one run to the "
        "next: the trajectories and every metric of the run may change, and a plan that takes "
        "longer than the period is discarded on one machine and flown on another. Use it to see "
        "whether a controller keeps up in real time here; for a result others can reproduce, "
        "write the latency as a fixed time, e.g. `delay 200 ms` (`compare` gives each layer's "
        "longest solve, 'max solve (CPU)', and whether it keeps up in real time)."
    ),
)

LONGER_THAN_PERIOD = CodeInfo(
    code="W271",
    name="delay-longer-than-period",
    severity=Severity.WARNING,
    summary="a layer's fixed delay is longer than its period: every plan is discarded",
    explanation=(
        "A plan computed at t with `delay D` takes effect at t + D, unless the layer's next "
        "solve, at t + period, has started by then: a plan that arrives after it is out of date "
        "and is discarded (a `late_plan` event in the log), and the aircraft keep flying what "
        "they had. With a fixed delay longer than the period that is every plan: a single-level "
        "or local layer never changes its aircraft's inputs (they fly straight at their initial "
        "speed), a global layer never hands its local layer setpoints. Make the delay at most "
        "the period, or the period at least the delay; a delay equal to the period arrives as "
        "the next solve starts, and is flown."
    ),
)


def check_measured(scenario: Scenario) -> Iterator[Diagnostic]:
    for layer in scenario.layers:
        if layer.delay.mode is DelayMode.MEASURED:
            yield diagnostic(
                MEASURED,
                f"layer {layer.name} has delay measured: its plans take effect after each "
                "solve's CPU time on this machine, so runs of this file are not reproducible",
                layer.spans.get("delay", layer.span),
                "for a reproducible run write a fixed latency, e.g. delay 200 ms",
            )


def check_longer_than_period(scenario: Scenario) -> Iterator[Diagnostic]:
    for layer in scenario.layers:
        delay_ms = layer.delay.fixed_ms
        if layer.delay.mode is not DelayMode.FIXED or delay_ms is None:
            continue
        if delay_ms > layer.period_ms:
            yield diagnostic(
                LONGER_THAN_PERIOD,
                f"layer {layer.name} has delay {fmt.period(delay_ms)}, longer than its period "
                f"{fmt.period(layer.period_ms)}: every plan arrives after the next solve has "
                "started and is discarded",
                layer.spans.get("delay", layer.span),
                f"use a delay of at most {fmt.period(layer.period_ms)}, or a period of at least "
                f"{fmt.period(delay_ms)}",
            )


RULES = (
    Rule(MEASURED, check_measured),
    Rule(LONGER_THAN_PERIOD, check_longer_than_period),
)
