"""Conflict detection and resolution by the Modified Voltage Potential, as BlueSky implements
it, in atcctl's plane (docs/control.md, "MVP").

BlueSky 1.1's sources, followed formula by formula: the state-based detection of
``bluesky/traffic/asas/statebased.py`` (closest point of approach of straight flight within a
look-ahead), the resolution of ``mvp.py`` (per conflict pair the minimum-displacement velocity
change, summed over the pairs) and the ending of a resolution of ``resolution.py``
(``resumenav``: past the closest point and clear). Everything is over arrays of aircraft and
of pairs: no Python loop over pairs. BlueSky's flat-earth geometry on latitude and longitude is
atcctl's x, y in metres; there is no vertical dimension and no wind, so a track is a heading
and a ground speed an airspeed.

Every conflict is seen from both sides, as BlueSky's ``confpairs`` hold (i, j) and (j, i): each
aircraft of a pair moves by the pair's whole velocity change, in opposite directions (its
horizontal resolution is not halved; the vertical one, which atcctl does not have, is).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.model.scenario import Resolution

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

TIE_M = 10.0  # mvp.py: a closest approach nearer than this is a head-on tie
BOUNCING_RAD = np.radians(30.0)  # resolution.py: tracks this close apart keep resolving


def velocities(states: Array) -> Array:
    """(n, 2) east and north velocity of states (n, 4) = (x, y, v, φ)."""
    v, phi = states[:, 2], states[:, 3]
    return np.stack([v * np.sin(phi), v * np.cos(phi)], axis=1)


@dataclass(frozen=True)
class Conflicts:
    """The conflicts of one detection, as ordered pairs (own, intruder), row-major as
    BlueSky's ``np.where(swconfl)`` lists them; each unordered pair appears twice."""

    own: IntArray  # (m,)
    intruder: IntArray  # (m,)
    position: Array  # (m, 2) the intruder's position relative to its own aircraft, m
    velocity: Array  # (m, 2) its velocity relative to its own aircraft, m/s
    distance_m: Array  # (m,)
    tcpa_s: Array  # (m,) time to the closest point of approach
    dcpa_m: Array  # (m,) distance at the closest point of approach
    tlos_s: Array  # (m,) time to the loss of separation (negative: lost already)
    matrix: BoolArray  # (n, n) [own, intruder]

    @property
    def any(self) -> bool:
        return bool(self.own.size)


def detect(
    positions: Array,
    velocity: Array,
    zone_m: float,
    lookahead_s: float,
    present: BoolArray | None = None,
) -> Conflicts:
    """statebased.py's detection: a pair is in conflict when straight flight at the present
    velocities brings it within ``zone_m`` (the protected zone: the scenario's δ), the
    intrusion has not ended, and it begins within ``lookahead_s``. Only aircraft ``present``
    (default all) take part."""
    n = positions.shape[0]
    rel = positions[None, :, :] - positions[:, None, :]  # [i, j]: j relative to i
    vel = velocity[None, :, :] - velocity[:, None, :]
    dist2 = np.einsum("ijk,ijk->ij", rel, rel)
    speed2 = np.einsum("ijk,ijk->ij", vel, vel)
    speed2 = np.where(np.abs(speed2) < 1e-6, 1e-6, speed2)  # BlueSky's floor
    tcpa = -np.einsum("ijk,ijk->ij", vel, rel) / speed2
    dcpa2 = np.abs(dist2 - tcpa * tcpa * speed2)
    r2 = zone_m * zone_m
    inside = np.sqrt(np.maximum(0.0, r2 - dcpa2)) / np.sqrt(speed2)
    t_in, t_out = tcpa - inside, tcpa + inside
    conflict = (dcpa2 < r2) & (t_out > 0.0) & (t_in < lookahead_s)
    conflict[np.diag_indices(n)] = False
    if present is not None:
        conflict &= present[:, None] & present[None, :]
    own, intruder = (a.astype(np.int64) for a in np.nonzero(conflict))
    return Conflicts(
        own=own,
        intruder=intruder,
        position=rel[own, intruder],
        velocity=vel[own, intruder],
        distance_m=np.sqrt(dist2[own, intruder]),
        tcpa_s=tcpa[own, intruder],
        dcpa_m=np.sqrt(dcpa2[own, intruder]),
        tlos_s=t_in[own, intruder],
        matrix=conflict,
    )


