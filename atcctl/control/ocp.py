"""One layer's optimal-control problem (CONTROL.md "One layer = one MPC") and its QP at an iterate.

Decision variables: the inputs ``U`` (n aircraft, N steps, 2) of every aircraft the layer controls;
the states follow by rollout. Cost, per aircraft j:

    J = W_f ‖p_j(N) − target_j‖ + W_α1 Σ|Δα| + W_β1 Σ|Δβ| + W_α2 Σ|α| + W_β2 Σ|β|

(turn rates in deg/s, as the thesis's weights are), subject to input bounds, speed bounds, the
forbidden circles, pairwise separation (when the layer has it) and setpoint circles at given steps.

The QP is built in multiple-shooting form (input and state steps, the linearized dynamics as
equality rows), sparse, in scaled variables (km, 10 m/s, rad; inputs by their bounds) so that the
backends see numbers of order one. The L1 terms are exact through slack variables. Rows for
circles and pairs are pruned once per solve by reachability: a circle or a pair that cannot come
within reach before step k gets no row at step k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from atcctl.control.qp import Qp
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, Weights

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

DEG = math.pi / 180.0
LENGTH_SCALE = 1000.0  # m: positions and geometric rows are in km inside the QP
SPEED_SCALE = 10.0  # m/s
HEADING_SCALE = 1.0  # rad
STATE_SCALE = np.array([LENGTH_SCALE, LENGTH_SCALE, SPEED_SCALE, HEADING_SCALE])
MIN_TERMINAL_DISTANCE = 1.0  # m: below it the norm's Hessian is capped (the cost stays exact)
INPUT_REGULARIZATION = 1e-9  # on the scaled input steps, for a strictly convex QP


@dataclass(frozen=True)
class Ocp:
    """The data of one solve. Arrays are SI; ``x0`` (n, 4), ``targets`` (n, 2)."""

    horizon: int
    period_s: float
    method: Discretization
    u_min: Array  # (2,) α [m/s²], β [rad/s]
    u_max: Array
    v_min: float
    v_max: float
    weights: Weights
    x0: Array
    targets: Array
    u_prev: Array  # (n, 2): the inputs applied in the previous period (eq. 6's α_{-1}, β_{-1})
    centers: Array = field(default_factory=lambda: np.zeros((0, 2)))  # (m, 2)
    radii: Array = field(default_factory=lambda: np.zeros(0))  # (m,)
    separation_m: float | None = None
    # setpoint circles: the plan of aircraft sp_aircraft[i] at state index sp_step[i] (1..N)
    sp_aircraft: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sp_step: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sp_center: Array = field(default_factory=lambda: np.zeros((0, 2)))
    sp_radius: Array = field(default_factory=lambda: np.zeros(0))
    # the state index (1..N) whose distance to the target is the terminal cost, per aircraft;
    # None: N. Near the destination a fixed-speed aircraft would otherwise circle so as to meet
    # the target exactly at the horizon's end, and never arrive (see terminal_steps_for).
    target_step: IntArray | None = None
    # True: the separation also holds at each interval's closest point of approach on the
    # predicted paths, not only at the samples (layer setting `closest_approach on`)
    closest_approach: bool = False

    def __post_init__(self) -> None:
        n = self.x0.shape[0]
        if self.x0.shape != (n, 4) or self.targets.shape != (n, 2) or self.u_prev.shape != (n, 2):
            raise ValueError(
                f"expected x0 (n, 4), targets (n, 2), u_prev (n, 2); found {self.x0.shape}, "
                f"{self.targets.shape}, {self.u_prev.shape}"
            )
        if self.horizon < 1 or self.period_s <= 0:
            raise ValueError(
                f"expected horizon ≥ 1 and period > 0, found {self.horizon}, {self.period_s}"
            )
        if self.target_step is not None and (
            self.target_step.shape != (n,)
            or np.any(self.target_step < 1)
            or np.any(self.target_step > self.horizon)
        ):
            raise ValueError(
                f"expected target_step (n,) in 1..{self.horizon}, found {self.target_step}"
            )
        shapes = {
            "u_min": (self.u_min.shape, (2,)),
            "u_max": (self.u_max.shape, (2,)),
            "centers": (self.centers.shape, (self.radii.shape[0], 2)),
            "radii": (self.radii.shape, (self.centers.shape[0],)),
            "sp_step": (self.sp_step.shape, self.sp_aircraft.shape),
            "sp_center": (self.sp_center.shape, (self.sp_aircraft.shape[0], 2)),
            "sp_radius": (self.sp_radius.shape, self.sp_aircraft.shape),
        }
        for name, (found, expected) in shapes.items():
            if found != expected:
                raise ValueError(f"expected {name} of shape {expected}, found {found}")
        if self.sp_aircraft.size and (self.sp_aircraft.min() < 0 or self.sp_aircraft.max() >= n):
            raise ValueError(
                f"setpoint aircraft indices must lie in 0..{n - 1}, found {self.sp_aircraft}"
            )
        if np.any(self.sp_step < 1) or np.any(self.sp_step > self.horizon):
            raise ValueError(f"setpoint steps must lie in 1..{self.horizon}, found {self.sp_step}")

    @property
    def terminal(self) -> IntArray:
        """(n,) state index of each aircraft's terminal cost."""
        if self.target_step is None:
            return np.full(self.n_aircraft, self.horizon, dtype=np.int64)
        return self.target_step

    @property
    def n_aircraft(self) -> int:
        return int(self.x0.shape[0])

    @property
    def free(self) -> NDArray[np.bool_]:
        """Which inputs are decision variables (a range with low == high fixes the input)."""
        return np.asarray(self.u_max > self.u_min)

    @property
    def input_scale(self) -> Array:
        return np.maximum(np.maximum(np.abs(self.u_min), np.abs(self.u_max)), [1e-3, 1e-4])

    @property
    def objective_scale(self) -> float:
        """Divides the cost so that its gradient is of order one in the scaled variables."""
        w = self.weights
        s = self.input_scale
        size = (
            w.destination * LENGTH_SCALE
            + (w.accel + w.accel_change) * s[0]
            + (w.turn + w.turn_change) * s[1] / DEG
        )
        return 1.0 / size if size > 0 else 1.0

    def clip(self, inputs: Array) -> Array:
        return np.clip(inputs, self.u_min, self.u_max)

    def rollout(self, inputs: Array) -> Array:
        return dynamics.rollout(self.x0, inputs, self.period_s, self.method)

    def cost(self, inputs: Array, states: Array) -> float:
        """The exact cost J (unscaled)."""
        w = self.weights
        end = states[np.arange(self.n_aircraft), self.terminal, :2]
        terminal = np.linalg.norm(end - self.targets, axis=1)
        total = w.destination * float(terminal.sum())
        per_unit = np.array([1.0, 1.0 / DEG])  # weights apply to m/s² and deg/s
        change = np.diff(np.concatenate([self.u_prev[:, None, :], inputs], axis=1), axis=1)
        abs_sum = (np.abs(inputs) * per_unit).sum(axis=(0, 1))
        change_sum = (np.abs(change) * per_unit).sum(axis=(0, 1))
        total += w.accel * abs_sum[0] + w.turn * abs_sum[1]
        total += w.accel_change * change_sum[0] + w.turn_change * change_sum[1]
        return float(total)

    def violation_terms(self, states: Array) -> dict[str, Array]:
        """Every constraint's violation (≥ 0) on a rolled-out plan, in m (geometry) and m/s."""
        out: dict[str, Array] = {}
        p = states[:, 1:, :2]
        if self.free[0]:
            v = states[:, 1:, 2]
            out["speed"] = np.maximum(0.0, np.maximum(v - self.v_max, self.v_min - v))
        if self.radii.size:
            d = np.linalg.norm(p[:, :, None, :] - self.centers, axis=-1)
            out["forbidden"] = np.maximum(0.0, self.radii - d)
        if self.separation_m is not None and self.n_aircraft > 1:
            i, j = np.triu_indices(self.n_aircraft, 1)
            d = np.linalg.norm(p[i] - p[j], axis=-1)
            if self.closest_approach:
                d = np.minimum(d, self._closest_approaches(states, i, j))
            out["separation"] = np.maximum(0.0, self.separation_m - d)
        if self.sp_step.size:
            q = states[self.sp_aircraft, self.sp_step, :2]
            out["setpoints"] = np.maximum(
                0.0, np.linalg.norm(q - self.sp_center, axis=1) - self.sp_radius
            )
        return out

    def interval_inputs(self, states: Array) -> Array:
        """The held inputs (n, N, 2) that connect a rolled-out plan's samples."""
        return np.diff(states[:, :, 2:], axis=1) / self.period_s

    def _closest_approaches(self, states: Array, i: IntArray, j: IntArray) -> Array:
        """(pairs, N): each interval's closest approach of each pair on the predicted paths;
        +inf where it cannot be below δ (both ends farther than δ plus the distance the pair
        can close in half a period), and in the first interval of a pair that starts within δ
        (nothing can help that)."""
        assert self.separation_m is not None
        gap = np.linalg.norm(states[i, :, :2] - states[j, :, :2], axis=-1)  # (pairs, N+1)
        reach = (states[i, :, 2] + states[j, :, 2]).max(axis=1) * self.period_s / 2
        near = np.minimum(gap[:, :-1], gap[:, 1:]) < self.separation_m + reach[:, None]
        near[:, 0] &= gap[:, 0] >= self.separation_m
        out = np.full(near.shape, np.inf)
        if near.any():
            pair, k = np.nonzero(near)
            held = self.interval_inputs(states)
            _, d = closest_approach(
                states[i[pair], k],
                held[i[pair], k],
                states[j[pair], k],
                held[j[pair], k],
                self.period_s,
                self.method,
            )
            out[pair, k] = d
        return out

    def violation(self, states: Array) -> float:
        """The largest violation of a rolled-out plan, SI (m or m/s)."""
        terms = self.violation_terms(states)
        return max((float(t.max()) for t in terms.values() if t.size), default=0.0)

    def scaled_violation_sum(self, states: Array) -> float:
        """The ℓ1 violation in the QP's row units (km, 10 m/s): the merit function's penalty."""
        total = 0.0
        for name, t in self.violation_terms(states).items():
            total += float(t.sum()) / (SPEED_SCALE if name == "speed" else LENGTH_SCALE)
        return total

    def adjoint_costates(self, inputs: Array, states: Array) -> Array:
        """Costates of the scaled cost alone (n, N, 4): the first iterate's Hessian weights,
        before any QP has given multipliers."""
        n, big_n = self.n_aircraft, self.horizon
        _, a, _ = dynamics.step_jacobians(states[:, :-1], inputs, self.period_s, self.method)
        lam = np.zeros((n, big_n, 4))
        rows = np.arange(n)
        ends = self.terminal
        d = states[rows, ends, :2] - self.targets
        norm = np.maximum(np.linalg.norm(d, axis=1), MIN_TERMINAL_DISTANCE)
        lam[rows, ends - 1, :2] = (
            self.objective_scale * self.weights.destination * d / norm[:, None]
        )
        for k in range(big_n - 1, 0, -1):
            later = np.einsum("nij,ni->nj", a[:, k], lam[:, k])
            lam[:, k - 1] += np.where((k < ends)[:, None], later, 0.0)
        return lam


