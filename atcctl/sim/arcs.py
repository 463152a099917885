"""The plant path between samples, refined to the exact arcs (docs/control.md, "Metrics"): the
closest approach over each plant step of two aircraft, or of an aircraft and a fixed point (a
forbidden area's centre, a destination), and the instants at which their distance crosses a
radius.

Over a plant step both fly the exact arcs of their held inputs, so the relative position
r(τ) = p(τ) − q(τ), 0 ≤ τ ≤ Δt, is smooth. Each step is sampled at GRID + 1 instants; the grid's
nearest point brackets the minimum, which safeguarded Newton on d/dτ ‖r‖² = 0 refines with the
arcs' exact positions, velocities and accelerations; a crossing ‖r‖ = R is bracketed by the grid
(or by the refined minimum) and refined the same way on ‖r‖² − R². Both iterate to TIME_TOL_S.

Only steps whose grid can hide something are refined: ‖ṙ‖ ≤ W over a step (the sum of the two
speeds), so between grid points ‖r‖ is at most W·Δt/(2·GRID) below the nearest grid point's.

`atcctl.control.ocp.geometry.closest_approach` solves the first problem for the QP's rows, with a
fixed grid and three Newton steps: enough for a linearization point, but it neither brackets nor
iterates to a tolerance, and a metric is promised to the millimetre.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from atcctl.model import dynamics

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

GRID = 16  # grid intervals per plant step: they only bracket the refinement
TIME_TOL_S = 1e-7  # minima and crossings to 0.1 µs: 0.05 mm at a closing speed of 500 m/s
MAX_ITERATIONS = 60  # bisection alone narrows 2/GRID of a 10 min step below TIME_TOL_S in 30

# (rows, τ) → relative position, velocity and acceleration (each (len(rows), 2)) at τ into the
# steps ``rows`` of a Relative.
Motion = Callable[[IntArray, Array], tuple[Array, Array, Array]]


def arc_motion(states: Array, inputs: Array, tau: Array) -> tuple[Array, Array, Array]:
    """Position, velocity and acceleration (each (K, 2)) at τ (K,) into the exact arcs from
    ``states`` (K, 4) under ``inputs`` (K, 2): v̇ = α, φ̇ = β, still air."""
    position = dynamics.position_at(states, inputs, tau)
    alpha, beta = inputs[:, 0], inputs[:, 1]
    speed = states[:, 2] + alpha * tau
    heading = states[:, 3] + beta * tau
    along = np.stack([np.sin(heading), np.cos(heading)], axis=-1)
    across = np.stack([np.cos(heading), -np.sin(heading)], axis=-1)  # to the right
    velocity = speed[:, None] * along
    acceleration = alpha[:, None] * along + (speed * beta)[:, None] * across
    return position, velocity, acceleration


@dataclass(frozen=True)
class Track:
    """One aircraft's samples (T,), and its plant steps: the samples k it flies from (to k + 1),
    its positions at GRID + 1 instants of each step, and its largest speed over each."""

    times_s: Array  # (T,)
    present: NDArray[np.bool_]  # (T,)
    states: Array  # (T, 4), NaN where absent
    inputs: Array  # (T, 2)
    steps: IntArray  # (K,)
    grid: Array  # (K, GRID + 1, 2)
    speed: Array  # (K,)

    @classmethod
    def of(cls, times_ms: NDArray[np.int64], states: Array, inputs: Array) -> Track:
        present = np.asarray(~np.isnan(states[:, 0]))
        steps = np.flatnonzero(present[:-1] & present[1:]).astype(np.int64)
        times_s = times_ms / 1000.0
        dt = times_s[steps + 1] - times_s[steps]
        tau = dt[:, None] * np.linspace(0.0, 1.0, GRID + 1)[None, :]
        s, u = states[steps], inputs[steps]
        grid = dynamics.position_at(s[:, None, :], u[:, None, :], tau)
        # The step's ends are the samples themselves, so that the end of one step and the start
        # of the next are the same numbers and an interval crossing the sample is one interval.
        grid[:, 0] = s[:, :2]
        grid[:, -1] = states[steps + 1, :2]
        speed = np.maximum(np.abs(s[:, 2]), np.abs(s[:, 2] + u[:, 0] * dt))
        return cls(times_s, present, states, inputs, steps, grid, speed)


@dataclass(frozen=True)
class Relative:
    """One aircraft relative to another, or to a fixed point, over what they share: each plant
    step both fly, and each sample both are present at that is no step's end (Δt = 0)."""

    samples: IntArray  # (S,) the sample each row starts at, increasing
    start_s: Array  # (S,)
    dt_s: Array  # (S,)
    grid: Array  # (S, GRID + 1, 2) relative positions (all equal where Δt = 0)
    speed: Array  # (S,) a bound on ‖ṙ‖ over the row
    motion: Motion

    @cached_property
    def tau(self) -> Array:
        """The grid's instants (S, GRID + 1), s into each row."""
        return self.dt_s[:, None] * np.linspace(0.0, 1.0, GRID + 1)[None, :]

    @cached_property
    def distances(self) -> Array:
        """‖r‖ (S, GRID + 1) on the grid, as √(dx² + dy²) in the plant's own rounding."""
        return np.asarray(np.sqrt(self.grid[..., 0] ** 2 + self.grid[..., 1] ** 2))

    @cached_property
    def _refined(self) -> tuple[Array, Array]:
        """τ* and ‖r(τ*)‖ of every row, NaN until :meth:`closest` has refined it."""
        return np.full(self.samples.size, np.nan), np.full(self.samples.size, np.nan)

    def closest(self, rows: IntArray) -> tuple[Array, Array]:
        """τ* and ‖r(τ*)‖ of ``rows`` (:func:`closest`), each row refined once: the smallest
        distance and the intervals ask for much the same rows."""
        t_star, d_star = self._refined
        todo = rows[np.isnan(d_star[rows])]
        if todo.size:
            t_star[todo], d_star[todo] = closest(self, todo)
        return t_star[rows], d_star[rows]

    @cached_property
    def lower_bound(self) -> Array:
        """(S,) a bound below each row's smallest distance on the continuous path."""
        return np.asarray(self.distances.min(axis=1) - self.speed * self.dt_s / (2 * GRID))


