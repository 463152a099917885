"""The QP backends atcctl knows, without importing any of them: one small registry.

Each backend has its qpsolvers name, the module it needs, the settings that make it accurate
enough for SQP, and whether it takes box bounds natively. Clarabel does not: qpsolvers turns
every bound, infinite ones too, into a constraint row, so for it only the finite bounds become
rows (atcctl/control/qp.py). Lint asks here which backends are installed: it must not pay for
importing scipy and qpsolvers (docs/architecture.md, "Start-up").
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Backend:
    name: str
    native_bounds: bool
    settings: dict[str, Any] = field(default_factory=dict)
    module: str = ""  # the package qpsolvers imports for it (default: the name)


BACKENDS: dict[str, Backend] = {
    b.name: b
    for b in (
        Backend("piqp", True, {"eps_abs": 1e-9, "eps_rel": 1e-10, "backend": "sparse"}),
        # faer, Clarabel's default linear solver, was 6x slower than qdldl on our QPs.
        Backend(
            "clarabel",
            False,
            {
                "direct_solve_method": "qdldl",
                "tol_gap_abs": 1e-9,
                "tol_gap_rel": 1e-9,
                "tol_feas": 1e-9,
            },
        ),
        Backend(
            "osqp", True, {"eps_abs": 1e-9, "eps_rel": 1e-9, "polish": True, "max_iter": 100_000}
        ),
        Backend("proxqp", True, {"eps_abs": 1e-9, "backend": "sparse"}, "proxsuite"),
        Backend("highs", True, {}, "highspy"),
        Backend("daqp", True, {}),
        Backend("cvxopt", False, {}),
        Backend("ecos", False, {}),
        Backend("scs", True, {"eps_abs": 1e-9, "eps_rel": 1e-9}),
        Backend("quadprog", False, {}),
        Backend("qpalm", True, {}),
        Backend("gurobi", True, {}, "gurobipy"),
        Backend("mosek", True, {}),
    )
}

# Measured in benchmarks/sqp.py (see the issue note): piqp was faster at equal accuracy.
DEFAULT_BACKEND = "piqp"
FALLBACK_BACKEND = "clarabel"

# The package each other qpsolvers backend imports (qpsolvers/solvers/*_.py), for the check
# that does not import them.
_OTHER_MODULES = {
    "copt": "coptpy",
    "hpipm": "hpipm_python",
    "jaxopt_osqp": "jaxopt",
    "kvxopt": "kvxopt",
    "nppro": "nppro",
    "pdhcg": "pdhcg",
    "pyqpmad": "pyqpmad",
    "qpax": "qpax",
    "qpoases": "qpoases",
    "qpswift": "qpSWIFT",
    "qtqp": "qtqp",
    "sip": "sip_qp_python",
}


def _found(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def backends_present() -> list[str]:
    """The qpsolvers backends whose packages are installed, sorted, found without importing
    them (qpsolvers' own list imports every one): what lint checks a layer's ``qp`` against."""
    if not _found("qpsolvers"):
        return []
    modules = {name: b.module or name for name, b in BACKENDS.items()} | _OTHER_MODULES
    return sorted(name for name, module in modules.items() if _found(module))
