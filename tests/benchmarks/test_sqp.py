"""benchmarks/sqp.py's receding-horizon loops: the centralized cases that ended "stalled" end
solved (issue 12: "no 'stalled' in any case"), each backend on its own, as the benchmark runs
them."""

from __future__ import annotations

import pytest
from sqp import converging, receding

from atcctl.control import sqp


@pytest.mark.parametrize(
    ("n", "solves", "backend"),
    [
        # a 2-aircraft cluster at its third solve: only the terminal distance is flat along
        # the pair's circle, and the convex steps circled the solution at a KKT residual of
        # 1e-4..3e-3 (the curved step shorter than the last, and Armijo within rounding)
        (50, 5, "piqp"),
        # without the curvature (Clarabel refuses it) two clusters converged at 0.61 per QP
        (10, 25, "clarabel"),
    ],
)
def test_the_converging_cases_end_solved(n: int, solves: int, backend: str) -> None:
    loop = receding(converging(n), solves, sqp.SqpOptions(qp=backend, fallback=None))
    statuses = [r.status for r in loop.results]
    assert statuses == [sqp.SqpStatus.SOLVED] * solves
    assert max(r.violation for r in loop.results) <= sqp.FEASIBLE_M