PATH_GRID = 16  # points per interval searched for the closest point, before refinement


def _path_motion(
    states: Array, inputs: Array, t: Array, method: Discretization
) -> tuple[Array, Array, Array]:
    """Predicted position, velocity and acceleration (each (..., M, 2)) at times t (..., M)
    into each interval (states (..., 4), inputs (..., 2)): the exact arc, or for Euler the
    straight segment its step predicts."""
    x, y, v, phi = (states[..., None, c] for c in range(4))
    if method is Discretization.EULER:
        direction = np.stack([np.sin(phi), np.cos(phi)], axis=-1)
        position = np.stack([x, y], axis=-1) + (v * t)[..., None] * direction
        velocity = np.broadcast_to(v[..., None] * direction, position.shape)
        return position, velocity, np.zeros_like(position)
    alpha, beta = inputs[..., None, 0], inputs[..., None, 1]
    position = dynamics.position_at(states[..., None, :], inputs[..., None, :], t)
    speed, heading = v + alpha * t, phi + beta * t
    direction = np.stack([np.sin(heading), np.cos(heading)], axis=-1)
    across = np.stack([np.cos(heading), -np.sin(heading)], axis=-1)
    velocity = speed[..., None] * direction
    acceleration = alpha[..., None] * direction + (speed * beta)[..., None] * across
    return position, velocity, acceleration