def _rows(both: NDArray[np.bool_]) -> tuple[IntArray, IntArray, IntArray]:
    """The steps (their sample indices) and the lone samples where ``both`` holds, and the order
    that sorts their concatenation by sample."""
    steps = np.flatnonzero(both[:-1] & both[1:]).astype(np.int64)
    covered = np.zeros(both.size, dtype=bool)
    covered[steps] = True
    covered[steps + 1] = True
    lone = np.flatnonzero(both & ~covered).astype(np.int64)
    order = np.argsort(np.concatenate([steps, lone]), kind="stable").astype(np.int64)
    return steps, lone, order


def _assemble(
    times_s: Array,
    steps: IntArray,
    lone: IntArray,
    order: IntArray,
    grid: Array,
    lone_r: Array,
    speed: Array,
    motion: Motion,
) -> Relative:
    """The Relative of the rows ``steps`` and ``lone`` in ``order``; ``motion`` takes samples."""
    samples = np.concatenate([steps, lone])[order]
    dt = np.concatenate([times_s[steps + 1] - times_s[steps], np.zeros(lone.size)])[order]
    lone_grid = np.broadcast_to(lone_r[:, None, :], (lone.size, GRID + 1, 2))
    rows_grid = np.concatenate([grid, lone_grid])[order]
    rows_speed = np.concatenate([speed, np.zeros(lone.size)])[order]

    def at(rows: IntArray, tau: Array) -> tuple[Array, Array, Array]:
        return motion(samples[rows], tau)

    return Relative(samples, times_s[samples], dt, rows_grid, rows_speed, at)


def pair(a: Track, b: Track) -> Relative:
    """``a`` relative to ``b``: r = p_a − p_b."""
    steps, lone, order = _rows(a.present & b.present)
    ia, ib = np.searchsorted(a.steps, steps), np.searchsorted(b.steps, steps)

    def motion(k: IntArray, tau: Array) -> tuple[Array, Array, Array]:  # k: samples
        p, v, acc = arc_motion(a.states[k], a.inputs[k], tau)
        q, w, bcc = arc_motion(b.states[k], b.inputs[k], tau)
        return p - q, v - w, acc - bcc

    return _assemble(
        a.times_s,
        steps,
        lone,
        order,
        a.grid[ia] - b.grid[ib],
        a.states[lone, :2] - b.states[lone, :2],
        a.speed[ia] + b.speed[ib],
        motion,
    )


