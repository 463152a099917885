"""benchmarks/sqp.py's receding-horizon loops: the centralized cases that ended "stalled" end
solved (issue 12: "no 'stalled' in any case"), each backend on its own, as the benchmark runs
them."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from sqp import converging, crossing, receding

from atcctl.control import sqp
from atcctl.control.ocp import Ocp


@pytest.mark.parametrize(
    ("make", "n", "solves", "backend"),
    [
        # a 2-aircraft cluster at its third solve: only the terminal distance is flat along
        # the pair's circle, and the convex steps circled the solution at a KKT residual of
        # 1e-4..3e-3 (the curved step shorter than the last, and Armijo within rounding)
        (converging, 50, 5, "piqp"),
        # without the curvature (Clarabel refuses it) two clusters converged at 0.61 per QP
        (converging, 10, 25, "clarabel"),
        # the fourth solve's 19-aircraft cluster: the line search cut two full steps near the
        # solution (Maratos), and the last QP's residual fell by 0.75, not 0.7
        (crossing, 25, 4, "piqp"),
    ],
)
def test_the_benchmark_cases_end_solved(
    make: Callable[[int], Ocp], n: int, solves: int, backend: str
) -> None:
    loop = receding(make(n), solves, sqp.SqpOptions(qp=backend, fallback=None))
    statuses = [r.status for r in loop.results]
    assert statuses == [sqp.SqpStatus.SOLVED] * solves
    assert max(r.violation for r in loop.results) <= sqp.FEASIBLE_M


def test_the_kkt_residual_falls_over_a_window() -> None:
    # linear convergence at 0.8 per QP falls by 0.51 over three: not a stall
    assert sqp._kkt_falls([0.8**k for k in range(10)])
    # flat for three QPs after the best: a stall
    assert not sqp._kkt_falls([1.0, 0.1, 0.1, 0.1, 0.1])
    # a rise after a fall still counts the best of the window
    assert sqp._kkt_falls([1.0, 0.5, 0.2, 0.3, 0.4])
    # too few QPs to tell
    assert sqp._kkt_falls([1.0, 1.0, 1.0])