def closest_approach(
    states: Array,
    inputs: Array,
    other_states: Array,
    other_inputs: Array,
    period_s: float,
    method: Discretization,
) -> tuple[Array, Array]:
    """The time t* (...,) into each interval at which two aircraft's predicted paths come
    closest (each from ``states`` (..., 4) under ``inputs`` (..., 2)), and that distance.

    The best of a grid of PATH_GRID + 1 instants, refined by Newton's method on d/dt ‖r‖² = 0
    (r the relative position), so that t* and the distance are smooth in the plan; t* lies in
    [0, period]."""

    def relative(t: Array) -> tuple[Array, Array, Array]:
        p, v, a = _path_motion(states, inputs, t, method)
        q, w, b = _path_motion(other_states, other_inputs, t, method)
        return p - q, v - w, a - b

    lead = states.shape[:-1]
    grid = np.broadcast_to(period_s * np.arange(PATH_GRID + 1) / PATH_GRID, (*lead, PATH_GRID + 1))
    r, _, _ = relative(grid)
    d2 = np.sum(r**2, axis=-1)
    best = np.argmin(d2, axis=-1)
    grid_t = period_s * best / PATH_GRID
    grid_d = np.sqrt(np.take_along_axis(d2, best[..., None], -1)[..., 0])
    t = grid_t[..., None]
    for _ in range(3):
        r, v, a = relative(t)
        slope = np.sum(r * v, axis=-1)
        curvature = np.sum(v * v, axis=-1) + np.sum(r * a, axis=-1)
        step = np.where(curvature > 0, slope / np.where(curvature > 0, curvature, 1.0), 0.0)
        t = np.clip(t - step, 0.0, period_s)
    r, _, _ = relative(t)
    d = np.linalg.norm(r, axis=-1)[..., 0]
    # Newton went astray (a kink, a second minimum): the grid's point
    worse = d > grid_d
    return np.where(worse, grid_t, t[..., 0]), np.where(worse, grid_d, d)


