"""Which rows and columns the QP has, and where its matrices' entries land.

The rows for circles and pairs are pruned once per solve by reachability: a circle or a pair that
cannot come within reach before step k gets no row at step k. The column layout and the pruned
rows are then fixed for the solve, and so is each matrix's sparsity pattern: an SQP iteration
only sums new values into place.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components

from atcctl.control.ocp.problem import Ocp
from atcctl.control.ocp.scales import Array, IntArray


@dataclass(frozen=True)
class Rows:
    """Pruned geometric rows, fixed for one solve: which (aircraft, step, circle) and
    (pair, step) combinations can be active."""

    c_ac: IntArray
    c_step: IntArray  # state index 1..N
    c_area: IntArray
    s_i: IntArray
    s_j: IntArray
    s_step: IntArray


SCREEN_MARGIN_M = 10_000.0  # pairs farther apart than δ + this on the plans screened by get no row


def prune(ocp: Ocp, near: Sequence[Array] = ()) -> Rows:
    """The rows that can be active: every aircraft moves at most at max(v_0, v_max), so a circle
    (or a pair) whose gap exceeds the distance it can close by step k gets no row at k.

    With ``near`` (rolled-out plans, each (n, N+1, 4)), a pair row at step k is kept only where
    some of those plans bring the pair within δ + SCREEN_MARGIN_M at k: the SQP screens by its
    start plan, and solves again with the rows its plan then violates (sqp.py)."""
    n, big_n, h = ocp.n_aircraft, ocp.horizon, ocp.period_s
    reach_speed = np.maximum(ocp.x0[:, 2], ocp.v_max)  # (n,)
    t = h * np.arange(1, big_n + 1)  # time of state k
    empty = np.zeros(0, dtype=np.int64)
    c_ac = c_step = c_area = empty
    if ocp.radii.size:
        gap = np.linalg.norm(ocp.x0[:, None, :2] - ocp.centers, axis=-1) - ocp.radii  # (n, m)
        reach = reach_speed[:, None, None] * t[None, :, None]  # (n, N, 1)
        ac, k, area = np.nonzero(gap[:, None, :] <= reach)
        c_ac, c_step, c_area = ac.astype(np.int64), (k + 1).astype(np.int64), area.astype(np.int64)
    s_i = s_j = s_step = empty
    if ocp.separation_m is not None and n > 1:
        i, j = np.triu_indices(n, 1)
        gap = np.linalg.norm(ocp.x0[i, :2] - ocp.x0[j, :2], axis=1) - ocp.separation_m
        reach = (reach_speed[i] + reach_speed[j])[:, None] * t[None, :]
        keep = gap[:, None] <= reach
        if near:
            keep &= near_pairs(ocp, near)
        pair, k = np.nonzero(keep)
        s_i, s_j, s_step = (
            i[pair].astype(np.int64),
            j[pair].astype(np.int64),
            (k + 1).astype(np.int64),
        )
    return Rows(c_ac, c_step, c_area, s_i, s_j, s_step)


def near_pairs(ocp: Ocp, near: Sequence[Array]) -> NDArray[np.bool_]:
    """(pairs in np.triu_indices order, N): whether some plan in ``near`` brings the pair within
    δ + SCREEN_MARGIN_M at state k (1..N), or with `closest_approach` on, in the interval before
    it (Ocp.pair_distances: a pair that a plan violates is near in that plan)."""
    assert ocp.separation_m is not None
    n_pairs = ocp.n_aircraft * (ocp.n_aircraft - 1) // 2
    close = np.zeros((n_pairs, ocp.horizon), dtype=bool)
    for plan in near:
        close |= ocp.pair_distances(plan) <= ocp.separation_m + SCREEN_MARGIN_M
    return close


def conflict_clusters(ocp: Ocp, start: Array) -> list[IntArray]:
    """The aircraft in groups that no pair row joins (prune with the plan of the inputs
    ``start`` (n, N, 2)): independent problems, each its aircraft's indices in ascending order,
    the groups ordered by their first aircraft. One group when the problem has no separation."""
    n = ocp.n_aircraft
    if ocp.separation_m is None or n < 2:
        return [np.arange(n, dtype=np.int64)]
    rows = prune(ocp, [ocp.rollout(start)])
    return components(n, rows.s_i, rows.s_j)


def components(n: int, i: IntArray, j: IntArray) -> list[IntArray]:
    """The connected components of the graph on 0..n−1 with the edges (i, j): each its
    vertices in ascending order, the components ordered by their lowest vertex."""
    graph = sp.csr_matrix((np.ones(i.size), (i, j)), shape=(n, n), dtype=np.float64)
    _, label = connected_components(graph, directed=False)
    order = np.argsort(label, kind="stable")
    groups = np.split(order, np.flatnonzero(np.diff(label[order])) + 1)
    return sorted((g.astype(np.int64) for g in groups), key=lambda g: int(g[0]))


def closest_approach_rows(ocp: Ocp, rows: Rows) -> IntArray:
    """Which pruned pair rows also get a row at the closest approach inside the interval before
    their sample: all, but the first interval of a pair that starts within δ (nothing can help
    that)."""
    if not (ocp.closest_approach and rows.s_i.size):
        return np.zeros(0, dtype=np.int64)
    assert ocp.separation_m is not None
    start_close = (rows.s_step == 1) & (
        np.linalg.norm(ocp.x0[rows.s_i, :2] - ocp.x0[rows.s_j, :2], axis=1) < ocp.separation_m
    )
    return np.flatnonzero(~start_close)


@dataclass(frozen=True)
class Layout:
    """Column indices of the QP's variables."""

    du: IntArray  # (n, N, nf)
    dx: IntArray  # (n, N, 4): state k+1
    slack: IntArray  # (terms, n, N)
    n_vars: int  # without elastic slacks

    @staticmethod
    def of(n: int, big_n: int, nf: int, n_terms: int) -> Layout:
        """Input steps, then state steps, then the L1 slacks (one per term, aircraft and step)."""
        nu, nx = n * big_n * nf, n * big_n * 4
        du = np.arange(nu, dtype=np.int64).reshape(n, big_n, nf)
        dx = nu + np.arange(nx, dtype=np.int64).reshape(n, big_n, 4)
        slack = nu + nx + np.arange(n_terms * n * big_n, dtype=np.int64).reshape(n_terms, n, big_n)
        return Layout(du, dx, slack, nu + nx + slack.size)


