"""The geometry the constraints are linearized with: predicted paths between samples and their
closest point of approach, the tangent half-planes of the forbidden circles and of the separation
circle, the side by which a track leaves a group of circles, and the relative track of a pair.

Ties (a point exactly on the track through a centre, a head-on pair on one line) turn right, so
that every run makes the same choice.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from atcctl.control.ocp.scales import Array, IntArray
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization

PATH_GRID = 16  # points per interval searched for the closest point, before refinement
# A go-around (go_around) lasts until the tightest turn toward the destination passes within
# this share of the arrival radius less than the radius itself (a 5 km radius: within 3 km):
# at 0 the turn would pass on the arrival circle, and one a little wider orbits again.
GO_AROUND_SHARE = 0.4


def _path_motion(
    states: Array, inputs: Array, t: Array, method: Discretization
) -> tuple[Array, Array, Array]:
    """Predicted position, velocity and acceleration (each (..., M, 2)) at times t (..., M)
    into each interval (states (..., 4), inputs (..., 2)): the exact arc, or for Euler the
    straight segment its step predicts."""
    x, y, v, phi = (states[..., None, c] for c in range(4))
    if method is Discretization.EULER:
        direction = _track_of(phi)
        position = np.stack([x, y], axis=-1) + (v * t)[..., None] * direction
        velocity = np.broadcast_to(v[..., None] * direction, position.shape)
        return position, velocity, np.zeros_like(position)
    alpha, beta = inputs[..., None, 0], inputs[..., None, 1]
    position = dynamics.position_at(states[..., None, :], inputs[..., None, :], t)
    speed, heading = v + alpha * t, phi + beta * t
    direction = _track_of(heading)
    across = _right_of(heading)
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


def unit_vectors(d: Array, fallback: Array) -> tuple[Array, Array]:
    """Unit vectors of d (..., 2) and their norms; where d is exactly zero, ``fallback``."""
    norm = np.linalg.norm(d, axis=-1)
    safe = norm > 1e-9
    unit = np.where(safe[..., None], d / np.where(safe, norm, 1.0)[..., None], fallback)
    return unit, norm


def tangent(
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
    track = _track_of(heading)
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
    """Connected groups of overlapping circles (a wall of circles is one obstacle), each
    labelled by its lowest circle index.

    The connected components of the overlap graph in one pass: label propagation took one
    round per circle of the longest chain, each over all m² pairs (m³ for a wall)."""
    m = radii.size
    if m <= 1:
        return np.arange(m, dtype=np.int64)
    d = np.linalg.norm(centers[:, None, :] - centers[None, :, :], axis=-1)
    touch = d < radii[:, None] + radii[None, :]
    if np.count_nonzero(touch) == m:  # only each circle itself: no groups (and no graph's cost)
        return np.arange(m, dtype=np.int64)
    _, component = connected_components(sp.csr_matrix(touch), directed=False)
    lowest = np.full(m, m, dtype=np.int64)
    np.minimum.at(lowest, component, np.arange(m, dtype=np.int64))
    group: IntArray = lowest[component]
    return group


def exit_side(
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
    track = _track_of(heading)
    rel = centers[None, :, :] - points[:, None, :]  # (r, m, 2)
    along = np.sum(rel * track[:, None, :], axis=-1)
    lat = np.sum(rel * right[:, None, :], axis=-1)  # centre's offset to the right of the point
    half = np.sqrt(np.maximum(radii[None, :] ** 2 - along**2, 0.0))
    cut = np.abs(along) < radii[None, :]  # the line across the track meets the circle
    lo = np.where(cut, lat - half, np.inf)
    hi = np.where(cut, lat + half, -np.inf)
    low, high = _chord_union(lo, hi)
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


def _chord_union(lo: Array, hi: Array) -> tuple[Array, Array]:
    """Per row, the interval [low, high] that grows from the point (0) over every chord
    [lo, hi] (r, m) that overlaps it, directly or through other chords (closed intervals;
    a chord not cut is [inf, −inf] and touches nothing).

    A sweep: sorted by their low ends, with the point as the interval [0, 0], chords chain
    while each starts at or before the running maximum of the high ends; the point's chain is
    the union. Only min and max of the chords' own ends: exactly what growing the interval
    round by round gave, without the m rounds over r × m (cubic in the circles)."""
    r = lo.shape[0]
    ends_lo = np.concatenate([lo, np.zeros((r, 1))], axis=1)  # the point is the last column
    ends_hi = np.concatenate([hi, np.zeros((r, 1))], axis=1)
    order = np.argsort(ends_lo, axis=1, kind="stable")
    sorted_lo = np.take_along_axis(ends_lo, order, axis=1)
    sorted_hi = np.take_along_axis(ends_hi, order, axis=1)
    reach = np.maximum.accumulate(sorted_hi, axis=1)
    breaks = np.zeros(sorted_lo.shape, dtype=bool)
    breaks[:, 1:] = sorted_lo[:, 1:] > reach[:, :-1]
    chain = np.cumsum(breaks, axis=1)
    point = np.argmax(order == lo.shape[1], axis=1)
    mine = chain == chain[np.arange(r), point][:, None]
    low = np.min(np.where(mine, sorted_lo, 0.0), axis=1)
    high = np.max(np.where(mine, sorted_hi, 0.0), axis=1)
    return low, high


def relative_track(heading_i: Array, heading_j: Array) -> Array:
    """The direction of i's motion relative to j (equal speeds assumed, as the tie rule only
    needs a side); i's own heading when they fly the same way."""
    dx = np.sin(heading_i) - np.sin(heading_j)
    dy = np.cos(heading_i) - np.cos(heading_j)
    return np.where(np.hypot(dx, dy) > 1e-9, np.arctan2(dx, dy), heading_i)


