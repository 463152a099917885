"""Solving a QP through qpsolvers, with a backend of the registry in atcctl/control/backends.py.

Clarabel takes no box bounds natively: qpsolvers turns every bound, infinite ones too, into a
constraint row, so for it only the finite bounds become rows here.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import qpsolvers
import scipy.sparse as sp
from numpy.typing import NDArray

from atcctl.control.backends import BACKENDS, Backend

Array = NDArray[np.float64]


class QpBackendError(Exception):
    """A QP backend that cannot be used; the message names the cause and the fix."""


def installed_backends() -> list[str]:
    """The backends qpsolvers could import here (it imports each to know)."""
    return list(qpsolvers.available_solvers)


def check_backend(name: str) -> Backend:
    """The backend ``name``, or QpBackendError saying how to get it."""
    if name not in qpsolvers.available_solvers:
        if name in qpsolvers.solvers.__all__ or name in BACKENDS:
            raise QpBackendError(
                f"QP backend '{name}' does not seem to be installed: pip install qpsolvers[{name}]"
                f" (installed: {', '.join(installed_backends())})"
            )
        raise QpBackendError(
            f"unknown QP backend '{name}': qpsolvers backends installed here are "
            + ", ".join(installed_backends())
        )
    return BACKENDS.get(name, Backend(name, True))


@dataclass(frozen=True)
class Qp:
    """minimize ½ xᵀPx + qᵀx  s.t.  Gx ≤ h,  Ax = b,  lb ≤ x ≤ ub (infinite bounds allowed)."""

    P: sp.csc_matrix
    q: Array
    G: sp.csc_matrix
    h: Array
    A: sp.csc_matrix
    b: Array
    lb: Array
    ub: Array


@dataclass(frozen=True)
class QpResult:
    found: bool
    x: Array
    y: Array  # equality multipliers
    z: Array  # inequality multipliers (≥ 0)
    z_box: Array  # bound multipliers: > 0 at an upper bound, < 0 at a lower one
    backend: str
    solve_time: float  # s, wall
    solve_cpu_time: float  # s, CPU time of the calling thread (the backend runs in it)


def _not_found(n: int, backend: Backend, seconds: float, cpu_seconds: float) -> QpResult:
    """The result of a QP the backend could not solve (it raised, or gave no finite x)."""
    return QpResult(
        False,
        np.zeros(n),
        np.zeros(0),
        np.zeros(0),
        np.zeros(n),
        backend.name,
        seconds,
        cpu_seconds,
    )


def _solve_with(backend: Backend, qp: Qp) -> QpResult:
    n = qp.q.shape[0]
    G, h, lb, ub = qp.G, qp.h, qp.lb, qp.ub
    box_rows: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None
    if not backend.native_bounds:
        # Only the finite bounds become rows: an infinite one is no constraint at all.
        upper = np.flatnonzero(np.isfinite(ub))
        lower = np.flatnonzero(np.isfinite(lb))
        eye = sp.identity(n, format="csr")
        G = sp.vstack([G, eye[upper], -eye[lower]], format="csc")
        h = np.concatenate([h, ub[upper], -lb[lower]])
        box_rows = (upper, lower)
    problem = qpsolvers.Problem(
        qp.P,
        qp.q,
        G,
        h,
        qp.A,
        qp.b,
        lb if backend.native_bounds else None,
        ub if backend.native_bounds else None,
    )
    start = time.perf_counter()
    # The backends (piqp, Clarabel) solve synchronously in this thread and BLAS is single-
    # threaded (atcctl/__init__.py), so the thread's CPU time is the solve's whole CPU cost;
    # unlike the process's, it leaves out other threads' (a progress bar's) work.
    start_cpu = time.thread_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a failed solve is reported through the result
        try:
            solution = qpsolvers.solve_problem(problem, solver=backend.name, **backend.settings)
        except MemoryError:
            # Not a failed solve: the fallback backend would try the same size again, and a
            # native one (Clarabel, Rust) aborts the process when it cannot allocate. The run
            # ends cleanly on it instead (atcctl/sim/run.py).
            raise
        except Exception:
            return _not_found(
                n, backend, time.perf_counter() - start, time.thread_time() - start_cpu
            )
    elapsed = time.perf_counter() - start
    elapsed_cpu = time.thread_time() - start_cpu
    found = (
        bool(solution.found) and solution.x is not None and bool(np.all(np.isfinite(solution.x)))
    )
    if not found:
        return _not_found(n, backend, elapsed, elapsed_cpu)
    x = np.asarray(solution.x, dtype=float)
    y = np.asarray(solution.y if solution.y is not None else np.zeros(qp.b.shape[0]), dtype=float)
    z_all = np.asarray(solution.z if solution.z is not None else np.zeros(G.shape[0]), dtype=float)
    if box_rows is None:
        z = z_all
        z_box = np.asarray(
            solution.z_box if solution.z_box is not None and solution.z_box.size else np.zeros(n),
            dtype=float,
        )
    else:
        m = qp.h.shape[0]
        upper, lower = box_rows
        z = z_all[:m]
        z_box = np.zeros(n)
        z_box[upper] += z_all[m : m + upper.size]
        z_box[lower] -= z_all[m + upper.size :]
    return QpResult(True, x, y, z, z_box, backend.name, elapsed, elapsed_cpu)


def solve_qp(qp: Qp, backend: str, fallback: str | None = None) -> QpResult:
    """Solve with ``backend``; if it fails and a fallback is given, with the fallback."""
    result = _solve_with(check_backend(backend), qp)
    if result.found or fallback is None or fallback == backend:
        return result
    if fallback not in qpsolvers.available_solvers:
        return result
    second = _solve_with(check_backend(fallback), qp)
    return QpResult(
        second.found,
        second.x,
        second.y,
        second.z,
        second.z_box,
        second.backend,
        result.solve_time + second.solve_time,
        result.solve_cpu_time + second.solve_cpu_time,
    )
