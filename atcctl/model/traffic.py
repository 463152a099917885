"""Random traffic through a circular sector (the ``traffic`` block), drawn from a seed.

Each aircraft enters the sector at a point of its boundary and flies straight to an exit point
within ±60° of the point opposite (so that every path crosses the middle of the sector, where
the conflicts are), at a speed drawn from the block's range. An aircraft that enters at time t
starts, at time 0, where its straight flight puts it t earlier: outside the sector, already on
its way. The spacing holds at every entry and exit: when an aircraft enters or leaves the
sector, every other aircraft flying then (on its straight flight, not yet at its exit) is at
least ``spacing`` from it; and at time 0 every two aircraft are. Between those instants the
flights may conflict: that is the controllers' work. The aircraft are placed one after another
by rejection: each draws batches of candidates until one keeps the spacing from those placed
before it, checked for the whole batch at once.

Determinism: the seed starts three independent streams (numpy ``SeedSequence.spawn``): the
aircraft's candidates, the entry times and the forbidden areas. So the same block gives the
same aircraft, the first k aircraft of a block do not depend on how many follow, and adding
areas does not move the aircraft. Only ``Generator.uniform`` and ``Generator.exponential`` are
drawn from; numpy keeps those streams across releases, but does not promise to, so a new numpy
major version could in principle change what a seed gives (``atcctl expand`` freezes a case).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.model.generators import (
    Generated,
    Refusal,
    Traffic,
    area_names,
    make_aircraft,
)
from atcctl.model.scenario import ForbiddenArea, Vec2

Array = NDArray[np.float64]

BATCH = 64  # candidates drawn at once for one aircraft or area
TRIES = 32  # batches before giving up: 2,048 candidates each
EXIT_SPREAD = math.pi / 3  # the exit lies within this of the point opposite the entry


def fits_on_boundary(radius_m: float, spacing_m: float) -> int:
    """How many points at least ``spacing_m`` apart fit on a circle of ``radius_m`` (evenly
    spaced, the most that can): n with 2·R·sin(π/n) ≥ spacing."""
    if spacing_m > 2.0 * radius_m:
        return 1
    angle = math.asin(spacing_m / (2.0 * radius_m))
    if angle <= math.pi / sys.maxsize:  # a spacing that small limits nothing (asin may be 0)
        return sys.maxsize
    return max(1, math.floor(math.pi / angle + 1e-9))


@dataclass(frozen=True)
class Flights:
    """Straight flights, one row each: position at time 0 (m), velocity (m/s), and the times
    (s) at which each enters and leaves the sector."""

    start: Array  # (n, 2)
    velocity: Array  # (n, 2)
    enters: Array  # (n,)
    leaves: Array  # (n,)

    def __len__(self) -> int:
        return len(self.enters)

    def __getitem__(self, rows: slice | int) -> Flights:
        at = rows if isinstance(rows, slice) else slice(rows, rows + 1)
        return Flights(self.start[at], self.velocity[at], self.enters[at], self.leaves[at])


def spaced(candidates: Flights, placed: Flights, spacing_m: float) -> NDArray[np.bool_]:
    """Which candidates keep ``spacing_m`` from every placed flight at time 0 and whenever one
    of the two enters or leaves the sector while the other is still flying, (B,)."""
    if not len(placed):
        return np.ones(len(candidates), dtype=bool)
    a_i, b_i = candidates.enters[:, None], candidates.leaves[:, None]  # (B, 1)
    a_j, b_j = placed.enters[None, :], placed.leaves[None, :]  # (1, k)
    ok = np.ones(len(candidates), dtype=bool)
    for t, flying in (
        (np.zeros_like(a_i), np.ones_like(a_i, dtype=bool)),
        (a_i, a_i <= b_j),
        (b_i, b_i <= b_j),
        (a_j, a_j <= b_i),
        (b_j, b_j <= b_i),
    ):
        when = np.broadcast_to(t, np.broadcast_shapes(a_i.shape, a_j.shape))[..., None]
        mine = candidates.start[:, None, :] + candidates.velocity[:, None, :] * when
        theirs = placed.start[None, :, :] + placed.velocity[None, :, :] * when
        gap = np.hypot(*np.moveaxis(mine - theirs, -1, 0))
        ok &= np.all((gap >= spacing_m) | ~flying, axis=1)
    return ok


def traffic(spec: Traffic) -> Generated | Refusal:
    impossible = _impossible(spec)
    if impossible is not None:
        return impossible
    streams = np.random.SeedSequence(spec.seed).spawn(3)
    draws, timing, placing = (np.random.default_rng(s) for s in streams)
    n = spec.count
    times = _entry_times(spec, timing)
    centre = np.array([spec.center.x, spec.center.y])
    placed = Flights(np.empty((n, 2)), np.empty((n, 2)), np.empty(n), np.empty(n))
    entries, exits, speeds = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    for k in range(n):
        for _ in range(TRIES):
            e, x, v, candidates = _candidates(spec, centre, times[k], draws)
            hits = np.flatnonzero(spaced(candidates, placed[:k], spec.spacing_m))
            if hits.size:
                first = hits[0]
                entries[k], exits[k], speeds[k] = e[first], x[first], v[first]
                for mine, theirs in zip(
                    (placed.start, placed.velocity, placed.enters, placed.leaves),
                    (candidates.start, candidates.velocity, candidates.enters, candidates.leaves),
                    strict=True,
                ):
                    mine[k] = theirs[first]
                break
        else:
            return _crowded(spec, k)
    areas = _areas(spec, centre, np.concatenate([entries, exits]), placing)
    if isinstance(areas, Refusal):
        return areas
    track = exits - entries
    planes = make_aircraft(
        spec,
        [Vec2(float(p[0]), float(p[1])) for p in placed.start],
        [float(h) for h in np.arctan2(track[:, 0], track[:, 1])],
        [float(v) for v in speeds],
        [Vec2(float(p[0]), float(p[1])) for p in exits],
    )
    remarks = tuple(
        f"in the sector from {t_in:.1f} s to {t_out:.1f} s"
        for t_in, t_out in zip(placed.enters.tolist(), placed.leaves.tolist(), strict=True)
    )
    return Generated(spec, planes, areas, remarks)


def _impossible(spec: Traffic) -> Refusal | None:
    """A request no draw can meet."""
    fit = fits_on_boundary(spec.radius_m, spec.spacing_m)
    n = spec.count
    at_once = spec.interval_s is None and spec.entry.is_fixed
    if at_once and n > fit:
        # the spacing and radius at which n evenly spaced points would just fit
        spacing = 2.0 * spec.radius_m * math.sin(math.pi / n)
        radius = spec.spacing_m / (2.0 * math.sin(math.pi / n))
        return Refusal(
            "E119",
            "aircraft",
            f"{n} aircraft entering at once do not fit {_km(spec.spacing_m)} apart on the "
            f"boundary of traffic {spec.name} (radius {_km(spec.radius_m)}): at most {fit} do",
            f"lower aircraft to {fit} (random placement fills about three quarters of that), "
            f"the spacing to {math.floor(spacing / 10.0) / 100.0:g} km, raise the radius to "
            f"{math.ceil(radius / 1000.0):g} km, or spread the entries: entry 0 .. 20 min",
        )
    if spec.areas and spec.area_radius.low >= spec.radius_m:
        return Refusal(
            "E119",
            "areas",
            f"forbidden areas of radius {_km(spec.area_radius.low)} do not fit inside traffic "
            f"{spec.name}'s sector of radius {_km(spec.radius_m)}",
            "give the areas a radius well below the sector's",
        )
    return None


def _entry_times(spec: Traffic, rng: np.random.Generator) -> Array:
    """When each aircraft enters the sector (s): a Poisson stream whose first enters at 0, or
    uniformly in the ``entry`` range (no draws when it is one value)."""
    n = spec.count
    if spec.interval_s is not None:
        gaps = rng.exponential(spec.interval_s, n - 1)
        return np.concatenate([[0.0], np.cumsum(gaps)])
    if spec.entry.is_fixed:
        return np.full(n, spec.entry.low)
    return rng.uniform(spec.entry.low, spec.entry.high, n)


def _on_boundary(spec: Traffic, centre: Array, bearing: Array) -> Array:
    """Points of the sector's boundary at these bearings (clockwise from north), (B, 2)."""
    points: Array = centre + spec.radius_m * np.stack([np.sin(bearing), np.cos(bearing)], axis=1)
    return points


