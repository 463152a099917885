"""The solver a layer asks for: a QP backend named in ``sqp { qp NAME }`` must be installed."""

from __future__ import annotations

from collections.abc import Iterator

from atcctl.control.backends import backends_present
from atcctl.diagnostics import CodeInfo, Diagnostic, Severity, did_you_mean
from atcctl.lint.rule import Rule, diagnostic
from atcctl.model.scenario import Scenario

UNKNOWN_BACKEND = CodeInfo(
    code="E250",
    name="qp-backend",
    severity=Severity.ERROR,
    summary="a layer names a QP backend that is not installed",
    explanation=(
        "`sqp { qp NAME }` picks the qpsolvers backend that solves the layer's QPs. The name must "
        "be a qpsolvers backend installed in this environment (atcctl ships piqp, its default, "
        "and clarabel, the fallback). Install another with `pip install qpsolvers[NAME]`, or "
        "remove the setting to use the default."
    ),
)


def check_backends(scenario: Scenario) -> Iterator[Diagnostic]:
    installed = backends_present()
    for layer in scenario.layers:
        name = layer.sqp.qp
        if name is None or name in installed:
            continue
        guess = did_you_mean(name, installed)
        yield diagnostic(
            UNKNOWN_BACKEND,
            f"layer {layer.name} asks for the QP backend '{name}', which is not installed "
            f"(installed: {', '.join(installed)})",
            layer.spans.get("sqp", layer.span),
            f"did you mean '{guess}'?"
            if guess
            else f"pip install qpsolvers[{name}], or remove `qp` to use the default",
        )


RULES = (Rule(UNKNOWN_BACKEND, check_backends),)
