"""Model-level lint: the thesis's design rules, checked on a compiled scenario.

Each family of rules lives in its own module and exports ``RULES``; this package runs them all.
Codes: E201–E203 structure and size limits, E204–W207 geometry, E210–E212 sampling of bi-level
controllers, W220–W221 level of detail (eq. 28), W230–W231 separation sampling (eqs. 31–34),
W240 feedback with wider local bounds, E250 an uninstalled QP backend, W260–E261 problem size,
W270–W271 a layer's compute delay, E280–W281 reactive controllers' bounds (docs/language.md,
"Diagnostics"; ``atcctl lint --explain CODE``).
"""

from __future__ import annotations

from atcctl.diagnostics import CodeInfo, Diagnostic, sort_key
from atcctl.lint import (
    delay,
    detail,
    feedback,
    geometry,
    reactive,
    sampling,
    separation,
    size,
    solver,
    structure,
)
from atcctl.lint.rule import Rule
from atcctl.model.scenario import Scenario

RULES: tuple[Rule, ...] = (
    *structure.RULES,
    *geometry.RULES,
    *sampling.RULES,
    *detail.RULES,
    *separation.RULES,
    *feedback.RULES,
    *solver.RULES,
    *size.RULES,
    *delay.RULES,
    *reactive.RULES,
)

RULE_INFOS: tuple[CodeInfo, ...] = tuple(rule.info for rule in RULES)


def rule_info(code: str) -> CodeInfo | None:
    """What ``atcctl lint --explain CODE`` shows; None for a code lint does not have."""
    wanted = code.strip().upper()
    return next((info for info in RULE_INFOS if info.code == wanted), None)


def _order(d: Diagnostic) -> tuple[str, int, int, str, str]:
    # The message breaks ties between findings of one code at one place, so the order never
    # depends on the order of rules or of blocks in the file.
    return (*sort_key(d), d.message)


def lint_scenario(scenario: Scenario) -> list[Diagnostic]:
    """Every rule's findings, sorted by place, then code."""
    found = [d for rule in RULES for d in rule.run(scenario)]
    return sorted(found, key=_order)


__all__ = ["RULES", "RULE_INFOS", "Rule", "lint_scenario", "rule_info"]
