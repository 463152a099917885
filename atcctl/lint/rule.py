"""A lint rule: what ``--explain`` shows about a code, and the check that finds it."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from atcctl.diagnostics import CodeInfo, Diagnostic, Span
from atcctl.model.scenario import Scenario

Check = Callable[[Scenario], Iterable[Diagnostic]]


@dataclass(frozen=True)
class Rule:
    """One code. ``check`` yields only diagnostics with ``info.code`` and ``info.severity``."""

    info: CodeInfo
    check: Check

    @property
    def code(self) -> str:
        return self.info.code

    def run(self, scenario: Scenario) -> list[Diagnostic]:
        return list(self.check(scenario))


def diagnostic(
    info: CodeInfo,
    message: str,
    span: Span | None,
    hint: str | None = None,
    notes: Iterable[str] = (),
) -> Diagnostic:
    """A diagnostic of ``info``'s code and severity, so that a rule cannot mislabel its findings."""
    return Diagnostic(info.code, info.severity, message, span, hint, tuple(notes))