def chord_minima(states: Array, keep_m: float, upper_m: float) -> Array:
    """(pairs in np.triu_indices order, N): the separation at each pair's samples 1..N that
    keeps ``keep_m`` on the straight chords between them, for the relative motion of the plan
    ``states`` (n, N+1, 4), at most ``upper_m``. A chord of length c whose ends are M from the
    other aircraft comes within √(M² − (c/2)²) of it, so M = √(D² + (c/2)²), with c the
    longer of the two chords that meet at the sample (the last sample's own). Head-on at
    v_max, c/2 = v_max·c_r: eq. 34's margin; a pair flying side by side keeps D."""
    i, j = np.triu_indices(states.shape[0], 1)
    relative = states[i, :, :2] - states[j, :, :2]  # (pairs, N+1, 2)
    chord = np.linalg.norm(np.diff(relative, axis=1), axis=-1)  # the interval before state k
    after = np.concatenate([chord[:, 1:], chord[:, -1:]], axis=1)
    minima: Array = np.minimum(np.hypot(keep_m, np.maximum(chord, after) / 2), upper_m)
    return minima


def give_way(x0: Array, horizon_s: float, separation_m: float) -> Array:
    """Per pair (np.triu_indices order): +1 when i gives way to j, -1 when j gives way to i, 0
    when there is no tie to break or the rules of the air do not decide it (head-on and
    overtaking, where both keep right). A tie is a conflict (straight flight from ``x0`` brings
    the pair within the separation within ``horizon_s``) whose two aircraft reach the crossing
    of their tracks within a separation of each other; the one that has the other on its right
    gives way."""
    n = x0.shape[0]
    i, j = np.triu_indices(n, 1)
    p = x0[:, :2]
    track = _track_of(x0[:, 3])
    v = x0[:, 2:3] * track
    conflict = dynamics.straight_closest_m(p[i] - p[j], v[i] - v[j], horizon_s) < separation_m
    # near-symmetric: the two reach the crossing of their tracks within a separation of each
    # other (otherwise the one that is there first has the cheaper way out, and no tie)
    cross = track[i, 0] * track[j, 1] - track[i, 1] * track[j, 0]
    parallel = np.abs(cross) < 1e-9
    safe = np.where(parallel, 1.0, cross)
    # p_i + a·u_i = p_j + b·u_j: a = (r × u_j)/(u_i × u_j) with r = p_j − p_i, likewise b
    rel = p[j] - p[i]
    a = (rel[:, 0] * track[j, 1] - rel[:, 1] * track[j, 0]) / safe
    b = (rel[:, 0] * track[i, 1] - rel[:, 1] * track[i, 0]) / safe
    speed = x0[:, 2]
    lag = np.abs(a / speed[i] - b / speed[j]) * 0.5 * (speed[i] + speed[j])
    tied = ~parallel & (a > 0) & (b > 0) & (lag < separation_m)
    right = _right_of(x0[:, 3])
    j_right_of_i = np.sum((p[j] - p[i]) * right[i], axis=-1) > 1e-6 * separation_m
    i_right_of_j = np.sum((p[i] - p[j]) * right[j], axis=-1) > 1e-6 * separation_m
    out = np.zeros(i.size)
    decided = conflict & tied
    out[decided & j_right_of_i & ~i_right_of_j] = 1.0
    out[decided & i_right_of_j & ~j_right_of_i] = -1.0
    return out


def go_around(
    x0: Array, targets: Array, turn_radius_m: float, arrival_m: float, reach_m: float
) -> Array:
    """The targets (n, 2), each one that the aircraft cannot reach by turning replaced by the
    point ``reach_m`` straight ahead: the go-around (docs/control.md, "Go-around"). The
    circle of the aircraft's tightest turn (``turn_radius_m``) on the target's side passes a
    target nearer its centre than R − (1 − GO_AROUND_SHARE)·arrival_m by more than that. The
    terminal cost's best point is then on that circle, and the aircraft orbits its
    destination at full turn rate (phase III, 20 aircraft seed 3: sl-ac 13 minutes around a
    23 km circle, 5.83 km from its destination on every lap). Flying straight on moves the
    circle off the target, until the turn toward it passes within (1 − GO_AROUND_SHARE) of the
    arrival radius. A target straight ahead or behind is judged by the right-hand circle."""
    if not np.isfinite(turn_radius_m) or turn_radius_m <= arrival_m:
        return targets
    heading = x0[:, 3]
    track = _track_of(heading)
    right = _right_of(heading)
    to_target = targets - x0[:, :2]
    side = np.where(np.sum(to_target * right, axis=-1) < 0.0, -1.0, 1.0)
    centre = x0[:, :2] + (side * turn_radius_m)[:, None] * right
    inside = (
        np.linalg.norm(targets - centre, axis=-1)
        < turn_radius_m - (1.0 - GO_AROUND_SHARE) * arrival_m
    )
    if not inside.any():
        return targets
    out = targets.copy()
    out[inside] = x0[inside, :2] + reach_m * track[inside]
    return out


def _track_of(heading: Array) -> Array:
    """The unit vector along a heading (clockwise from north): (sin, cos)."""
    return np.stack([np.sin(heading), np.cos(heading)], axis=-1)


def _right_of(heading: Array) -> Array:
    """The unit vector to the right of a heading (clockwise from north): ties turn right."""
    return np.stack([np.cos(heading), -np.sin(heading)], axis=-1)


def heading_at(start: Array, held: Array, t: Array, method: Discretization) -> Array:
    """The predicted heading at time t into an interval (Euler: the sample's, held)."""
    if method is Discretization.EULER:
        return start[:, 3]
    return start[:, 3] + held[:, 1] * t
