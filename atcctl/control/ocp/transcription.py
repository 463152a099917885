"""The QP of one solve at an SQP iterate: one method per family of rows, which build() assembles.

The QP is in multiple-shooting form (input and state steps, the linearized dynamics as equality
rows), sparse, in the scaled variables of scales.py. The L1 terms are exact through slack
variables. build() calls the row families in a fixed order, and the order is part of the result:
it numbers the rows and decides in which order duplicate entries are summed, hence the rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from atcctl.control.ocp.geometry import (
    PATH_GRID,
    closest_approach,
    exit_side,
    heading_at,
    relative_track,
    tangent,
    unit_vectors,
)
from atcctl.control.ocp.problem import (
    MIN_TERMINAL_DISTANCE,
    Ocp,
    input_changes,
    l1_terms,
    pair_index,
)
from atcctl.control.ocp.scales import LENGTH_SCALE, SPEED_SCALE, STATE_SCALE, Array, IntArray
from atcctl.control.ocp.sparsity import (
    Inequalities,
    Layout,
    Pattern,
    Triplets,
    closest_approach_rows,
    prune,
)
from atcctl.control.qp import Qp
from atcctl.model import dynamics

# A proximal weight on the scaled input steps: it keeps the QP strictly convex and, where the
# cost is flat (only the terminal distance: many input sequences reach the same point), picks
# the step nearest the plan instead of one the interior point wanders to across the flat set.
# It does not move the solution (a step, not an input, is weighted). At 1e-9 the crossing
# traffic of benchmarks/sqp.py oscillated at KKT residuals of 1e-4..1e-1 until its solves
# stalled. With the local phase's active set (sqp._on_active_set), 1e-4 and 3e-4 left 3 of
# its 20 solves unsolved and 1e-3 6 (its steps then crept along a flat descent).
INPUT_REGULARIZATION = 3e-4


class QpBuilder:
    """Builds the QP of one solve at each SQP iterate. The pruned rows and the column layout are
    fixed for the solve; only values change between iterations."""

    def __init__(self, ocp: Ocp, near: Sequence[Array] = ()) -> None:
        self.ocp = ocp
        self.free_idx = np.flatnonzero(ocp.free)
        self.su = ocp.input_scale[self.free_idx]
        self.terms = l1_terms(ocp)
        self.layout = Layout.of(ocp.n_aircraft, ocp.horizon, self.free_idx.size, len(self.terms))
        self.rows = prune(ocp, near)
        self.cpa = closest_approach_rows(ocp, self.rows)
        self.obj = ocp.objective_scale
        self.regularization = INPUT_REGULARIZATION  # the proximal weight (the SQP may lower it)
        self.patterns: dict[str, Pattern] = {}
        # the circles' and pairs' tangent rows of the last QP built: where each lies in G, the
        # columns of the positions it constrains, and its curvature per unit multiplier
        self.circle_rows: list[_CircleRows] = []

    def build(
        self,
        inputs: Array,
        states: Array,
        costates: Array,
        elastic: float | None,
        multipliers: Array | None = None,
    ) -> Qp:
        """The QP at (inputs, states) with the dynamics' curvature weighted by ``costates``
        (n, N, 4); with ``elastic`` = ρ, every inequality row gets a slack penalized by ρ. With
        ``multipliers`` (the previous QP's inequality multipliers: the rows are fixed for the
        solve), the Hessian also has the curvature of the circles and pairs they hold."""
        return self.with_hessian(
            self.linearize(inputs, states, elastic), inputs, states, costates, multipliers
        )

    def linearize(self, inputs: Array, states: Array, elastic: float | None) -> Qp:
        """The QP at (inputs, states) with its Hessian left empty: what the KKT residual at the
        plan needs (sqp._kkt_residual), and all that a converged solve's last build is.
        :meth:`with_hessian` completes it."""
        eq = self._dynamics_rows(inputs, states)
        ineq = Inequalities()
        self.circle_rows = []
        self._speed_rows(ineq, states)
        self._forbidden_rows(ineq, states)
        self._separation_rows(ineq, states)
        self._closest_approach_rows(ineq, inputs, states)
        self._setpoint_rows(ineq, states)
        self._l1_rows(ineq, inputs)
        q = self._gradient(states)
        lb, ub = self._bounds(inputs)
        h_vec = np.concatenate(ineq.rhs) if ineq.rhs else np.zeros(0)
        if elastic is not None:
            q, lb, ub = self._elastic_columns(ineq, q, lb, ub, elastic)
        n_total, n_eq = q.size, self.layout.dx.size
        tag = self._tag(q)
        return Qp(
            P=sp.csc_matrix((n_total, n_total)),
            q=q,
            G=ineq.g.matrix((ineq.n_rows, n_total), self.patterns, "G" + tag),
            h=h_vec,
            A=eq.matrix((n_eq, n_total), self.patterns, "A" + tag),
            b=np.zeros(n_eq),
            lb=lb,
            ub=ub,
        )

    def with_hessian(
        self,
        lin: Qp,
        inputs: Array,
        states: Array,
        costates: Array,
        multipliers: Array | None = None,
    ) -> Qp:
        """The QP ``lin`` (this builder's last linearization, at the same plan) with its
        Hessian: the dynamics' curvature weighted by ``costates``, and with ``multipliers`` the
        circles' and pairs' (see build)."""
        p_mat = self._hessian(inputs, states, costates)
        if multipliers is not None:
            self._circle_curvature(p_mat, multipliers)
        n_total = lin.q.size
        # symmetric as built: every block is added whole, at (i, j) and at (j, i)
        hessian = p_mat.matrix((n_total, n_total), self.patterns, "P" + self._tag(lin.q))
        return replace(lin, P=hessian)

    def _tag(self, q: Array) -> str:
        """The pattern cache's name for the QP's column layout: with elastic columns or not."""
        return "elastic" if q.size > self.layout.n_vars else "exact"

    # --- equality rows ---

    def _dynamics_rows(self, inputs: Array, states: Array) -> Triplets:
        """dx_{k+1} − Ã_k dx_k − B̃_k du_k = 0, scaled by the state scale."""
        ocp, lay = self.ocp, self.layout
        n, big_n = ocp.n_aircraft, ocp.horizon
        sx = STATE_SCALE
        _, a, b = dynamics.step_jacobians(states[:, :-1], inputs, ocp.period_s, ocp.method)
        eq = Triplets()
        row = (np.arange(n * big_n * 4, dtype=np.int64)).reshape(n, big_n, 4)
        eq.add(row, lay.dx, np.ones((n, big_n, 4)))
        a_s = a / sx[:, None] * sx[None, :]  # Sx⁻¹ A Sx
        eq.add(row[:, 1:, :, None], lay.dx[:, :-1, None, :], -a_s[:, 1:])
        if self.free_idx.size:
            b_s = b[..., self.free_idx] / sx[:, None] * self.su[None, :]
            eq.add(row[:, :, :, None], lay.du[:, :, None, :], -b_s)
        return eq

    # --- inequality rows G d ≤ h, in build()'s order ---

    def _speed_rows(self, ineq: Inequalities, states: Array) -> None:
        """v_min ≤ v_{k+1} ≤ v_max, when acceleration is a decision variable."""
        ocp = self.ocp
        if not ocp.free[0]:
            return
        v = states[:, 1:, 2].ravel()
        cols = self.layout.dx[:, :, 2].ravel()
        r = ineq.block(2 * v.size, True)
        ineq.g.add(r[: v.size], cols, np.ones(v.size))
        ineq.g.add(r[v.size :], cols, -np.ones(v.size))
        ineq.rhs += [(ocp.v_max - v) / SPEED_SCALE, (v - ocp.v_min) / SPEED_SCALE]

    def _forbidden_rows(self, ineq: Inequalities, states: Array) -> None:
        """n·(p − c) ≥ R, tangent at a boundary point (see geometry.tangent)."""
        ocp, rows = self.ocp, self.rows
        if not rows.c_ac.size:
            return
        st = states[rows.c_ac, rows.c_step]
        side = exit_side(
            st[:, :2], st[:, 3], ocp.centers, ocp.radii, rows.c_ac, rows.c_area, rows.c_step
        )
        nrm, lhs = tangent(
            st[:, :2] - ocp.centers[rows.c_area], st[:, 3], ocp.radii[rows.c_area], side
        )
        r = ineq.block(rows.c_ac.size, True)
        cols = self.layout.dx[rows.c_ac, rows.c_step - 1, :2]
        ineq.g.add(r[:, None], cols, -nrm)
        ineq.rhs.append((lhs - ocp.radii[rows.c_area]) / LENGTH_SCALE)
        self.circle_rows.append(_CircleRows.of(r, nrm, lhs, ocp.radii[rows.c_area], cols, None))

    def _separation_rows(self, ineq: Inequalities, states: Array) -> None:
        """n·(p_i − p_j) ≥ δ at the samples, tangent across the relative track (head-on pairs
        exactly on one line: aircraft i passes on the right of its relative motion)."""
        rows, lay = self.rows, self.layout
        if not rows.s_i.size:
            return
        si = states[rows.s_i, rows.s_step]
        sj = states[rows.s_j, rows.s_step]
        radius = self._row_minima(np.arange(rows.s_i.size))
        nrm, lhs = tangent(si[:, :2] - sj[:, :2], relative_track(si[:, 3], sj[:, 3]), radius)
        r = ineq.block(rows.s_i.size, True)
        cols_i = lay.dx[rows.s_i, rows.s_step - 1, :2]
        cols_j = lay.dx[rows.s_j, rows.s_step - 1, :2]
        ineq.g.add(r[:, None], cols_i, -nrm)
        ineq.g.add(r[:, None], cols_j, nrm)
        ineq.rhs.append((lhs - radius) / LENGTH_SCALE)
        self.circle_rows.append(_CircleRows.of(r, nrm, lhs, radius, cols_i, cols_j))

    def _row_minima(self, k: IntArray) -> Array:
        """The separation that pair rows k keep (Ocp.pair_minima)."""
        ocp, rows = self.ocp, self.rows
        assert ocp.separation_m is not None
        if ocp.pair_minimum_m is None:
            return np.full(k.size, ocp.separation_m)
        pair = pair_index(ocp.n_aircraft, rows.s_i[k], rows.s_j[k])
        minima: Array = ocp.pair_minimum_m[pair, rows.s_step[k] - 1]
        return minima

    def _closest_approach_rows(self, ineq: Inequalities, inputs: Array, states: Array) -> None:
        """The separation again, at each pair's closest approach within the interval before the
        sample (layer setting `closest_approach on`)."""
        ocp, k = self.ocp, self.cpa
        if not k.size:
            return
        h = ocp.period_s
        i, j, interval = self.rows.s_i[k], self.rows.s_j[k], self.rows.s_step[k] - 1
        t_star, _ = closest_approach(
            states[i, interval],
            inputs[i, interval],
            states[j, interval],
            inputs[j, interval],
            h,
            ocp.method,
        )
        # x_0 is fixed: a point at the very start of the first interval would be a row without
        # variables
        t_star = np.where(interval == 0, np.maximum(t_star, h / PATH_GRID), t_star)
        pi, jxi, jui = dynamics.position_jacobians(
            states[i, interval], inputs[i, interval], t_star, ocp.method
        )
        pj, jxj, juj = dynamics.position_jacobians(
            states[j, interval], inputs[j, interval], t_star, ocp.method
        )
        hi = heading_at(states[i, interval], inputs[i, interval], t_star, ocp.method)
        hj = heading_at(states[j, interval], inputs[j, interval], t_star, ocp.method)
        radius = self._row_minima(k)
        nrm, lhs = tangent(pi - pj, relative_track(hi, hj), radius)
        r = ineq.block(k.size, True)
        self._add_position_rows(ineq.g, r, i, interval, -nrm, jxi, jui)
        self._add_position_rows(ineq.g, r, j, interval, nrm, jxj, juj)
        ineq.rhs.append((lhs - radius) / LENGTH_SCALE)

    def _add_position_rows(
        self,
        g: Triplets,
        r: IntArray,
        aircraft: IntArray,
        interval: IntArray,
        coefficient: Array,
        jac_x: Array,
        jac_u: Array,
    ) -> None:
        """Rows r get coefficient·(∂p/∂x · dx_k + ∂p/∂u · du_k) in the scaled variables, for a
        position p inside interval k (k = 0 starts at the fixed x_0: no state columns)."""
        lay = self.layout
        row_x = np.einsum("ri,rij->rj", coefficient, jac_x) * STATE_SCALE / LENGTH_SCALE
        later = interval >= 1
        if later.any():
            g.add(r[later, None], lay.dx[aircraft[later], interval[later] - 1, :], row_x[later])
        if self.free_idx.size:
            row_u = np.einsum("ri,rij->rj", coefficient, jac_u[:, :, self.free_idx]) * (
                self.su / LENGTH_SCALE
            )
            g.add(r[:, None], lay.du[aircraft, interval, :], row_u)

    def _setpoint_rows(self, ineq: Inequalities, states: Array) -> None:
        """Setpoint circles (convex): n·dp ≤ (r − ‖p̄ − s‖) / L."""
        ocp = self.ocp
        if not ocp.sp_step.size:
            return
        p = states[ocp.sp_aircraft, ocp.sp_step, :2]
        nrm, dist = unit_vectors(p - ocp.sp_center, np.array([1.0, 0.0]))
        r = ineq.block(ocp.sp_step.size, True)
        ineq.g.add(r[:, None], self.layout.dx[ocp.sp_aircraft, ocp.sp_step - 1, :2], nrm)
        ineq.rhs.append((ocp.sp_radius - dist) / LENGTH_SCALE)

    def _l1_rows(self, ineq: Inequalities, inputs: Array) -> None:
        """±unit·(u + su·du) − s ≤ ∓unit·ū, and the same on Δu, whose step is du_k − du_{k−1}.
        Hard rows: a slack can always grow to meet them."""
        n, big_n = self.ocp.n_aircraft, self.ocp.horizon
        lay, su = self.layout, self.su
        values = self._slack_arguments(inputs)
        for t, ((c, is_change, _w, unit), value) in enumerate(zip(self.terms, values, strict=True)):
            fi = int(np.flatnonzero(self.free_idx == c)[0])
            cols_u = lay.du[:, :, fi]
            for sign in (1.0, -1.0):
                r = ineq.block(n * big_n, False).reshape(n, big_n)
                ineq.g.add(r, cols_u, sign * unit * su[fi])
                if is_change:
                    ineq.g.add(r[:, 1:], cols_u[:, :-1], -sign * unit * su[fi])
                ineq.g.add(r, lay.slack[t], -1.0)
                ineq.rhs.append((-sign * unit * value).ravel())

    def _slack_arguments(self, inputs: Array) -> list[Array]:
        """Per L1 term, what its slack bounds (n, N): ū_c, or Δū_c."""
        changes = input_changes(self.ocp.u_prev, inputs)
        return [(changes if term.change else inputs)[:, :, term.input] for term in self.terms]

    # --- objective, bounds, elastic columns ---

    def _gradient(self, states: Array) -> Array:
        """The scaled cost's gradient q: the terminal norm's and the slacks' weights."""
        ocp, lay = self.ocp, self.layout
        q = np.zeros(lay.n_vars)
        w_f = ocp.weights.destination
        if w_f > 0:
            unit_d, _, cols = self._terminal(states)
            q[cols] += self.obj * w_f * LENGTH_SCALE * unit_d
        for t, term in enumerate(self.terms):
            q[lay.slack[t]] = self.obj * term.weight
        return q

    def _hessian(self, inputs: Array, states: Array, costates: Array) -> Triplets:
        """The scaled cost's Hessian P: the terminal norm's (the norm's curvature across the line
        to the target), the dynamics' curvature, and a regularization of the input steps. Only
        the input and state steps have entries: the L1 slacks' columns are empty (what makes
        P·x vanish at the reference point: sqp._kkt_residual)."""
        ocp, lay = self.ocp, self.layout
        p_mat = Triplets()
        w_f = ocp.weights.destination
        if w_f > 0:
            unit_d, norm, cols = self._terminal(states)
            hess = (np.eye(2) - unit_d[:, :, None] * unit_d[:, None, :]) / np.maximum(
                norm, MIN_TERMINAL_DISTANCE
            )[:, None, None]
            p_mat.add(cols[:, :, None], cols[:, None, :], self.obj * w_f * LENGTH_SCALE**2 * hess)
        self._dynamics_curvature(inputs, states, costates, p_mat)
        if self.free_idx.size:
            p_mat.add(lay.du.ravel(), lay.du.ravel(), self.regularization)
        return p_mat

    def _terminal(self, states: Array) -> tuple[Array, Array, IntArray]:
        """Each aircraft's unit vector from its target to its terminal position, the distance,
        and the columns of that position."""
        ocp = self.ocp
        n = ocp.n_aircraft
        ends = ocp.terminal
        d = states[np.arange(n), ends, :2] - ocp.targets
        unit_d, norm = unit_vectors(d, np.array([1.0, 0.0]))
        return unit_d, norm, self.layout.dx[np.arange(n), ends - 1, :2]

    def _dynamics_curvature(
        self, inputs: Array, states: Array, costates: Array, p_mat: Triplets
    ) -> None:
        """Σ_k λ_kᵀ ∇²f_k over (x_k, u_k), each block clipped to PSD (the prototype's finding:
        without the dynamics' curvature the SQP does not converge)."""
        ocp, lay = self.ocp, self.layout
        nf = self.free_idx.size
        if nf == 0:
            return
        hess = dynamics.step_hessian_weighted(
            states[:, :-1], inputs, ocp.period_s, ocp.method, costates
        )  # (n, N, 6, 6) physical
        scale = np.concatenate([STATE_SCALE, ocp.input_scale])
        hess = hess * scale[:, None] * scale[None, :]
        keep = np.concatenate([np.arange(4), 4 + self.free_idx])
        hess = hess[..., keep[:, None], keep[None, :]]
        # step 0: x_0 is fixed, only the input block remains
        h0 = _clip_psd(hess[:, 0, 4:, 4:])
        c0 = lay.du[:, 0, :]
        p_mat.add(c0[:, :, None], c0[:, None, :], h0)
        if ocp.horizon > 1:
            hk = _clip_psd(hess[:, 1:])
            cols = np.concatenate([lay.dx[:, :-1, :], lay.du[:, 1:, :]], axis=-1)
            p_mat.add(cols[..., :, None], cols[..., None, :], hk)

    def _circle_curvature(self, p_mat: Triplets, multipliers: Array) -> None:
        """The Lagrangian's curvature of the circle and pair rows: z·∇²(R − ‖d‖) =
        −z·ttᵀ/‖d‖ across the radial direction n (t ⊥ n), on the scaled positions (d = p − c,
        or p_i − p_j). It is negative: the feasible side of a circle is not convex. Without it
        the QP's model overestimates the curvature along the circle, and an SQP sliding along
        an active separation converged linearly (halving its step each iteration) and stalled.
        Only rows linearized at the radial point (outside the circle) have it: inside, the
        row's normal is the lateral one (geometry.tangent), not the gradient of ‖d‖.

        The QP's Hessian is then indefinite on the positions, yet its reduced Hessian (on the
        dynamics' null space) is what an interior-point backend needs; a QP that fails with it
        is rebuilt without (sqp.py)."""
        for block in self.circle_rows:
            z = multipliers[block.rows]
            # ‖d‖ in m, the position variables and the rows in km: ∂²/∂p̃² of (R − ‖d‖)/L is
            # −L·ttᵀ/‖d‖
            weight = np.where(block.outside & (z > 0), -z * LENGTH_SCALE / block.distance, 0.0)
            if not np.any(weight):
                continue
            tt = weight[:, None, None] * block.tangent[:, :, None] * block.tangent[:, None, :]
            ci = block.cols_i
            p_mat.add(ci[:, :, None], ci[:, None, :], tt)
            if block.cols_j is not None:
                cj = block.cols_j
                p_mat.add(cj[:, :, None], cj[:, None, :], tt)
                p_mat.add(ci[:, :, None], cj[:, None, :], -tt)
                p_mat.add(cj[:, :, None], ci[:, None, :], -tt)

    def _bounds(self, inputs: Array) -> tuple[Array, Array]:
        """The input bounds on the input steps and the slacks' sign; states are free (their
        bounds are rows)."""
        ocp, lay = self.ocp, self.layout
        lb = np.full(lay.n_vars, -np.inf)
        ub = np.full(lay.n_vars, np.inf)
        if self.free_idx.size:
            u_free = inputs[:, :, self.free_idx]
            lb[lay.du] = (ocp.u_min[self.free_idx] - u_free) / self.su
            ub[lay.du] = (ocp.u_max[self.free_idx] - u_free) / self.su
        lb[lay.slack] = 0.0
        return lb, ub

    def _elastic_columns(
        self, ineq: Inequalities, q: Array, lb: Array, ub: Array, penalty: float
    ) -> tuple[Array, Array, Array]:
        """One nonnegative slack per soft row at price ``penalty``, so that the QP always has a
        solution; returns q, lb and ub extended by those columns."""
        soft_rows = np.concatenate(ineq.soft) if ineq.soft else np.zeros(0, dtype=np.int64)
        e_cols = self.layout.n_vars + np.arange(soft_rows.size, dtype=np.int64)
        ineq.g.add(soft_rows, e_cols, -1.0)
        return (
            np.concatenate([q, np.full(soft_rows.size, penalty)]),
            np.concatenate([lb, np.zeros(soft_rows.size)]),
            np.concatenate([ub, np.full(soft_rows.size, np.inf)]),
        )

    # --- reading a solution ---

    def step_inputs(self, x: Array) -> Array:
        """The input step (n, N, 2) in SI from a QP solution."""
        ocp, lay = self.ocp, self.layout
        du = np.zeros((ocp.n_aircraft, ocp.horizon, 2))
        if self.free_idx.size:
            du[:, :, self.free_idx] = x[lay.du] * self.su
        return du

    def reference_point(self, inputs: Array) -> Array:
        """The current plan in the QP's variables: zero steps, and the L1 slacks at the values
        the plan gives them (|u|, |Δu|) — where the KKT residual is evaluated."""
        lay = self.layout
        x = np.zeros(lay.n_vars)
        values = self._slack_arguments(inputs)
        for t, (term, value) in enumerate(zip(self.terms, values, strict=True)):
            x[lay.slack[t]] = term.unit * np.abs(value)
        return x

    def model_decrease(self, x: Array, inputs: Array, states: Array) -> float:
        """Predicted change of the scaled cost's linear model (gradient and L1 slacks) along the
        QP step: the directional derivative the line search compares against (≤ 0)."""
        ocp, lay = self.ocp, self.layout
        change = 0.0
        w_f = ocp.weights.destination
        if w_f > 0:
            unit_d, _, cols = self._terminal(states)
            change += float(np.sum(self.obj * w_f * LENGTH_SCALE * unit_d * x[cols]))
        values = self._slack_arguments(inputs)
        for t, ((_c, _ch, weight, unit), old) in enumerate(zip(self.terms, values, strict=True)):
            change += float(self.obj * weight * np.sum(x[lay.slack[t]] - unit * np.abs(old)))
        return change


def _clip_psd(blocks: Array) -> Array:
    """Each symmetric block (..., k, k) with its negative eigenvalues set to zero."""
    sym = 0.5 * (blocks + np.swapaxes(blocks, -1, -2))
    vals, vecs = np.linalg.eigh(sym)
    vals = np.maximum(vals, 0.0)
    clipped: Array = np.einsum("...ij,...j,...kj->...ik", vecs, vals, vecs)
    return clipped


@dataclass(frozen=True)
class _CircleRows:
    """One block of tangent rows n·d ≥ R of a QP (d = p − c, or p_i − p_j): what their curvature
    needs."""

    rows: IntArray  # in G
    tangent: Array  # (r, 2): t ⊥ n
    distance: Array  # (r,) ‖d̄‖, m
    outside: NDArray[np.bool_]  # linearized at the radial point
    cols_i: IntArray  # (r, 2): the position columns of d's first term
    cols_j: IntArray | None  # (r, 2): those of p_j, for a pair

    @staticmethod
    def of(
        rows: IntArray,
        nrm: Array,
        lhs: Array,
        radius: Array,
        cols_i: IntArray,
        cols_j: IntArray | None,
    ) -> _CircleRows:
        tangent = np.stack([-nrm[:, 1], nrm[:, 0]], axis=1)
        # outside, n is radial and n·d̄ = ‖d̄‖ ≥ R (a row on the circle to within 1 mm counts)
        outside = lhs >= radius - 1e-3
        return _CircleRows(rows, tangent, np.maximum(lhs, 1.0), outside, cols_i, cols_j)
