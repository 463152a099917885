"""Problem size: a layer's QP must be solvable in its period, and must fit in memory.

The estimate is atcctl/model/size.py's (plain Python counts of the QP that atcctl/control/ocp/
builds, with memory and time calibrated on this machine); docs/control.md, "Problem size".
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache

from atcctl.diagnostics import CodeInfo, Diagnostic, Severity
from atcctl.lint import fmt
from atcctl.lint.common import exceeds, grouped, layer_uses
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import Scenario
from atcctl.model.size import ProblemSize, layer_size

MAX_MEMORY_BYTES = 4 * 2**30
"""E261's hard limit on a solve's estimated peak memory. The estimate errs high (400 B per KKT
nonzero against 320 B measured), and the issue's run aborted on a single 7.7 GiB allocation
inside the QP backend: at 4 GiB even an estimate off by a factor of two stays below what a
workstation shared with other processes can give one solve."""

TOO_SLOW = CodeInfo(
    code="W260",
    name="solve-slower-than-period",
    severity=Severity.WARNING,
    summary="a layer's problem is too large to solve in its period on this machine",
    explanation=(
        "Each layer solves its optimal-control problem once per period. Lint counts that QP as "
        "atcctl builds it: the variables (inputs, states and L1 slacks of every aircraft in the "
        "problem at every step), the constraint rows after pruning (a forbidden circle or a pair "
        "of aircraft gets a row at a step only if it can come within reach by then), the KKT "
        "matrix's nonzeros, and from them the memory and the time of one solve, calibrated on "
        "the machine atcctl is developed on (2 cores, piqp). It warns when the estimated solve "
        "takes longer than the period: the run still finishes, but no controller could run in "
        "real time, and a large problem can take hours. Separation on plans all aircraft in one "
        "problem whose pair rows grow as the square of the aircraft and whose solve time grows "
        "faster still; every forbidden circle within reach adds rows, and the circle geometry "
        "compares each such row with every circle. Shorten the horizon (a longer period keeps "
        "the look-ahead), plan the aircraft separately (separation off, or a bi-level controller "
        "whose local layers plan each aircraft alone), or leave out circles no aircraft can "
        "reach. The estimate is of a solve that converges in a few QPs; a hard one can take ten "
        "times longer."
    ),
)

TOO_LARGE = CodeInfo(
    code="E261",
    name="problem-exceeds-memory",
    severity=Severity.ERROR,
    summary="a layer's problem exceeds the hard memory limit",
    explanation=(
        "Lint estimates the peak memory of one solve of each layer (see W260 for what it "
        f"counts) and refuses a problem estimated above {MAX_MEMORY_BYTES // 2**30} GiB. Such a "
        "run would not finish in any useful time either, and it may not be able to end "
        "cleanly: `atcctl run` ends a run whose solve runs out of memory in Python with the log "
        "of what ran, but a QP backend written in C++ or Rust (piqp, Clarabel) that cannot "
        "allocate its memory aborts the whole process, with nothing written after the last "
        "record. Make the problem smaller as the message suggests: a shorter horizon, fewer "
        "aircraft planned together, fewer forbidden circles within reach."
    ),
)


def _seconds(s: float) -> str:
    if s < 1.0:
        return f"{fmt.number(s * 1000.0)} ms"
    if s < 120.0:
        return fmt.seconds(s)
    if s < 7200.0:
        return f"{fmt.number(s / 60.0)} min"
    return f"{fmt.number(s / 3600.0)} h"


def _bytes(b: float) -> str:
    if b < 2**30:
        return f"{fmt.number(b / 2**20)} MiB"
    return f"{fmt.number(b / 2**30)} GiB"


def describe(size: ProblemSize) -> str:
    """The estimate as the messages (and `atcctl run`'s out-of-memory error) show it."""
    return (
        f"{fmt.count(size.aircraft)} aircraft × {fmt.count(size.steps)} steps: "
        f"{fmt.count(size.variables)} variables, {fmt.count(size.inequality_rows)} inequality "
        f"rows after pruning ({fmt.count(size.pair_rows)} for separation, "
        f"{fmt.count(size.circle_rows)} for circles), {fmt.count(size.kkt_nonzeros)} KKT "
        f"nonzeros, about {_bytes(size.memory_bytes)} and {_seconds(size.seconds)} per solve"
    )


FIXED_COST_S = 0.05
"""Below this a solve's time is mostly its fixed cost: only a longer period helps."""


def _hint(size: ProblemSize, layer: str) -> str:
    if size.seconds < FIXED_COST_S:
        return (
            f"lengthen the period of layer {layer} to at least {_seconds(size.seconds)}: a "
            "solve takes milliseconds whatever its size"
        )
    fixes = [f"shorten the horizon of layer {layer} (a longer period keeps the look-ahead)"]
    if size.pair_rows:
        fixes.append("plan fewer aircraft together (separation off in a local layer)")
    if size.circle_rows:
        fixes.append("leave out forbidden areas no aircraft can reach")
    return "; ".join(fixes)


_NOTE = "estimated on a 2-core workstation with piqp, for a solve that converges in a few QPs"


@lru_cache(maxsize=4)
def _sizes(scenario: Scenario) -> tuple[ProblemSize | None, ...]:
    """Each layer use's estimate, in layer_uses' order: both codes need them, and with
    thousands of circles counting the rows takes a moment."""
    return tuple(layer_size(scenario, use.controller, use.layer) for use in layer_uses(scenario))


def _over_memory(size: ProblemSize) -> bool:
    return size.memory_bytes > MAX_MEMORY_BYTES


def check_too_slow(scenario: Scenario) -> Iterator[Diagnostic]:
    findings = []
    for use, size in zip(layer_uses(scenario), _sizes(scenario), strict=True):
        layer = use.layer
        # past the memory limit E261 says it; the time is in its message
        if size is None or _over_memory(size) or not exceeds(size.seconds, layer.period_s):
            continue
        found = diagnostic(
            TOO_SLOW,
            f"layer {layer.name}'s problem takes about {_seconds(size.seconds)} per solve, "
            f"more than its period of {fmt.period(layer.period_ms)} ({describe(size)})",
            layer.span_of("period"),
            _hint(size, layer.name),
            [_NOTE],
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


def check_too_large(scenario: Scenario) -> Iterator[Diagnostic]:
    findings = []
    for use, size in zip(layer_uses(scenario), _sizes(scenario), strict=True):
        layer = use.layer
        if size is None or not _over_memory(size):
            continue
        found = diagnostic(
            TOO_LARGE,
            f"layer {layer.name}'s problem needs about {_bytes(size.memory_bytes)}, more than "
            f"the {_bytes(MAX_MEMORY_BYTES)} limit ({describe(size)})",
            layer.span,
            _hint(size, layer.name),
            [_NOTE],
        )
        findings.append((found, use.controller_name))
    yield from grouped(findings)


RULES = (
    Rule(TOO_SLOW, check_too_slow),
    Rule(TOO_LARGE, check_too_large),
)
