"""Sampling: the three periods of a bi-level controller must fit together (eqs. 12–14, 24–26).

All arithmetic is on exact integer milliseconds.
"""

from __future__ import annotations

from collections.abc import Iterator
from fractions import Fraction

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity, Span
from atcctl.lint import fmt
from atcctl.lint.common import first_span, grouped
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.resolve import local_horizon_for
from atcctl.model.scenario import BiLevel, Scenario

# Beyond this ratio c_r/c_d the hint names only the two obvious spacings (c_d and c_r) instead of
# listing divisors; it keeps the divisor search to at most a thousand trial divisions.
_MAX_RATIO_SEARCHED = 1_000_000

SPACING_NOT_DIVISOR = CodeInfo(
    code="E210",
    name="setpoint-spacing-not-divisor",
    severity=Severity.ERROR,
    summary="the setpoint spacing c_s does not divide the global period c_r",
    explanation=(
        "The global layer's plan holds each input for one global period c_r; setpoints are "
        "taken from it every c_s (eqs. 14–16), so c_r/c_s must be a whole number or setpoints "
        "fall at instants the global plan is not aligned with, and the setpoint counter drifts "
        "against the global solves. c_s may be smaller than c_r (intermediate setpoints) but not "
        "larger. Choose `every` as a divisor of the global period that is also a multiple of the "
        "local period; leaving it out uses the global period."
    ),
)

SPACING_NOT_MULTIPLE = CodeInfo(
    code="E211",
    name="setpoint-spacing-not-multiple",
    severity=Severity.ERROR,
    summary="the setpoint spacing c_s is not a multiple of the local period c_d",
    explanation=(
        "A setpoint constrains the local plan at the step whose time coincides with it "
        "(eq. 24: k·c_d = (k_s + n)·c_s), which exists only when c_s/c_d is a whole number "
        "(eqs. 25–26). Otherwise the setpoint falls between two local steps and cannot be "
        "imposed. The thesis's scenario 3 has this problem (setpoints every 150 s with a 60 s "
        "local period). Choose `every` as a multiple of the local period that divides the global "
        "period."
    ),
)

HORIZON_SHORT = CodeInfo(
    code="E212",
    name="local-horizon-short",
    severity=Severity.ERROR,
    summary="the local horizon does not reach the last setpoint",
    explanation=(
        "The local layer is constrained by the next `count` setpoints, the last of them "
        "count·c_s ahead, so its look-ahead must reach it: N_d ≥ N_set·c_s/c_d (eq. 13). A "
        "shorter horizon leaves setpoints outside the plan and the two levels are no longer "
        "coupled. Lengthen the local layer's horizon (or leave it out: a local layer without a "
        "horizon gets the smallest that reaches the last setpoint), or use fewer or closer "
        "setpoints."
    ),
)


def _ratio(a_ms: int, b_ms: int) -> str:
    return fmt.plain(float(Fraction(a_ms, b_ms)))


def _every_span(blc: BiLevel) -> Span | None:
    sp = blc.setpoints
    return first_span(sp.spans.get("every"), sp.span, blc.span)


def _valid_spacings(c_r: int, c_d: int) -> list[int]:
    """Every c_s that satisfies both eq. 14 and eq. 24: c_d·k for each divisor k of c_r/c_d."""
    if c_r % c_d:
        return []
    q = c_r // c_d
    if q > _MAX_RATIO_SEARCHED:
        return [c_d, c_r]
    ks: set[int] = set()
    k = 1
    while k * k <= q:
        if q % k == 0:
            ks.update((k, q // k))
        k += 1
    return sorted(c_d * k for k in ks)


def spacing_hint(c_r: int, c_d: int, c_s: int) -> str:
    """What to write for `every`: the valid spacings, or the nearest two if there are many."""
    valid = _valid_spacings(c_r, c_d)
    if not valid:
        return (
            f"the local period {fmt.period(c_d)} does not divide the global period "
            f"{fmt.period(c_r)}, so no spacing can satisfy both; make the local period a "
            "divisor of the global one"
        )
    if len(valid) > 6:
        below = [s for s in valid if s < c_s][-1:]
        above = [s for s in valid if s > c_s][:1]
        valid = below + above
    options = " or ".join(f"`every {fmt.period(s)}`" for s in valid)
    return f"use {options} (a multiple of {fmt.period(c_d)} that divides {fmt.period(c_r)})"


def check_spacing_divides(scenario: Scenario) -> Iterator[Diagnostic]:
    for blc in scenario.bilevel_controllers():
        c_r, c_s = blc.global_layer.period_ms, blc.setpoints.every_ms
        c_d = blc.local_layer.period_ms
        if c_s <= 0 or c_r % c_s == 0:
            continue
        larger = "; it may not exceed it" if c_s > c_r else ""
        yield diagnostic(
            SPACING_NOT_DIVISOR,
            f"controller {blc.name}: setpoints every {fmt.period(c_s)} do not divide the global "
            f"period {fmt.period(c_r)} of layer {blc.global_layer.name} "
            f"(c_r/c_s = {_ratio(c_r, c_s)}; eq. 14 needs a whole number{larger})",
            _every_span(blc),
            spacing_hint(c_r, c_d, c_s),
        )


def check_spacing_multiple(scenario: Scenario) -> Iterator[Diagnostic]:
    for blc in scenario.bilevel_controllers():
        c_r, c_s = blc.global_layer.period_ms, blc.setpoints.every_ms
        c_d = blc.local_layer.period_ms
        if c_d <= 0 or c_s % c_d == 0:
            continue
        yield diagnostic(
            SPACING_NOT_MULTIPLE,
            f"controller {blc.name}: setpoints every {fmt.period(c_s)} are not a multiple of "
            f"the local period {fmt.period(c_d)} of layer {blc.local_layer.name} "
            f"(c_s/c_d = {_ratio(c_s, c_d)}; eqs. 24–26 need a whole number)",
            _every_span(blc),
            spacing_hint(c_r, c_d, c_s),
        )


def check_local_horizon(scenario: Scenario) -> Iterator[Diagnostic]:
    findings = []
    for blc in scenario.bilevel_controllers():
        local, sp = blc.local_layer, blc.setpoints
        c_d = local.period_ms
        if c_d <= 0:
            continue
        needed = local_horizon_for(sp.count, sp.every_ms, c_d)
        if local.horizon >= needed:
            continue
        key = "horizon" if local.definition.horizon is not None else "lookahead"
        found = diagnostic(
            HORIZON_SHORT,
            f"local layer {local.name} looks {local.horizon} × {fmt.period(c_d)} = "
            f"{fmt.period(local.lookahead_ms)} ahead, short of the last setpoint at "
            f"{sp.count} × {fmt.period(sp.every_ms)} = {fmt.period(sp.count * sp.every_ms)} "
            f"(eq. 13: N_d ≥ {needed})",
            first_span(local.span_of(key), blc.span),
            f"set `horizon {needed}` in layer {local.name}, or use fewer or closer setpoints",
        )
        findings.append((found, blc.name))
    yield from grouped(findings)


RULES = (
    Rule(SPACING_NOT_DIVISOR, check_spacing_divides),
    Rule(SPACING_NOT_MULTIPLE, check_spacing_multiple),
    Rule(HORIZON_SHORT, check_local_horizon),
)