def _candidates(
    spec: Traffic, centre: Array, enters: float, rng: np.random.Generator
) -> tuple[Array, Array, Array, Flights]:
    """A batch of entry points, exit points, speeds and the flights between them, entering at
    ``enters`` s."""
    bearing = rng.uniform(0.0, 2.0 * math.pi, BATCH)
    across = bearing + math.pi + rng.uniform(-EXIT_SPREAD, EXIT_SPREAD, BATCH)
    speed = rng.uniform(spec.speed.low, spec.speed.high, BATCH)
    e, x = _on_boundary(spec, centre, bearing), _on_boundary(spec, centre, across)
    length = np.hypot(*(x - e).T)
    velocity = (x - e) * (speed / length)[:, None]
    start = e - velocity * enters
    flights = Flights(start, velocity, np.full(BATCH, enters), enters + length / speed)
    return e, x, speed, flights


def _clear(candidates: Array, placed: Array, distance: float) -> NDArray[np.bool_]:
    """Which candidates are at least ``distance`` from every placed point."""
    if not len(placed):
        return np.ones(len(candidates), dtype=bool)
    gap = candidates[:, None, :] - placed[None, :, :]
    return np.asarray(np.all(np.hypot(gap[..., 0], gap[..., 1]) >= distance, axis=1))