def terminal_steps_for(
    x0: Array, targets: Array, v_max: float, period_s: float, horizon: int
) -> IntArray:
    """A shrinking horizon near the destination: the terminal cost applies at the last step at
    which the aircraft, flying straight at its top speed, cannot yet be there (at most N; at
    least 1). Not the first step at which it could: the optimum would then sit on the norm's
    kink at distance zero, where the SQP cannot converge."""
    reach = np.maximum(v_max, x0[:, 2]) * period_s
    distance = np.linalg.norm(x0[:, :2] - targets, axis=1)
    steps: IntArray = np.clip(np.floor(distance / reach), 1, horizon).astype(np.int64)
    return steps


@dataclass(frozen=True)
class _Rows:
    """Pruned geometric rows, fixed for one solve: which (aircraft, step, circle) and
    (pair, step) combinations can be active."""

    c_ac: IntArray
    c_step: IntArray  # state index 1..N
    c_area: IntArray
    s_i: IntArray
    s_j: IntArray
    s_step: IntArray


def _prune(ocp: Ocp) -> _Rows:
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
        pair, k = np.nonzero(gap[:, None] <= reach)
        s_i, s_j, s_step = (
            i[pair].astype(np.int64),
            j[pair].astype(np.int64),
            (k + 1).astype(np.int64),
        )
    return _Rows(c_ac, c_step, c_area, s_i, s_j, s_step)


def _unit(d: Array, fallback: Array) -> tuple[Array, Array]:
    """Unit vectors of d (..., 2) and their norms; where d is exactly zero, ``fallback``."""
    norm = np.linalg.norm(d, axis=-1)
    safe = norm > 1e-9
    unit = np.where(safe[..., None], d / np.where(safe, norm, 1.0)[..., None], fallback)
    return unit, norm


def _tangent(
    d: Array, heading: Array, radius: Array, side: Array | None = None
) -> tuple[Array, Array]:
    """Linearize ‖d‖ ≥ R (d = p − c) as n·d ≥ R: the outward normal n of a boundary point, and
    n·d̄ at the current iterate.

    Outside the circle the boundary point is the radial projection (the usual tangent
    half-plane). Inside it, that normal points along the track, where steering cannot push, and
    the SQP stalls; so the boundary point is the lateral one, reached by moving across the track
    (``heading`` is the track direction), on ``side`` (a unit vector across the track; default:
    the side the point already leans to, and the right when it is exactly on the track through
    the centre: ties turn right, deterministically)."""
    norm = np.linalg.norm(d, axis=-1)
    outside = norm >= radius
    radial = d / np.where(norm > 0, norm, 1.0)[..., None]
    track = np.stack([np.sin(heading), np.cos(heading)], axis=-1)
    along = np.sum(d * track, axis=-1)
    if side is None:
        lateral = d - along[..., None] * track
        lateral_norm = np.linalg.norm(lateral, axis=-1)
        side = np.where(
            (lateral_norm > 1e-6 * radius)[..., None],
            lateral / np.where(lateral_norm > 0, lateral_norm, 1.0)[..., None],
            _right_of(heading),
        )
    across = np.sqrt(np.maximum(radius**2 - along**2, 0.0))
    boundary = along[..., None] * track + across[..., None] * side
    inner = boundary / radius[..., None]
    n = np.where(outside[..., None], radial, inner)
    return n, np.sum(n * d, axis=-1)


def _circle_groups(centers: Array, radii: Array) -> IntArray:
    """Connected groups of overlapping circles (a wall of circles is one obstacle)."""
    m = radii.size
    group = np.arange(m, dtype=np.int64)
    if m > 1:
        d = np.linalg.norm(centers[:, None, :] - centers[None, :, :], axis=-1)
        touch = d < radii[:, None] + radii[None, :]
        for _ in range(m):  # label propagation: at most m rounds
            group = np.min(np.where(touch, group[None, :], m), axis=1)
    return group