def to_point(a: Track, point: Array) -> Relative:
    """``a`` relative to a fixed point (2,): r = p_a − point."""
    steps, lone, order = _rows(a.present)
    ia = np.searchsorted(a.steps, steps)

    def motion(k: IntArray, tau: Array) -> tuple[Array, Array, Array]:
        p, v, acc = arc_motion(a.states[k], a.inputs[k], tau)
        return p - point, v, acc

    return _assemble(
        a.times_s,
        steps,
        lone,
        order,
        a.grid[ia] - point,
        a.states[lone, :2] - point,
        a.speed[ia],
        motion,
    )


def _take(a: Array, rows: IntArray, cols: IntArray) -> Array:
    return np.asarray(a[rows, cols])


def closest(rel: Relative, rows: IntArray) -> tuple[Array, Array]:
    """τ* and ‖r(τ*)‖ (each (len(rows),)): each row's closest approach on the exact arcs.

    Started at the grid's nearest point and kept within its two neighbours (a minimum of ‖r‖
    over the row lies between them): safeguarded Newton on g = r·ṙ (half of d/dτ ‖r‖²),
    g' = ‖ṙ‖² + r·r̈, bisecting where Newton would leave the bracket. Should the iteration end
    farther away than the grid's point, which it does not on smooth arcs, that point is kept."""
    if rows.size == 0:
        return np.zeros(0), np.zeros(0)
    tau = rel.tau[rows]
    d = rel.distances[rows]
    m = np.argmin(d, axis=1)
    t = _take(tau, np.arange(rows.size), m)
    lo = _take(tau, np.arange(rows.size), np.maximum(m - 1, 0))
    hi = _take(tau, np.arange(rows.size), np.minimum(m + 1, GRID))
    live = rel.dt_s[rows] > 0
    for _ in range(MAX_ITERATIONS):
        if not live.any():
            break
        idx = np.flatnonzero(live)
        r, w, acc = rel.motion(rows[idx], t[idx])
        g = np.sum(r * w, axis=1)
        curvature = np.sum(w * w, axis=1) + np.sum(r * acc, axis=1)
        falling = g < 0  # the minimum is later than t
        lo[idx] = np.where(falling, t[idx], lo[idx])
        hi[idx] = np.where(falling, hi[idx], t[idx])
        step = g / np.where(curvature > 0, curvature, 1.0)
        newton = t[idx] - step
        use = (curvature > 0) & (newton >= lo[idx]) & (newton <= hi[idx])
        t[idx] = np.where(use, newton, 0.5 * (lo[idx] + hi[idx]))
        done = (use & (np.abs(step) < TIME_TOL_S)) | (hi[idx] - lo[idx] < TIME_TOL_S)
        live[idx[done]] = False
    r, _, _ = rel.motion(rows, t)
    refined = np.asarray(np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2))
    nearest = np.min(d, axis=1)
    keep = refined <= nearest
    return np.where(keep, t, _take(tau, np.arange(rows.size), m)), np.where(keep, refined, nearest)


def crossing(
    rel: Relative, rows: IntArray, lo: Array, hi: Array, radius: float, inside_first: Array
) -> Array:
    """τ (len(rows),) in [lo, hi] where ‖r‖ = radius, for brackets with one end inside (closer
    than the radius) and the other not: the end inside is hi, or lo where ``inside_first``.
    Safeguarded Newton on ‖r‖² − R², bisecting where Newton would leave the bracket."""
    lo, hi = lo.copy(), hi.copy()
    t = 0.5 * (lo + hi)
    live = hi - lo >= TIME_TOL_S
    for _ in range(MAX_ITERATIONS):
        if not live.any():
            break
        idx = np.flatnonzero(live)
        r, w, _ = rel.motion(rows[idx], t[idx])
        f = np.sum(r * r, axis=1) - radius**2
        slope = 2.0 * np.sum(r * w, axis=1)
        # the end on t's side of the radius moves to t
        moves_lo = (f < 0) == inside_first[idx]
        lo[idx] = np.where(moves_lo, t[idx], lo[idx])
        hi[idx] = np.where(moves_lo, hi[idx], t[idx])
        step = f / np.where(slope != 0, slope, 1.0)
        newton = t[idx] - step
        use = (slope != 0) & (newton >= lo[idx]) & (newton <= hi[idx])
        t[idx] = np.where(use, newton, 0.5 * (lo[idx] + hi[idx]))
        done = (use & (np.abs(step) < TIME_TOL_S)) | (hi[idx] - lo[idx] < TIME_TOL_S)
        live[idx[done]] = False
    return t