def _areas(
    spec: Traffic, centre: Array, points: Array, rng: np.random.Generator
) -> tuple[ForbiddenArea, ...] | Refusal:
    """Forbidden circles wholly inside the sector, each at least ``spacing`` clear of every entry
    and exit point (so that none covers one, and an aircraft can enter and arrive)."""
    out = []
    for k, name in enumerate(area_names(spec.name, spec.areas)):
        radius = float(rng.uniform(spec.area_radius.low, spec.area_radius.high))
        for _ in range(TRIES):
            reach = (spec.radius_m - radius) * np.sqrt(rng.uniform(0.0, 1.0, BATCH))
            bearing = rng.uniform(0.0, 2.0 * math.pi, BATCH)
            at = centre + reach[:, None] * np.stack([np.sin(bearing), np.cos(bearing)], axis=1)
            hits = np.flatnonzero(_clear(at, points, radius + spec.spacing_m))
            if hits.size:
                c = at[hits[0]]
                out.append(ForbiddenArea(name, Vec2(float(c[0]), float(c[1])), radius, spec.span))
                break
        else:
            return Refusal(
                "E120",
                "areas",
                f"the draws of seed {spec.seed} found no place for forbidden area {k + 1} of "
                f"traffic {spec.name} (radius {_km(radius)}) inside the sector that keeps "
                f"{_km(spec.spacing_m)} from every entry and exit point, in "
                f"{TRIES * BATCH:,} tries",
                "try another seed, fewer or smaller areas, or a larger sector",
            )
    return tuple(out)


def _crowded(spec: Traffic, k: int) -> Refusal:
    fit = fits_on_boundary(spec.radius_m, spec.spacing_m)
    at_once = spec.interval_s is None and spec.entry.is_fixed
    limit = (
        f" (at most {fit} fit on this boundary evenly spaced; random placement fills about "
        "three quarters of that)"
        if at_once
        else ""
    )
    return Refusal(
        "E120",
        "aircraft",
        f"the draws of seed {spec.seed} placed {k} of traffic {spec.name}'s {spec.count} "
        f"aircraft, then found none in {TRIES * BATCH:,} tries for aircraft {k + 1} that enters "
        f"and leaves the sector {_km(spec.spacing_m)} from every other aircraft flying then",
        "try another seed, fewer aircraft, a smaller spacing, a larger radius or entries spread "
        f"over a longer time{limit}",
    )


def _km(metres: float) -> str:
    return f"{metres / 1000.0:.3g} km"