def _exit_side(
    points: Array,
    heading: Array,
    centers: Array,
    radii: Array,
    aircraft: IntArray,
    areas: IntArray,
    steps: IntArray,
) -> Array:
    """For points inside forbidden areas, the side (a unit vector across the track) by which
    to leave.

    Each point's own choice is its nearer lateral exit from the union of the chords across its
    track (a point in the overlap of two circles must leave both on the same side). A plan that
    crosses a group of overlapping circles must also pass all of it on one side, or the
    linearized constraints contradict each other from one step to the next: so within a group,
    the aircraft's earliest point inside decides, and every other point takes the side of its
    track that points the same way. Ties, and points exactly on a symmetric axis, go right."""
    right = _right_of(heading)  # (r, 2)
    track = np.stack([np.sin(heading), np.cos(heading)], axis=-1)
    rel = centers[None, :, :] - points[:, None, :]  # (r, m, 2)
    along = np.sum(rel * track[:, None, :], axis=-1)
    lat = np.sum(rel * right[:, None, :], axis=-1)  # centre's offset to the right of the point
    half = np.sqrt(np.maximum(radii[None, :] ** 2 - along**2, 0.0))
    cut = np.abs(along) < radii[None, :]  # the line across the track meets the circle
    lo = np.where(cut, lat - half, np.inf)
    hi = np.where(cut, lat + half, -np.inf)
    # grow [low, high] from the point (0) over every chord that overlaps it
    low = np.zeros(len(points))
    high = np.zeros(len(points))
    for _ in range(radii.size):
        touching = cut & (lo <= high[:, None]) & (hi >= low[:, None])
        low = np.minimum(low, np.min(np.where(touching, lo, 0.0), axis=1))
        high = np.maximum(high, np.max(np.where(touching, hi, 0.0), axis=1))
    # within a millimetre (rounding of sin/cos of the heading) it is a tie: right
    own = np.where((high <= -low + 1e-3)[:, None], right, -right)

    inside = np.linalg.norm(points - centers[areas], axis=1) < radii[areas]
    groups = _circle_groups(centers, radii)
    in_group = np.bincount(groups, minlength=radii.size)[groups[areas]] > 1
    deciding = inside & in_group
    if not deciding.any():
        return own
    key = aircraft * radii.size + groups[areas]
    order = np.lexsort((np.arange(len(points)), steps, ~deciding, key))  # earliest inside first
    keys, at = np.unique(key[order], return_index=True)
    first = np.zeros(int(key.max()) + 1, dtype=np.int64)
    first[keys] = order[at]
    leader = first[key]
    use = in_group & deciding[leader]
    aligned = np.where((np.sum(right * own[leader], axis=1) >= 0)[:, None], right, -right)
    return np.where(use[:, None], aligned, own)


def _relative_track(heading_i: Array, heading_j: Array) -> Array:
    """The direction of i's motion relative to j (equal speeds assumed, as the tie rule only
    needs a side); i's own heading when they fly the same way."""
    dx = np.sin(heading_i) - np.sin(heading_j)
    dy = np.cos(heading_i) - np.cos(heading_j)
    return np.where(np.hypot(dx, dy) > 1e-9, np.arctan2(dx, dy), heading_i)


def _right_of(heading: Array) -> Array:
    """The unit vector to the right of a heading (clockwise from north): ties turn right."""
    return np.stack([np.cos(heading), -np.sin(heading)], axis=-1)