@dataclass(frozen=True)
class Inside:
    """The rows of a Relative that come closer than a radius: for each, the first entry and the
    last exit on its arcs (τ, s into the row), and its closest approach."""

    rows: IntArray
    entry: Array
    exit: Array
    closest_m: Array


def inside(rel: Relative, radius: float) -> Inside:
    """Every row whose exact arcs come closer than ``radius``, with its edges (a row that leaves
    and enters again within one plant step counts once: from its first entry to its last
    exit)."""
    rows = np.flatnonzero(rel.lower_bound < radius).astype(np.int64)
    t_star, d_star = rel.closest(rows)
    keep = d_star < radius
    rows, t_star, d_star = rows[keep], t_star[keep], d_star[keep]
    tau, d = rel.tau[rows], rel.distances[rows]
    dt = rel.dt_s[rows]
    n = np.arange(rows.size)
    grid_in = d < radius
    before = tau < t_star[:, None]  # grid points before the closest approach
    after = tau > t_star[:, None]

    # Entry: the first point inside of the grid and τ*, bracketed by the point before it.
    first = np.argmax(grid_in, axis=1)  # the first grid point inside (0 if none)
    grid_first = grid_in[n, first] & (tau[n, first] < t_star)
    last_before = np.maximum(np.sum(before, axis=1) - 1, 0)
    entry_lo = np.where(grid_first, tau[n, np.maximum(first - 1, 0)], tau[n, last_before])
    entry_hi = np.where(grid_first, tau[n, first], t_star)
    starts_inside = grid_in[:, 0]
    # Exit: the last point inside, bracketed by the point after it.
    last = GRID - np.argmax(grid_in[:, ::-1], axis=1)
    grid_last = grid_in[n, last] & (tau[n, last] > t_star)
    first_after = np.minimum(GRID + 1 - np.sum(after, axis=1), GRID)
    exit_lo = np.where(grid_last, tau[n, last], t_star)
    exit_hi = np.where(grid_last, tau[n, np.minimum(last + 1, GRID)], tau[n, first_after])
    ends_inside = grid_in[:, -1]

    entry = np.where(starts_inside, 0.0, np.nan)
    exit_ = np.where(ends_inside, dt, np.nan)
    todo = np.flatnonzero(~starts_inside)
    entry[todo] = crossing(
        rel, rows[todo], entry_lo[todo], entry_hi[todo], radius, np.zeros(todo.size, dtype=bool)
    )
    todo = np.flatnonzero(~ends_inside)
    exit_[todo] = crossing(
        rel, rows[todo], exit_lo[todo], exit_hi[todo], radius, np.ones(todo.size, dtype=bool)
    )
    return Inside(rows, entry, exit_, d_star)


def intervals(rel: Relative, radius: float) -> list[tuple[float, float, float]]:
    """The maximal intervals (start, end, smallest distance) in which the exact arcs are closer
    than ``radius``: each row's [entry, exit], joined across a sample inside."""
    ins = inside(rel, radius)
    out: list[tuple[float, float, float]] = []
    for i, row in enumerate(ins.rows.tolist()):
        start = float(rel.start_s[row] + ins.entry[i])
        end = float(rel.start_s[row] + ins.exit[i])
        joins = (
            i > 0
            and int(ins.rows[i - 1]) == row - 1
            and rel.samples[row] == rel.samples[row - 1] + 1
            and ins.exit[i - 1] == rel.dt_s[row - 1]
            and ins.entry[i] == 0.0
        )
        if joins:
            s, _, m = out[-1]
            out[-1] = (s, end, min(m, float(ins.closest_m[i])))
        else:
            out.append((start, end, float(ins.closest_m[i])))
    return out


def smallest(rel: Relative) -> float | None:
    """The smallest distance on the exact arcs (None when they share nothing)."""
    if rel.samples.size == 0:
        return None
    nearest = float(rel.distances.min())
    # Only a row whose bound is below the grid's best can hold the minimum.
    rows = np.flatnonzero(rel.lower_bound < nearest).astype(np.int64)
    _, d_star = rel.closest(rows)
    return float(min(nearest, d_star.min(initial=np.inf)))