@dataclass(frozen=True)
class Pattern:
    """Where a sparse matrix's (row, col, value) triplets land in its CSC arrays. The SQP's
    matrices keep their pattern through a solve, so it is computed once: each iteration then
    only sums its values into place (the issue's measurement: assembly, not the QP, was the
    cost)."""

    rows: IntArray
    cols: IntArray
    slot: IntArray  # for each triplet, its position in the CSC data array
    indices: IntArray
    indptr: IntArray
    shape: tuple[int, int]

    @staticmethod
    def of(rows: IntArray, cols: IntArray, shape: tuple[int, int]) -> Pattern:
        keys = cols * shape[0] + rows
        unique, slot = np.unique(keys, return_inverse=True)
        indptr = np.zeros(shape[1] + 1, dtype=np.int64)
        np.cumsum(np.bincount(unique // shape[0], minlength=shape[1]), out=indptr[1:])
        return Pattern(rows, cols, slot.astype(np.int64), unique % shape[0], indptr, shape)

    def matches(self, rows: IntArray, cols: IntArray, shape: tuple[int, int]) -> bool:
        return (
            shape == self.shape
            and rows.shape == self.rows.shape
            and bool(np.array_equal(rows, self.rows))
            and bool(np.array_equal(cols, self.cols))
        )

    def matrix(self, values: Array) -> sp.csc_matrix:
        data = np.bincount(self.slot, weights=values, minlength=self.indices.size)
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)


@dataclass
class Triplets:
    """A sparse matrix's (row, col, value) entries in the order they are added; duplicates are
    summed, in that order, when it becomes a matrix."""

    rows: list[IntArray] = field(default_factory=list)
    cols: list[IntArray] = field(default_factory=list)
    vals: list[Array] = field(default_factory=list)

    def add(self, rows: IntArray, cols: IntArray, vals: Array | float) -> None:
        rows, cols, vals = np.broadcast_arrays(rows, cols, vals)
        self.rows.append(rows.ravel())
        self.cols.append(cols.ravel())
        self.vals.append(vals.ravel().astype(float))

    def matrix(self, shape: tuple[int, int], cache: dict[str, Pattern], name: str) -> sp.csc_matrix:
        """The matrix, through the pattern cached under ``name`` while the pattern holds."""
        if not self.rows:
            return sp.csc_matrix(shape)
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        pattern = cache.get(name)
        if pattern is None or not pattern.matches(rows, cols, shape):
            pattern = cache[name] = Pattern.of(rows, cols, shape)
        return pattern.matrix(np.concatenate(self.vals))


@dataclass
class Inequalities:
    """The rows G d ≤ h as they are added, block by block, and which of them are soft."""

    g: Triplets = field(default_factory=Triplets)
    rhs: list[Array] = field(default_factory=list)
    soft: list[IntArray] = field(default_factory=list)  # an elastic solve may violate at a price
    n_rows: int = 0

    def block(self, size: int, is_soft: bool) -> IntArray:
        """The indices of the next ``size`` rows."""
        r = np.arange(self.n_rows, self.n_rows + size, dtype=np.int64)
        self.n_rows += size
        if is_soft:
            self.soft.append(r)
        return r