def pair_changes(conflicts: Conflicts, zone_m: float) -> Array:
    """mvp.py's ``MVP`` for every pair: (m, 2) the velocity change that moves the closest
    point of approach out to ``zone_m`` (δ times the margin) in the time left to it, along the
    line from the intruder's closest point to the own aircraft's. Subtracted from the own
    aircraft's velocity."""
    rel, vel = conflicts.position, conflicts.velocity
    dist, tcpa = conflicts.distance_m, conflicts.tcpa_s
    dcpa = rel + vel * tcpa[:, None]
    dabs = np.hypot(dcpa[:, 0], dcpa[:, 1])
    intrusion = zone_m - dabs
    # Head-on: no first-order reason to go either way. BlueSky takes the closest point 10 m
    # across the relative position, (y, −x)/|r|·10, which turns both aircraft left.
    tie = dabs <= TIE_M
    across = np.stack([rel[:, 1], -rel[:, 0]], axis=1) / np.maximum(dist, 1e-9)[:, None] * TIE_M
    dcpa = np.where(tie[:, None], across, dcpa)
    dabs = np.where(tie, TIE_M, dabs)
    # Outside the zone the displacement is corrected so that the new relative track grazes
    # the zone's tangent instead of cutting it ("erratum").
    outside = (zone_m < dist) & (dabs < dist)
    safe = np.where(outside, dist, 1.0)
    erratum = np.cos(
        np.arcsin(np.where(outside, zone_m / safe, 0.0))
        - np.arcsin(np.where(outside, dabs / safe, 0.0))
    )
    amount = np.where(outside, zone_m / erratum - dabs, intrusion)
    # |tcpa|: it turns negative once inside the zone. At the closest point itself BlueSky
    # divides by zero; the floor makes that an escape along dcpa at the speed bound instead.
    time = np.maximum(np.abs(tcpa), 1e-6)
    change: Array = (amount / (time * dabs))[:, None] * dcpa
    return change


def resolution_change(n: int, conflicts: Conflicts, zone_m: float) -> Array:
    """(n, 2) each aircraft's velocity change: minus the sum of its pairs' (mvp.py's
    ``resolve``), summed in BlueSky's order."""
    change = np.zeros((n, 2))
    np.subtract.at(change, conflicts.own, pair_changes(conflicts, zone_m))
    return change


def commanded(
    velocity: Array, states: Array, change: Array, resolve: Resolution
) -> tuple[Array, Array]:
    """The heading (rad) and speed (m/s) of velocity + change, as ``resolve`` allows: both, or
    the heading at the present speed, or the speed on the present heading (mvp.py's
    swresohdg / swresospd). The speed is not yet bounded."""
    new = velocity + change
    heading = np.arctan2(new[:, 0], new[:, 1])
    speed = np.hypot(new[:, 0], new[:, 1])
    if resolve is Resolution.HEADING:
        return heading, states[:, 2].copy()
    if resolve is Resolution.SPEED:
        return states[:, 3].copy(), speed
    return heading, speed


def still_resolving(
    pairs: BoolArray,
    positions: Array,
    velocity: Array,
    present: BoolArray,
    separation_m: float,
    margin: float,
) -> tuple[BoolArray, BoolArray, BoolArray]:
    """resolution.py's ``resumenav`` over the pairs being resolved (n, n): a pair stays while
    both are present and it is not past its closest point, or is within δ, or is a bouncing
    conflict (tracks within 30°, within δ times the margin). Returns the pairs kept, which
    aircraft had a pair (their resolving flag is set anew), and which keep one."""
    rel = positions[None, :, :] - positions[:, None, :]
    vel = velocity[None, :, :] - velocity[:, None, :]
    past_cpa = np.einsum("ijk,ijk->ij", rel, vel) > 0.0
    dist = np.sqrt(np.einsum("ijk,ijk->ij", rel, rel))
    track = np.arctan2(velocity[:, 0], velocity[:, 1])
    apart = np.abs((track[:, None] - track[None, :] + np.pi) % (2 * np.pi) - np.pi)
    bouncing = (apart < BOUNCING_RAD) & (dist < separation_m * margin)
    both = present[:, None] & present[None, :]
    keep: BoolArray = pairs & both & (~past_cpa | (dist < separation_m) | bouncing)
    had = np.any(pairs & present[:, None], axis=1)
    return keep, had, np.any(keep, axis=1)


def wrap(angle: Array) -> Array:
    """An angle in [−π, π), as BlueSky's (d + 180) % 360 − 180: a half turn goes left."""
    wrapped: Array = (angle + np.pi) % (2 * np.pi) - np.pi
    return wrapped