@dataclass(frozen=True)
class _Pattern:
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
    def of(rows: IntArray, cols: IntArray, shape: tuple[int, int]) -> _Pattern:
        keys = cols * shape[0] + rows
        unique, slot = np.unique(keys, return_inverse=True)
        indptr = np.zeros(shape[1] + 1, dtype=np.int64)
        np.cumsum(np.bincount(unique // shape[0], minlength=shape[1]), out=indptr[1:])
        return _Pattern(rows, cols, slot.astype(np.int64), unique % shape[0], indptr, shape)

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
class _Triplets:
    rows: list[IntArray] = field(default_factory=list)
    cols: list[IntArray] = field(default_factory=list)
    vals: list[Array] = field(default_factory=list)

    def add(self, rows: IntArray, cols: IntArray, vals: Array | float) -> None:
        rows, cols, vals = np.broadcast_arrays(rows, cols, vals)
        self.rows.append(rows.ravel())
        self.cols.append(cols.ravel())
        self.vals.append(vals.ravel().astype(float))

    def matrix(
        self, shape: tuple[int, int], cache: dict[str, _Pattern], name: str
    ) -> sp.csc_matrix:
        """The matrix, through the pattern cached under ``name`` while the pattern holds."""
        if not self.rows:
            return sp.csc_matrix(shape)
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        pattern = cache.get(name)
        if pattern is None or not pattern.matches(rows, cols, shape):
            pattern = cache[name] = _Pattern.of(rows, cols, shape)
        return pattern.matrix(np.concatenate(self.vals))


class _L1Term(NamedTuple):
    """One exact L1 cost term, W·Σ|u_c| or W·Σ|Δu_c|, carried by slack variables."""

    input: int  # 0: α, 1: β
    change: bool  # on Δu instead of u
    weight: float
    unit: float  # 1 for m/s², 1/DEG for deg/s


@dataclass(frozen=True)
class Layout:
    """Column indices of the QP's variables."""

    du: IntArray  # (n, N, nf)
    dx: IntArray  # (n, N, 4): state k+1
    slack: IntArray  # (terms, n, N)
    n_vars: int  # without elastic slacks


class QpBuilder:
    """Builds the QP of one solve at each SQP iterate. The pruned rows and the column layout are
    fixed for the solve; only values change between iterations."""

    def __init__(self, ocp: Ocp) -> None:
        self.ocp = ocp
        n, big_n = ocp.n_aircraft, ocp.horizon
        self.free_idx = np.flatnonzero(ocp.free)
        nf = self.free_idx.size
        self.su = ocp.input_scale[self.free_idx]
        w = ocp.weights
        # L1 terms with a weight, on free inputs only
        terms: list[_L1Term] = []
        for c, (w_abs, w_change, unit) in enumerate(
            ((w.accel, w.accel_change, 1.0), (w.turn, w.turn_change, 1.0 / DEG))
        ):
            if not ocp.free[c]:
                continue
            if w_abs > 0:
                terms.append(_L1Term(c, False, w_abs, unit))
            if w_change > 0:
                terms.append(_L1Term(c, True, w_change, unit))
        self.terms = terms
        nu, nx = n * big_n * nf, n * big_n * 4
        du = np.arange(nu, dtype=np.int64).reshape(n, big_n, nf)
        dx = nu + np.arange(nx, dtype=np.int64).reshape(n, big_n, 4)
        slack = (
            nu
            + nx
            + np.arange(len(terms) * n * big_n, dtype=np.int64).reshape(len(terms), n, big_n)
        )
        self.layout = Layout(du, dx, slack, nu + nx + slack.size)
        self.rows = rows = _prune(ocp)
        # closest-approach rows: one per pruned pair row, inside the interval before it; not in
        # the first interval of a pair that starts within δ (nothing can help that)
        self.cpa = np.zeros(0, dtype=np.int64)
        if ocp.closest_approach and rows.s_i.size:
            assert ocp.separation_m is not None
            start_close = (rows.s_step == 1) & (
                np.linalg.norm(ocp.x0[rows.s_i, :2] - ocp.x0[rows.s_j, :2], axis=1)
                < ocp.separation_m
            )
            self.cpa = np.flatnonzero(~start_close)
        self.obj = ocp.objective_scale
        self.patterns: dict[str, _Pattern] = {}

    # --- the QP ---

    def build(self, inputs: Array, states: Array, costates: Array, elastic: float | None) -> Qp:
        """The QP at (inputs, states) with the dynamics' curvature weighted by ``costates``
        (n, N, 4); with ``elastic`` = ρ, every inequality row gets a slack penalized by ρ."""
        ocp, lay = self.ocp, self.layout
        n, big_n, h = ocp.n_aircraft, ocp.horizon, ocp.period_s
        nf = self.free_idx.size
        nv = lay.n_vars
        sx = STATE_SCALE
        su = self.su

        _, a, b = dynamics.step_jacobians(states[:, :-1], inputs, h, ocp.method)
        # --- equality rows: dx_{k+1} − Ã_k dx_k − B̃_k du_k = 0, scaled by the state scale ---
        eq = _Triplets()
        row = (np.arange(n * big_n * 4, dtype=np.int64)).reshape(n, big_n, 4)
        eq.add(row, lay.dx, np.ones((n, big_n, 4)))
        a_s = a / sx[:, None] * sx[None, :]  # Sx⁻¹ A Sx
        eq.add(row[:, 1:, :, None], lay.dx[:, :-1, None, :], -a_s[:, 1:])
        if nf:
            b_s = b[..., self.free_idx] / sx[:, None] * su[None, :]
            eq.add(row[:, :, :, None], lay.du[:, :, None, :], -b_s)
        n_eq = n * big_n * 4

        # --- inequality rows G d ≤ h ---
        g = _Triplets()
        rhs: list[Array] = []
        soft: list[IntArray] = []  # the rows an elastic solve may violate at a price
        n_rows = 0

        def block(rows_in_block: int, is_soft: bool) -> IntArray:
            nonlocal n_rows
            r = np.arange(n_rows, n_rows + rows_in_block, dtype=np.int64)
            n_rows += rows_in_block
            if is_soft:
                soft.append(r)
            return r

        # speed bounds on v_{k+1}, when acceleration is a decision variable
        if ocp.free[0]:
            v = states[:, 1:, 2].ravel()
            cols = lay.dx[:, :, 2].ravel()
            r = block(2 * v.size, True)
            g.add(r[: v.size], cols, np.ones(v.size))
            g.add(r[v.size :], cols, -np.ones(v.size))
            rhs += [(ocp.v_max - v) / SPEED_SCALE, (v - ocp.v_min) / SPEED_SCALE]
        # forbidden circles: n·(p − c) ≥ R, tangent at a boundary point (see _tangent)
        rows = self.rows
        if rows.c_ac.size:
            st = states[rows.c_ac, rows.c_step]
            side = _exit_side(
                st[:, :2], st[:, 3], ocp.centers, ocp.radii, rows.c_ac, rows.c_area, rows.c_step
            )
            nrm, lhs = _tangent(
                st[:, :2] - ocp.centers[rows.c_area], st[:, 3], ocp.radii[rows.c_area], side
            )
            r = block(rows.c_ac.size, True)
            cols = lay.dx[rows.c_ac, rows.c_step - 1, :2]
            g.add(r[:, None], cols, -nrm)
            rhs.append((lhs - ocp.radii[rows.c_area]) / LENGTH_SCALE)
        # separation: n·(p_i − p_j) ≥ δ, likewise, across the relative track (head-on pairs
        # exactly on one line: aircraft i passes on the right of its relative motion)
        if rows.s_i.size:
            assert ocp.separation_m is not None
            si = states[rows.s_i, rows.s_step]
            sj = states[rows.s_j, rows.s_step]
            nrm, lhs = _tangent(
                si[:, :2] - sj[:, :2],
                _relative_track(si[:, 3], sj[:, 3]),
                np.full(rows.s_i.size, ocp.separation_m),
            )
            r = block(rows.s_i.size, True)
            g.add(r[:, None], lay.dx[rows.s_i, rows.s_step - 1, :2], -nrm)
            g.add(r[:, None], lay.dx[rows.s_j, rows.s_step - 1, :2], nrm)
            rhs.append((lhs - ocp.separation_m) / LENGTH_SCALE)
            if self.cpa.size:
                # each pair at its closest approach within the interval before the sample
                k = self.cpa
                i, j, interval = rows.s_i[k], rows.s_j[k], rows.s_step[k] - 1
                t_star, _ = closest_approach(
                    states[i, interval],
                    inputs[i, interval],
                    states[j, interval],
                    inputs[j, interval],
                    h,
                    ocp.method,
                )
                # x_0 is fixed: a point at the very start of the first interval would be a row
                # without variables
                t_star = np.where(interval == 0, np.maximum(t_star, h / PATH_GRID), t_star)
                pi, jxi, jui = dynamics.position_jacobians(
                    states[i, interval], inputs[i, interval], t_star, ocp.method
                )
                pj, jxj, juj = dynamics.position_jacobians(
                    states[j, interval], inputs[j, interval], t_star, ocp.method
                )
                hi = self._heading_at(states[i, interval], inputs[i, interval], t_star)
                hj = self._heading_at(states[j, interval], inputs[j, interval], t_star)
                nrm, lhs = _tangent(
                    pi - pj,
                    _relative_track(hi, hj),
                    np.full(k.size, ocp.separation_m),
                )
                r = block(k.size, True)
                self._add_position_rows(g, r, i, interval, -nrm, jxi, jui)
                self._add_position_rows(g, r, j, interval, nrm, jxj, juj)
                rhs.append((lhs - ocp.separation_m) / LENGTH_SCALE)
        # setpoint circles (convex): n·dp ≤ (r − ‖p̄ − s‖) / L
        if ocp.sp_step.size:
            p = states[ocp.sp_aircraft, ocp.sp_step, :2]
            nrm, dist = _unit(p - ocp.sp_center, np.array([1.0, 0.0]))
            r = block(ocp.sp_step.size, True)
            g.add(r[:, None], lay.dx[ocp.sp_aircraft, ocp.sp_step - 1, :2], nrm)
            rhs.append((ocp.sp_radius - dist) / LENGTH_SCALE)
        # L1 slacks: ±unit·(u + su·du) − s ≤ ∓unit·ū  (and the same on the change Δu)
        for t, (c, is_change, _w, unit) in enumerate(self.terms):
            fi = int(np.flatnonzero(self.free_idx == c)[0])
            ubar = inputs[:, :, c]
            cols_u = lay.du[:, :, fi]
            value = ubar.copy()
            if is_change:
                value = ubar - np.concatenate([ocp.u_prev[:, None, c], ubar[:, :-1]], axis=1)
            for sign in (1.0, -1.0):
                r = block(n * big_n, False).reshape(n, big_n)
                g.add(r, cols_u, sign * unit * su[fi])
                if is_change:
                    g.add(r[:, 1:], cols_u[:, :-1], -sign * unit * su[fi])
                g.add(r, lay.slack[t], -1.0)
                rhs.append((-sign * unit * value).ravel())

        # --- objective ---
        q = np.zeros(nv)
        p_mat = _Triplets()
        obj = self.obj
        w_f = ocp.weights.destination
        if w_f > 0:
            ends = ocp.terminal
            d = states[np.arange(n), ends, :2] - ocp.targets
            unit_d, norm = _unit(d, np.array([1.0, 0.0]))
            cols = lay.dx[np.arange(n), ends - 1, :2]
            q[cols] += obj * w_f * LENGTH_SCALE * unit_d
            hess = (np.eye(2) - unit_d[:, :, None] * unit_d[:, None, :]) / np.maximum(
                norm, MIN_TERMINAL_DISTANCE
            )[:, None, None]
            p_mat.add(cols[:, :, None], cols[:, None, :], obj * w_f * LENGTH_SCALE**2 * hess)
        for t, term in enumerate(self.terms):
            q[lay.slack[t]] = obj * term.weight
        self._dynamics_curvature(inputs, states, costates, p_mat)
        if nf:
            p_mat.add(lay.du.ravel(), lay.du.ravel(), INPUT_REGULARIZATION)

        lb = np.full(nv, -np.inf)
        ub = np.full(nv, np.inf)
        if nf:
            u_free = inputs[:, :, self.free_idx]
            lb[lay.du] = (ocp.u_min[self.free_idx] - u_free) / su
            ub[lay.du] = (ocp.u_max[self.free_idx] - u_free) / su
        lb[lay.slack] = 0.0

        n_total = nv
        h_vec = np.concatenate(rhs) if rhs else np.zeros(0)
        if elastic is not None:
            soft_rows = np.concatenate(soft) if soft else np.zeros(0, dtype=np.int64)
            e_cols = nv + np.arange(soft_rows.size, dtype=np.int64)
            g.add(soft_rows, e_cols, -1.0)
            n_total = nv + soft_rows.size
            q = np.concatenate([q, np.full(soft_rows.size, elastic)])
            lb = np.concatenate([lb, np.zeros(soft_rows.size)])
            ub = np.concatenate([ub, np.full(soft_rows.size, np.inf)])
        tag = "elastic" if elastic is not None else "exact"
        return Qp(
            # symmetric as built: every block is added whole, at (i, j) and at (j, i)
            P=p_mat.matrix((n_total, n_total), self.patterns, "P" + tag),
            q=q,
            G=g.matrix((n_rows, n_total), self.patterns, "G" + tag),
            h=h_vec,
            A=eq.matrix((n_eq, n_total), self.patterns, "A" + tag),
            b=np.zeros(n_eq),
            lb=lb,
            ub=ub,
        )

    def _heading_at(self, start: Array, held: Array, t: Array) -> Array:
        """The predicted heading at time t into an interval (Euler: the sample's, held)."""
        if self.ocp.method is Discretization.EULER:
            return start[:, 3]
        return start[:, 3] + held[:, 1] * t

    def _add_position_rows(
        self,
        g: _Triplets,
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

    def _dynamics_curvature(
        self, inputs: Array, states: Array, costates: Array, p_mat: _Triplets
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
        ocp, lay = self.ocp, self.layout
        x = np.zeros(lay.n_vars)
        for t, term in enumerate(self.terms):
            value = inputs[:, :, term.input]
            if term.change:
                value = value - np.concatenate(
                    [ocp.u_prev[:, None, term.input], value[:, :-1]], axis=1
                )
            x[lay.slack[t]] = term.unit * np.abs(value)
        return x

    def model_decrease(self, x: Array, inputs: Array, states: Array) -> float:
        """Predicted change of the scaled cost's linear model (gradient and L1 slacks) along the
        QP step: the directional derivative the line search compares against (≤ 0)."""
        ocp, lay = self.ocp, self.layout
        change = 0.0
        w_f = ocp.weights.destination
        if w_f > 0:
            rows, ends = np.arange(ocp.n_aircraft), ocp.terminal
            d = states[rows, ends, :2] - ocp.targets
            unit_d, _ = _unit(d, np.array([1.0, 0.0]))
            step = x[lay.dx[rows, ends - 1, :2]]
            change += float(np.sum(self.obj * w_f * LENGTH_SCALE * unit_d * step))
        for t, (c, is_change, weight, unit) in enumerate(self.terms):
            old = inputs[:, :, c]
            if is_change:
                old = old - np.concatenate([ocp.u_prev[:, None, c], old[:, :-1]], axis=1)
            change += float(self.obj * weight * np.sum(x[lay.slack[t]] - unit * np.abs(old)))
        return change


def _clip_psd(blocks: Array) -> Array:
    """Each symmetric block (..., k, k) with its negative eigenvalues set to zero."""
    sym = 0.5 * (blocks + np.swapaxes(blocks, -1, -2))
    vals, vecs = np.linalg.eigh(sym)
    vals = np.maximum(vals, 0.0)
    clipped: Array = np.einsum("...ij,...j,...kj->...ik", vecs, vals, vecs)
    return clipped
