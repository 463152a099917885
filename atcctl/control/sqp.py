"""Our SQP for one layer's NLP (docs/control.md, "SQP over qpsolvers").

Each iteration linearizes at the current plan, solves the sparse QP (atcctl/control/ocp/) with a
qpsolvers backend, and takes a backtracking line search on an exact ℓ1 merit function in which
the states are re-simulated from the new inputs (a "rollout": every iterate is a flyable plan).
The Hessian is the norm term's plus the dynamics' curvature weighted by the costates (the QP's
equality multipliers; the cost's adjoint on the first iteration), each block clipped to PSD.

It stops when the KKT residual at the current plan (with the QP's multipliers) is below the
tolerance, or when the merit function stops decreasing, or at the iteration cap. A QP
that is infeasible or fails sends the solve to elastic mode: every inequality row gets a slack
with a large exact penalty, so a QP always exists; the result says so. Nothing here raises for a
hard problem: the result carries the status.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from atcctl.control.backends import DEFAULT_BACKEND, FALLBACK_BACKEND
from atcctl.control.ocp import INPUT_REGULARIZATION, STATE_SCALE, Array, IntArray, Ocp, QpBuilder
from atcctl.control.ocp.geometry import give_way
from atcctl.control.ocp.sparsity import (
    SCREEN_MARGIN_M,
    components,
    conflict_clusters,
    near_pairs,
)
from atcctl.control.qp import Qp, QpResult, solve_qp
from atcctl.model.scenario import SqpMode

ELASTIC_PENALTY = 1e4  # per km (or 10 m/s) of violation, in the scaled cost (order one)
ARMIJO = 1e-4
GIVE_WAY_S = 40.0  # the start plan's right turn of an aircraft giving way (give_way_start)
ACTIVE_Z = 1e-6  # relative to the largest: a row with a smaller multiplier is not active
# The merit's rounding, relative to it: the rollouts' sums put it near 2.5e-13 (two plans 4e-8
# apart on benchmarks/sqp.py's 50-aircraft case differed by 3.5e-10 in a merit of 1417, the
# wrong way). Armijo's test allows it, as IPOPT's allows 10 eps |phi|: a Newton step close to
# the solution predicts a decrease below it, and was rejected by rounding alone.
MERIT_ROUNDING = 1e-12
MIN_STEP = 1.0 / 1024
WATCHDOG_STEPS = 4
ZERO_INPUT_TOL = 1e-7  # relative to the input's bound: smaller L1-weighted inputs are exactly 0
FEASIBLE_M = 1e-3  # a plan violating a constraint by more than this (m) is infeasible
LOCAL_KKT = 0.1  # the KKT residual below which the QP may get the circles' curvature
# A solve whose merit no longer decreases is stalled only if its KKT residual stopped falling
# too: the best of its last STALL_WINDOW QPs not KKT_FALLING below the best before them.
# Without the curvature (Clarabel takes no indefinite Hessian) the 10-aircraft benchmark's
# clusters converged linearly at 0.61 per QP, crossing traffic's at 0.74; a test of the last QP
# alone (falling by 0.7 per QP) called such solves stalled on the way, and one whose line
# search cut a step near the solution (the rollout's second-order change of the positions,
# Maratos) a QP before its residual halved.
KKT_FALLING = 0.7
STALL_WINDOW = 3
SCREEN_PASSES = 4  # solves with screened pair rows before one with every row within reach
# Where full steps repeat themselves (each within ALIGNED of the last's direction), the proximal
# weight (ocp.INPUT_REGULARIZATION) is all that bounds them: along a direction in which the
# cost is linear — accelerations moved between steps under an active speed bound — 100- and
# 200-aircraft traffic crept at a constant step and a constant KKT residual of 1e-5 until the
# iteration cap. Each such step lowers the weight tenfold (to MIN_REGULARIZATION); a step the
# line search cuts restores it.
ALIGNED = 0.95
MIN_REGULARIZATION = 1e-9
# RTI (mode rti) keeps its one QP's plan when that QP was a real-time step: its KKT residual at
# the warm start at most RTI_KKT, the plan violating no constraint by more than RTI_VIOLATION_M.
# Riding a forbidden area's edge, one QP's plan is a few centimetres inside it (the circle's
# second-order term: RTI's own error, corrected by the next solve); a new conflict or an area
# entering the horizon leaves it hundreds of metres inside, far from the solution (KKT residual
# 5 to 1e5). There the solve goes on as a full one (benchmarks/rti.py).
RTI_KKT = 1.0
RTI_VIOLATION_M = 0.1
CURVED_STEP_RATIO = 10.0  # a curved step this much longer than the last step is not local


class SqpStatus(StrEnum):
    SOLVED = "solved"  # step and KKT residual below tolerance
    STALLED = "stalled"  # the merit function stopped decreasing first
    MAX_ITERATIONS = "max_iterations"
    RTI = "rti"  # real-time iteration: one QP by design
    FAILED = "failed"  # no QP could be solved, even elastic: the plan is the initial guess

    @property
    def usable(self) -> bool:
        return self is not SqpStatus.FAILED


@dataclass(frozen=True)
class SqpOptions:
    mode: SqpMode = SqpMode.FULL
    tolerance: float = 1e-6
    max_iterations: int = 50
    qp: str = DEFAULT_BACKEND
    fallback: str | None = FALLBACK_BACKEND
    restarts: int = 8  # alternative starting plans tried when a solve ends infeasible


@dataclass(frozen=True)
class SqpResult:
    status: SqpStatus
    inputs: Array  # (n, N, 2)
    states: Array  # (n, N+1, 4)
    objective: float  # the exact cost J
    violation: float  # largest constraint violation, m or m/s
    kkt: float  # KKT residual at the returned plan (scaled units)
    iterations: int  # QPs solved
    build_time: float  # s, assembling QPs
    solve_time: float  # s, inside the QP backend
    total_time: float  # s, the whole solve
    # The same three as CPU time of the solving thread (time.thread_time): the solve and its QP
    # backends run in the calling thread and BLAS is single-threaded (atcctl/__init__.py), so
    # this is the solve's whole CPU cost, and unlike wall time it does not grow when other
    # processes share the cores.
    build_cpu_time: float
    solve_cpu_time: float
    total_cpu_time: float
    elastic: bool  # some QP needed elastic mode
    backend: str
    costates: Array  # (n, N, 4): multipliers of the dynamics, to warm-start the next solve

    @property
    def ok(self) -> bool:
        return self.status.usable


def shift(inputs: Array) -> Array:
    """The previous plan shifted one step, its last input repeated: the next warm start."""
    return np.concatenate([inputs[:, 1:], inputs[:, -1:]], axis=1)


def initial_guess(ocp: Ocp) -> Array:
    """Straight flight at the present speed. Conflicts it runs into are resolved by the
    linearization (ties turn right: see ocp.geometry.tangent)."""
    return ocp.clip(np.zeros((ocp.n_aircraft, ocp.horizon, 2)))


def _kkt_residual(qp: Qp, res: QpResult, point: Array) -> float:
    """KKT residual of the NLP at the current plan (``point``: zero steps, the L1 slacks at
    their values) with the QP's multipliers: stationarity, complementarity and primal
    feasibility of the linearization there. The Hessian's term P·x is zero at such a point
    (P has no entries in the slacks' columns: QpBuilder._hessian), so a linearization
    whose Hessian is still empty (QpBuilder.linearize) will do."""
    x = (
        point
        if point.size == qp.q.size
        else np.concatenate([point, np.zeros(qp.q.size - point.size)])
    )
    grad = qp.q + qp.A.T @ res.y + qp.G.T @ res.z + res.z_box
    residual = float(np.max(np.abs(grad), initial=0.0))
    if qp.h.size:
        slack = qp.h - qp.G @ x
        residual = max(
            residual, float(np.max(np.abs(res.z * slack))), float(np.max(-slack, initial=0.0))
        )
    gap = np.where(res.z_box > 0, qp.ub - x, x - qp.lb)
    finite = np.isfinite(gap)
    if finite.any():
        residual = max(residual, float(np.max(np.abs(res.z_box[finite] * gap[finite]))))
    return residual


ClusterJob = tuple[Ocp, Array, Array | None]  # a cluster's problem, start plan and costates
# solves each cluster of a batch (solve_cluster), independent of one another, in their order
ClusterSolver = Callable[[Sequence[ClusterJob], SqpOptions], list[SqpResult]]


def solve_clusters(jobs: Sequence[ClusterJob], options: SqpOptions) -> list[SqpResult]:
    """Each of ``jobs`` solved by :func:`solve_cluster`, one after another, in this process."""
    return [solve_cluster(ocp, guess, options, costates) for ocp, guess, costates in jobs]


def solve(
    ocp: Ocp,
    guess: Array | None = None,
    options: SqpOptions | None = None,
    costates: Array | None = None,
    clusters: ClusterSolver | None = None,
) -> SqpResult:
    """Solve from ``guess`` (default: straight flight).

    The aircraft that no pair row joins (sparsity.conflict_clusters: pairs that the start
    plan does not bring within δ + SCREEN_MARGIN_M) are independent problems, each solved
    alone: the cost is a sum over the aircraft and only separation couples them. When the plans
    found bring two clusters' aircraft into conflict, those clusters are solved again together,
    from the plans found, until no conflict is left between clusters. ``clusters`` solves each
    round's clusters (default :func:`solve_clusters`; atcctl.control.pool's on its processes):
    each is a pure function of its job, so where they are solved changes no bit."""
    opts = options or SqpOptions()
    solve_all = clusters or solve_clusters
    start = ocp.clip(guess if guess is not None else initial_guess(ocp))
    groups = conflict_clusters(ocp, start)
    if len(groups) == 1:
        return solve_cluster(ocp, guess, opts, costates)
    solved: dict[tuple[int, ...], SqpResult] = {}
    parts: list[SqpResult] = []
    inputs, lam = start, costates
    while True:
        todo = [group for group in groups if tuple(group) not in solved]
        jobs = [(ocp.subset(g), inputs[g], None if lam is None else lam[g]) for g in todo]
        for group, result in zip(todo, solve_all(jobs, opts), strict=True):
            solved[tuple(group)] = result
            parts.append(result)
        merged = _merged(ocp, [(g, solved[tuple(g)]) for g in groups], parts)
        joined = _joined_clusters(ocp, groups, merged.states)
        if joined is None:
            return merged
        groups, inputs, lam = joined, merged.inputs, merged.costates


# the status of a solve made of several: the worst of its parts'
_WORST_FIRST = (
    SqpStatus.FAILED,
    SqpStatus.MAX_ITERATIONS,
    SqpStatus.STALLED,
    SqpStatus.RTI,
    SqpStatus.SOLVED,
)


def _merged(
    ocp: Ocp, results: Sequence[tuple[IntArray, SqpResult]], parts: Sequence[SqpResult]
) -> SqpResult:
    """One result from the clusters' ``results`` (each with its aircraft), with the time and
    QPs of all ``parts`` (every cluster solve, also those superseded by a joint one)."""
    n, big_n = ocp.n_aircraft, ocp.horizon
    inputs, states, costates = (
        np.zeros((n, big_n, 2)),
        np.zeros((n, big_n + 1, 4)),
        np.zeros((n, big_n, 4)),
    )
    for group, r in results:
        inputs[group], states[group], costates[group] = r.inputs, r.states, r.costates
    status = min((r.status for _, r in results), key=_WORST_FIRST.index)
    return summed(
        SqpResult(
            status=status,
            inputs=inputs,
            states=states,
            objective=ocp.cost(inputs, states),
            violation=ocp.violation(states),
            kkt=max(r.kkt for _, r in results),
            iterations=0,
            build_time=0.0,
            solve_time=0.0,
            total_time=0.0,
            build_cpu_time=0.0,
            solve_cpu_time=0.0,
            total_cpu_time=0.0,
            elastic=any(r.elastic for _, r in results),
            backend=results[0][1].backend,
            costates=costates,
        ),
        parts,
    )


def _joined_clusters(ocp: Ocp, groups: Sequence[IntArray], states: Array) -> list[IntArray] | None:
    """The clusters with every two whose aircraft ``states`` bring into conflict joined (in the
    order of their first aircraft), or None when there is no such pair."""
    assert ocp.separation_m is not None
    label = np.zeros(ocp.n_aircraft, dtype=np.int64)
    for k, group in enumerate(groups):
        label[group] = k
    i, j = np.triu_indices(ocp.n_aircraft, 1)
    violated = ocp.violation_terms(states)["separation"].max(axis=1) > FEASIBLE_M
    across = violated & (label[i] != label[j])
    if not across.any():
        return None
    # the graph of the aircraft: each cluster a star, plus the conflicts across clusters
    within_i = np.concatenate([np.full(g.size - 1, g[0]) for g in groups])
    within_j = np.concatenate([g[1:] for g in groups])
    return components(
        ocp.n_aircraft,
        np.concatenate([within_i, i[across]]).astype(np.int64),
        np.concatenate([within_j, j[across]]).astype(np.int64),
    )


def solve_cluster(
    ocp: Ocp, guess: Array | None, opts: SqpOptions, costates: Array | None
) -> SqpResult:
    """Solve all the aircraft together from ``guess``. When that ends infeasible — the SQP is
    a local method, and a plan through a 2 km gap cannot become a plan around an area by small
    steps — it is tried again from a few deterministic alternatives (each conflicting aircraft
    turning hard right, then hard left, at first), and the best plan is returned.

    In RTI mode a solve whose one QP was no real-time step (RTI_KKT, RTI_VIOLATION_M) has gone
    on as a full one (_solve_once), and is restarted like one: one QP from a warm start that
    a new conflict or an area invalidates is a linearization far from the solution, and its
    plan is flown (benchmarks/rti.py: with one QP regardless, 10 of 57 closed loops of the
    examples left 1 % of the full SQP's path, four with a new LoS)."""
    first = _solve_screened(ocp, guess, opts, costates)
    if first.violation <= FEASIBLE_M or first.status is SqpStatus.RTI or opts.restarts == 0:
        return first
    best, tried = first, [first]
    for alternative in _alternatives(ocp, first)[: opts.restarts]:
        trial = _solve_screened(ocp, alternative, opts, None)
        tried.append(trial)
        if (trial.violation, trial.objective) < (best.violation, best.objective):
            best = trial
        if best.violation <= FEASIBLE_M:
            break
    return replace(summed(best, tried), elastic=True)


def summed(result: SqpResult, parts: Sequence[SqpResult]) -> SqpResult:
    """``result`` with the time and the QPs of all ``parts`` (the solves it was chosen from),
    elastic if any of them was."""
    return replace(
        result,
        total_time=sum(p.total_time for p in parts),
        build_time=sum(p.build_time for p in parts),
        solve_time=sum(p.solve_time for p in parts),
        total_cpu_time=sum(p.total_cpu_time for p in parts),
        build_cpu_time=sum(p.build_cpu_time for p in parts),
        solve_cpu_time=sum(p.solve_cpu_time for p in parts),
        iterations=sum(p.iterations for p in parts),
        elastic=any(p.elastic for p in parts),
    )


def _solve_screened(
    ocp: Ocp, guess: Array | None, opts: SqpOptions, costates: Array | None
) -> SqpResult:
    """One solve whose QPs have pair rows only where the start plan brings the pair near
    (sparsity.prune): with many aircraft most pairs within reach never come near, and their
    rows filled the QP's factorization. When the plan found violates the separation of a pair
    at a step that had no row, the solve goes on from that plan with those rows added (the
    plans screened by accumulate, so it ends)."""
    start = ocp.clip(guess if guess is not None else initial_guess(ocp))
    near = [ocp.rollout(start)]
    parts: list[SqpResult] = []
    while True:
        # after SCREEN_PASSES, every row within reach (a guard: each pass covers the pairs its
        # plan violates, so they cannot come back uncovered)
        screen = near if len(parts) < SCREEN_PASSES else []
        result, near = _solve_once(ocp, start, opts, costates, screen)
        parts.append(result)
        if (
            result.status is SqpStatus.RTI
            or not screen
            or not _unscreened_conflicts(ocp, near, result.states)
        ):
            break
        near = [*near, result.states]
        start, costates = result.inputs, result.costates
    if len(parts) == 1:
        return result
    return summed(result, parts)


def _unscreened_conflicts(ocp: Ocp, near: Sequence[Array], states: Array) -> bool:
    """Whether ``states`` violate the separation of a pair at a step that the plans in ``near``
    gave no row."""
    if ocp.separation_m is None or ocp.n_aircraft < 2:
        return False
    violated = ocp.violation_terms(states)["separation"] > FEASIBLE_M  # (pairs, N)
    if not violated.any():
        return False
    return bool(np.any(violated & ~near_pairs(ocp, near)))


def _alternatives(ocp: Ocp, result: SqpResult) -> list[Array]:
    """Other starting plans for an infeasible result: each aircraft in a violated constraint in
    turn, turning at its full rate for the first steps (≈45° of heading), right then left, the
    others keeping the plan found."""
    terms = ocp.violation_terms(result.states)
    conflicted = np.zeros(ocp.n_aircraft, dtype=bool)
    if "forbidden" in terms:
        conflicted |= terms["forbidden"].max(axis=(1, 2)) > FEASIBLE_M
    if "separation" in terms:
        i, j = np.triu_indices(ocp.n_aircraft, 1)
        hit = terms["separation"].max(axis=1) > FEASIBLE_M
        conflicted[i[hit]] = True
        conflicted[j[hit]] = True
    if "setpoints" in terms:
        conflicted[ocp.sp_aircraft[terms["setpoints"] > FEASIBLE_M]] = True
    if not ocp.free[1] or ocp.u_max[1] <= 0:
        return []
    steps = int(min(ocp.horizon, max(1, np.ceil(np.pi / 4 / (ocp.u_max[1] * ocp.period_s)))))
    out = []
    for a in (int(k) for k in np.flatnonzero(conflicted)):
        for rate in (ocp.u_max[1], ocp.u_min[1]):
            plan = result.inputs.copy()
            plan[a, :, 1] = 0.0
            plan[a, :steps, 1] = rate
            out.append(ocp.clip(plan))
    return out


def _solve_once(
    ocp: Ocp,
    guess: Array | None,
    opts: SqpOptions,
    costates: Array | None,
    near: Sequence[Array] = (),
) -> tuple[SqpResult, list[Array]]:
    """One SQP solve, and the plans its pair rows were screened by: ``near`` and those of its
    iterates that brought a pair without rows within δ + SCREEN_MARGIN_M / 2 (empty ``near``:
    every pair row within reach, no screening)."""
    start = time.perf_counter()
    start_cpu = time.thread_time()
    inputs = ocp.clip(guess if guess is not None else initial_guess(ocp))
    states = ocp.rollout(inputs)
    shape = (ocp.n_aircraft, ocp.horizon, 4)
    lam = (
        costates
        if costates is not None and costates.shape == shape
        else (ocp.adjoint_costates(inputs, states))
    )
    screen = list(near)
    builder = QpBuilder(ocp, screen)
    covered = _covered(ocp, screen)
    obj = ocp.objective_scale
    rho = 1.0  # merit penalty, raised to exceed the inequality multipliers
    elastic = False
    build_time = solve_time = 0.0
    build_cpu = solve_cpu = 0.0
    iterations = 0
    kkt = float("inf")
    backend = opts.qp
    status = SqpStatus.MAX_ITERATIONS
    stagnated = False
    # the plan saved, the steps left, and (Maratos) the line search skipped: step, merit, slope
    watchdog: tuple[Array, Array, int, tuple[Array, float, float] | None] | None = None
    relaxed_kkt = LOCAL_KKT  # below this KKT residual a rejected full step goes to the watchdog
    rti = opts.mode is SqpMode.RTI  # one QP, until that QP's plan is not a real-time step

    def rti_done(plan_states: Array) -> bool:
        """In RTI mode, whether the solve ends at this plan after one QP: a real-time step."""
        return kkt <= RTI_KKT and ocp.violation(plan_states) <= RTI_VIOLATION_M

    def merit(u: Array, x: Array) -> float:
        return obj * ocp.cost(u, x) + rho * ocp.scaled_violation_sum(x)

    def linearize(penalty: float | None) -> Qp:
        nonlocal build_time, build_cpu
        t0, c0 = time.perf_counter(), time.thread_time()
        lin = builder.linearize(inputs, states, penalty)
        build_time += time.perf_counter() - t0
        build_cpu += time.thread_time() - c0
        return lin

    def with_hessian(lin: Qp, z: Array | None) -> Qp:
        nonlocal build_time, build_cpu
        t0, c0 = time.perf_counter(), time.thread_time()
        qp = builder.with_hessian(lin, inputs, states, lam, z)
        build_time += time.perf_counter() - t0
        build_cpu += time.thread_time() - c0
        return qp

    def build(penalty: float | None, z: Array | None) -> Qp:
        return with_hessian(linearize(penalty), z)

    def solved(qp: Qp) -> QpResult:
        nonlocal solve_time, solve_cpu
        res = solve_qp(qp, opts.qp, opts.fallback)
        solve_time += res.solve_time
        solve_cpu += res.solve_cpu_time
        return res

    def qp_at(penalty: float | None, z: Array | None) -> tuple[Qp, QpResult]:
        qp = build(penalty, z)
        return qp, solved(qp)

    # The circles' curvature (QpBuilder._circle_curvature) is for the local phase: after a full
    # step to a feasible plan with a KKT residual below ``local_kkt``, and after every curved
    # step taken. Far from a solution its multipliers are large and its Hessian indefinite, and
    # the steps it gives run to the input bounds. A curved QP that fails, whose step the model
    # curves down along while it is longer than the last step taken, or that is
    # CURVED_STEP_RATIO times the last step, is replaced by the convex QP; one whose step the
    # line search rejects costs its iteration. Either way the local phase starts again only at
    # half the KKT residual it failed at. A curved QP holds the rows the last QP held active as
    # equalities (_on_active_set): with them all as inequalities the interior point found the
    # indefinite QP's far solutions, at the input bounds; on crossing traffic that local
    # phase halved the QPs of most solves that had stalled.
    last: QpResult | None = None  # the last QP's solution (its z: the curvature's multipliers)
    local_phase = False
    local_kkt = LOCAL_KKT
    kkts: list[float] = []  # each QP's KKT residual at its plan
    last_step = np.inf
    previous_du: Array | None = None

    def search(
        du: Array, phi0: float, slope: float, t: float, stop_at_full: bool
    ) -> tuple[float, Array, Array, float, bool]:
        """Backtracking from step ``t`` along ``du`` until Armijo's test passes (or, with
        ``stop_at_full``, at the full step only): the step, plan, states, merit and whether
        it passed."""
        while True:
            trial = ocp.clip(inputs + t * du)
            trial_states = ocp.rollout(trial)
            phi = merit(trial, trial_states)
            if _armijo(phi, phi0, slope, t):
                return t, trial, trial_states, phi, True
            if stop_at_full or t / 2 < MIN_STEP:
                return t, trial, trial_states, phi, False
            t *= 0.5

    def rescreened(plan_states: Array) -> bool:
        """Whether ``plan_states`` bring a pair without rows near: then they join the plans
        screened by, and the QPs from here on have those rows (the last QP's multipliers,
        on the old rows, no longer apply)."""
        nonlocal builder, covered, last, local_phase
        if covered is None or not _uncovered(ocp, covered, plan_states):
            return False
        screen.append(plan_states)
        regularization = builder.regularization
        builder, covered = QpBuilder(ocp, screen), _covered(ocp, screen)
        builder.regularization = regularization
        last, local_phase = None, False
        return True

    while iterations < opts.max_iterations:
        in_elastic = elastic and ocp.violation(states) > 0  # back to exact once feasible
        penalty = ELASTIC_PENALTY if in_elastic else None
        curved = local_phase
        lin = linearize(penalty)
        if last is not None and last.z.size == lin.h.size and last.z_box.size == lin.q.size:
            # The NLP's KKT residual at this plan with the last QP's multipliers (their estimate
            # for the plan its step led to), from this QP's gradients: for a converging SQP it
            # falls with the square of the step, whereas the residual with this QP's own
            # multipliers is about the size of its step's curvature term, P·d, and near the
            # solution sits at the rounding floor of the rollouts.
            here = _kkt_residual(lin, last, builder.reference_point(inputs))
            if here <= opts.tolerance:
                kkt = here
                status = SqpStatus.SOLVED
                break
        qp = with_hessian(lin, last.z if curved and last is not None else None)
        if curved and last is not None and last.z.size == qp.h.size:
            res = _on_active_set(qp, last, solved)
        else:
            res = solved(qp)
        step = float(np.abs(builder.step_inputs(res.x)).max()) if res.found else np.inf
        if curved and (
            not res.found
            or (float(res.x @ (qp.P @ res.x)) < 0.0 and step > last_step)
            or step > CURVED_STEP_RATIO * last_step
        ):
            # a backend that cannot take the indefinite Hessian, or a step along which the
            # model curves down and that is longer than the last, or one far longer than the
            # last (it is not near a minimum): the convex QP. A shorter step is kept where
            # the model curves down along it: where the cost is flat (only the terminal
            # distance, and straight toward the target) the pair's own curvature is all
            # there is, and without it the convex steps circled a 2-aircraft solution of
            # the 50's at a KKT residual of 1e-4..3e-3 until the solve stalled.
            curved = False
            local_kkt = 0.5 * kkt  # the last iterate's: try again only closer
            qp, res = qp_at(penalty, None)
        if not res.found and not in_elastic:
            elastic = True
            qp, res = qp_at(ELASTIC_PENALTY, None)
        iterations += 1
        if not res.found:
            status = SqpStatus.FAILED if iterations == 1 else SqpStatus.STALLED
            break
        last = res
        backend = res.backend
        lam = -res.y.reshape(shape) / STATE_SCALE
        kkt = _kkt_residual(qp, res, builder.reference_point(inputs))
        du = builder.step_inputs(res.x)
        # The KKT residual alone decides: the step need not vanish where the cost is flat (inputs
        # after the terminal step of a shrinking horizon have no cost at all).
        if kkt <= opts.tolerance:
            status = SqpStatus.SOLVED
            # The converged QP's own step is tiny and nearly exact: taking it makes the plan
            # feasible to second order (1e-3 km of tolerance would otherwise be 1 m of slack).
            du = builder.step_inputs(res.x)
            trial = ocp.clip(inputs + du)
            trial_states = ocp.rollout(trial)
            before = merit(inputs, states)
            if ocp.violation(trial_states) <= ocp.violation(states) and merit(
                trial, trial_states
            ) <= before + 1e-9 * (1.0 + abs(before)):
                inputs, states = trial, trial_states
            break
        kkts.append(kkt)
        if stagnated and not _kkt_falls(kkts):
            # The merit function stopped decreasing, and the KKT residual with it (this QP's
            # included): a stopping test that cannot pass (a first point already inside a
            # circle) must not run the solve to the iteration cap.
            status = SqpStatus.STALLED
            break
        if res.z.size:
            # well above the multipliers: an infeasible plan must first become feasible
            rho = max(rho, 10.0 * float(np.max(res.z)))
        phi0 = merit(inputs, states)
        slope = builder.model_decrease(res.x, inputs, states) - rho * ocp.scaled_violation_sum(
            states
        )
        # Near a solution, a full step that the merit rejects is taken anyway under the
        # watchdog (the Maratos effect: the rollout's second-order change of the positions
        # raises the separation terms while the step is a good one); if it does not pay off,
        # the line search it skipped is done from the saved plan.
        relax = watchdog is None and kkt <= relaxed_kkt and ocp.violation(states) <= FEASIBLE_M
        t, trial, trial_states, phi, accepted = search(du, phi0, slope, 1.0, stop_at_full=relax)
        relaxed = relax and not accepted
        if not accepted and covered is not None and rescreened(ocp.rollout(ocp.clip(inputs + du))):
            # The step runs into pairs that the plans screened by kept apart: no row held it,
            # and no step along it lowers the merit. The same plan's QP again, with rows for
            # them.
            continue
        if curved and not accepted and not relaxed:
            local_kkt = 0.5 * kkt
            local_phase = False
            continue
        local_phase = (curved and accepted) or (
            accepted
            and t == 1.0
            and watchdog is None
            and kkt <= local_kkt
            and ocp.violation(trial_states) <= FEASIBLE_M
        )
        if watchdog is not None:
            saved_inputs, saved_states, left, skipped = watchdog
            if accepted and phi < merit(saved_inputs, saved_states):
                watchdog = None  # the detour paid off
            elif left == 0 or not accepted:
                inputs, states = saved_inputs, saved_states  # it did not: back to the best plan
                watchdog = None
                if skipped is None:
                    status = SqpStatus.STALLED
                    break
                relaxed_kkt = 0.5 * kkt  # relax again only closer
                _, back, back_states, _, passed = search(*skipped, 0.5, stop_at_full=False)
                if not passed:
                    status = SqpStatus.STALLED
                    break
                inputs, states = back, back_states
                stagnated, last, local_phase = False, None, False
                continue
            else:
                watchdog = (saved_inputs, saved_states, left - 1, skipped)
        if not accepted:
            if watchdog is not None or (rti and rti_done(states)):
                status = SqpStatus.STALLED  # (RTI: its feasible warm start)
                break
            rti = False
            # Watchdog (Chamberlain et al.): leaving a circle on the far side of its centre
            # first goes deeper, so no step along the QP direction lowers the merit. Take the
            # full step anyway and allow WATCHDOG_STEPS more; without a net decrease by then,
            # return to this plan.
            watchdog = (inputs, states, WATCHDOG_STEPS, (du, phi0, slope) if relaxed else None)
            trial = ocp.clip(inputs + du)
            trial_states = ocp.rollout(trial)
            phi = merit(trial, trial_states)
        decrease = phi0 - phi
        if accepted and t == 1.0:
            if previous_du is not None and _aligned(du, previous_du):
                builder.regularization = max(MIN_REGULARIZATION, 0.1 * builder.regularization)
            previous_du = du
        else:
            builder.regularization, previous_du = INPUT_REGULARIZATION, None
        last_step = t * float(np.abs(du).max()) if accepted else last_step
        inputs, states = trial, trial_states
        if rti:
            if rti_done(states):
                status = SqpStatus.RTI
                break
            rti = False  # a plan that breaks a constraint or moves far: the full SQP from here
        rescreened(states)  # a pair the plan now brings near gets its rows in the next QPs
        # One more QP at the new plan tells whether it is a solution or the solve is stuck.
        # A tiny decrease is convergence, not a stall, after a full curved step (a Newton step
        # near the solution) or while the KKT residual still falls (_kkt_falls): the merit
        # function is a sum over the aircraft, and with fifty its last decreases are below any
        # threshold relative to it.
        converging = curved and t == 1.0
        stagnated = (
            watchdog is None
            and not converging
            and decrease <= 1e-3 * opts.tolerance * (1.0 + abs(phi0))
        )

    if status is not SqpStatus.FAILED:
        inputs, states = _polish(ocp, inputs, states, merit)
    result = SqpResult(
        status=status,
        inputs=inputs,
        states=states,
        objective=ocp.cost(inputs, states),
        violation=ocp.violation(states),
        kkt=kkt,
        iterations=iterations,
        build_time=build_time,
        solve_time=solve_time,
        total_time=time.perf_counter() - start,
        build_cpu_time=build_cpu,
        solve_cpu_time=solve_cpu,
        total_cpu_time=time.thread_time() - start_cpu,
        elastic=elastic,
        backend=backend,
        costates=lam,
    )
    return result, screen


def _on_active_set(qp: Qp, last: QpResult, solved: Callable[[Qp], QpResult]) -> QpResult:
    """The QP with the rows that ``last`` held active as equalities (the local phase's EQP:
    its curvature is that of the Lagrangian on them, which near a solution is positive on
    their null space, where the whole QP's is not), the result put back on ``qp``'s rows."""
    z = last.z
    active = z > ACTIVE_Z * max(1.0, float(z.max(initial=0.0)))
    if not active.any():
        return solved(qp)
    rest = ~active
    eqp = replace(
        qp,
        A=sp.vstack([qp.A, qp.G[active]], format="csc"),
        b=np.concatenate([qp.b, qp.h[active]]),
        G=qp.G[rest],
        h=qp.h[rest],
    )
    res = solved(eqp)
    if not res.found:
        return res
    n_eq = qp.A.shape[0]
    full_z = np.zeros(qp.h.size)
    full_z[rest] = res.z
    full_z[active] = np.maximum(res.y[n_eq:], 0.0)
    return replace(res, y=res.y[:n_eq], z=full_z)


def give_way_start(ocp: Ocp, guess: Array | None) -> Array | None:
    """The start plan with the rules of the air's tie-break (geometry.give_way), which the
    controllers solve from: of each tied pair that the plan brings within the separation, the
    aircraft that has the other on its right starts turning right, at its full rate for
    GIVE_WAY_S, to pass behind. ``guess`` itself (None: straight flight) when no pair is tied.
    The SQP is free to undo the turn; what it decides is which local solution the solve
    reaches. Without it, two aircraft converging mirror-symmetrically at 15..60° found the
    symmetric one: both turned toward the other's heading, flew side by side out of the
    horizon's reach, and crossed only near their destinations (+8..87 % of path, or one not
    arriving). Head-on and overtaking pairs are left to the linearization's own tie (both
    turn right)."""
    if ocp.separation_m is None or ocp.n_aircraft < 2 or not ocp.free[1]:
        return guess
    start = ocp.clip(guess if guess is not None else initial_guess(ocp))
    near = (ocp.pair_distances(ocp.rollout(start)) < ocp.separation_m).any(axis=1)
    decided = give_way(ocp.x0, ocp.horizon * ocp.period_s, ocp.separation_m)
    pairs = np.flatnonzero(near & (decided != 0))
    if not pairs.size:
        return guess
    i, j = np.triu_indices(ocp.n_aircraft, 1)
    giving = np.unique(np.where(decided[pairs] > 0, i[pairs], j[pairs]))
    steps = min(ocp.horizon, math.ceil(GIVE_WAY_S / ocp.period_s))
    start[giving, :steps, 1] = np.maximum(start[giving, :steps, 1], ocp.u_max[1])
    return ocp.clip(start)


def _covered(ocp: Ocp, screen: Sequence[Array]) -> NDArray[np.bool_] | None:
    """(pairs, N): the pair rows that the plans in ``screen`` give the QP (sparsity.near_pairs),
    or None when nothing is screened (every pair within reach has rows)."""
    if not screen or ocp.separation_m is None or ocp.n_aircraft < 2:
        return None
    return near_pairs(ocp, screen)


def _uncovered(ocp: Ocp, covered: NDArray[np.bool_], states: Array) -> bool:
    """Whether ``states`` bring a pair within δ + SCREEN_MARGIN_M / 2 at a step that has no
    row: half the screening margin, so that a plan drifting toward a pair gets its rows before
    it reaches it."""
    assert ocp.separation_m is not None
    close = ocp.pair_distances(states) <= ocp.separation_m + 0.5 * SCREEN_MARGIN_M
    return bool(np.any(close & ~covered))


def _kkt_falls(kkts: Sequence[float]) -> bool:
    """Whether the KKT residuals of a solve's QPs still fall: the best of the last
    STALL_WINDOW KKT_FALLING below the best before them."""
    if len(kkts) <= STALL_WINDOW:
        return True
    return min(kkts[-STALL_WINDOW:]) <= KKT_FALLING * min(kkts[:-STALL_WINDOW])


def _aligned(a: Array, b: Array) -> bool:
    """Whether step ``a`` is within ALIGNED (cosine) of step ``b``'s direction."""
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    return na > 0 and nb > 0 and float(np.sum(a * b)) >= ALIGNED * na * nb


def _armijo(phi: float, phi0: float, slope: float, t: float) -> bool:
    """Armijo's sufficient decrease at step ``t`` from ``phi0`` along ``slope``, to within the
    merit's rounding."""
    return phi <= phi0 + ARMIJO * t * min(slope, 0.0) + MERIT_ROUNDING * (1.0 + abs(phi0))


def _polish(
    ocp: Ocp, inputs: Array, states: Array, merit: Callable[[Array, Array], float]
) -> tuple[Array, Array]:
    """Inputs whose L1 weight makes them unnecessary come out of an interior-point QP as ~1e-10,
    not 0: set them to exactly zero (and unchanged inputs to exactly their predecessor) when
    that does not make the plan worse."""
    w = ocp.weights
    scale = ocp.input_scale
    polished = inputs.copy()
    for c, (w_abs, w_change) in enumerate(((w.accel, w.accel_change), (w.turn, w.turn_change))):
        if not ocp.free[c]:
            continue
        tol = ZERO_INPUT_TOL * scale[c]
        if w_abs > 0:
            col = polished[:, :, c]
            col[np.abs(col) < tol] = 0.0
        if w_change > 0:
            for k in range(ocp.horizon):
                prev = ocp.u_prev[:, c] if k == 0 else polished[:, k - 1, c]
                close = np.abs(polished[:, k, c] - prev) < tol
                polished[close, k, c] = prev[close]
    if np.array_equal(polished, inputs):
        return inputs, states
    polished_states = ocp.rollout(polished)
    before, after = merit(inputs, states), merit(polished, polished_states)
    if after <= before + 1e-9 * (1.0 + abs(before)):
        return polished, polished_states
    return inputs, states
