"""Generated scenarios: the ``encounter``, ``circle`` and ``traffic`` blocks as data, and what they
make, which is ordinary aircraft (and forbidden areas), so that everything downstream of the
compiler is unchanged. docs/language.md ("Generated scenarios") is this module for users.

An encounter and a circle are closed-form geometry, computed here; random traffic draws from a
seeded generator and lives in atcctl/model/traffic.py, which needs numpy (this module does not:
a file without random traffic compiles, and lints, without loading it).

A generator that cannot make what its block asks returns a :class:`Refusal` that names the
setting to change; the compiler turns it into a diagnostic there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

from atcctl.diagnostics import Span
from atcctl.model.scenario import Aircraft, ForbiddenArea, Range, Vec2

_NO_SPANS: Mapping[str, Span] = MappingProxyType({})

# One generator block makes at most this many aircraft: E203's limit per file
# (atcctl.lint.structure.MAX_AIRCRAFT; tests/lang/test_generators.py checks that they agree),
# checked before anything is made so that `aircraft 1e9` costs nothing.
MAX_GENERATED = 100

EAST = math.pi / 2  # the first aircraft's heading when the block does not give one
ORIGIN = Vec2(0.0, 0.0)  # the centre when the block does not give one
AT_ONCE = Range(0.0, 0.0)  # traffic entry times when the block gives none: all at time 0

# Two velocities closer than this (relative to the speed) are one: the aircraft fly in formation.
_SAME_VELOCITY = 1e-9


def _spans() -> Mapping[str, Span]:
    return _NO_SPANS


@dataclass(frozen=True)
class Encounter:
    """``encounter NAME { … }``: ``count`` aircraft whose straight flights converge on ``center``
    at ``time_to_conflict_s``; aircraft k (from 0) heads ``heading_rad + k·angle_rad`` at the
    k-th of ``count`` speeds spread evenly over ``speed``. With two aircraft, ``offset_m`` is
    their distance at closest approach (its sign picks the side)."""

    name: str
    count: int
    angle_rad: float
    speed: Range  # m/s
    time_to_conflict_s: float
    offset_m: float = 0.0
    center: Vec2 = ORIGIN
    heading_rad: float = EAST
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    kind: ClassVar[str] = "encounter"


@dataclass(frozen=True)
class Circle:
    """``circle NAME { … }``: ``count`` aircraft evenly on a circle, each flying through its
    centre to the opposite point; all are at the centre at radius / speed."""

    name: str
    count: int
    radius_m: float
    speed_mps: float
    center: Vec2 = ORIGIN
    heading_rad: float = EAST
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    kind: ClassVar[str] = "circle"


@dataclass(frozen=True)
class Traffic:
    """``traffic NAME { … }``: ``count`` aircraft crossing a circular sector in straight lines,
    from an entry point to an exit point on its boundary, drawn from ``seed``; optionally
    ``areas`` random forbidden circles inside the sector. See atcctl/model/traffic.py."""

    name: str
    count: int
    radius_m: float
    speed: Range  # m/s, drawn uniformly
    spacing_m: float  # between any two entry points, exit points and starting positions
    seed: int = 0
    entry: Range = AT_ONCE  # s: entry times, drawn uniformly
    interval_s: float | None = None  # instead of ``entry``: the mean gap of a Poisson stream
    center: Vec2 = ORIGIN
    areas: int = 0
    area_radius: Range = AT_ONCE  # m, drawn uniformly (unused without areas)
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    kind: ClassVar[str] = "traffic"


GeneratorSpec = Encounter | Circle | Traffic


@dataclass(frozen=True)
class Generated:
    """What one generator block made: its aircraft (and areas) and, for each aircraft, a remark
    for the expanded file ("enters the sector at 212.5 s"; empty when there is nothing to say)."""

    spec: GeneratorSpec
    aircraft: tuple[Aircraft, ...]
    forbidden: tuple[ForbiddenArea, ...] = ()
    remarks: tuple[str, ...] = ()


@dataclass(frozen=True)
class Refusal:
    """Why a generator cannot make what its block asks. ``code`` E119 when no draw could (the
    request is impossible), E120 when this seed's draws found no placement; ``key`` is the
    setting the diagnostic points at."""

    code: str
    key: str
    message: str
    hint: str


def aircraft_names(name: str, count: int) -> tuple[str, ...]:
    """``ring`` → ring1, ring2, …; a name that ends in a digit gets a dash (``c1`` → c1-1), so
    that ``c1``'s twelfth aircraft is not ``c11``'s second."""
    sep = "-" if name[-1:].isdigit() else ""
    return tuple(f"{name}{sep}{k}" for k in range(1, count + 1))


def area_names(name: str, count: int) -> tuple[str, ...]:
    return tuple(f"{name}_area{k}" for k in range(1, count + 1))


def spread(speeds: Range, count: int) -> list[float]:
    """``count`` speeds evenly from the range's low end to its high end (all equal when fixed)."""
    if count == 1 or speeds.is_fixed:
        return [speeds.low] * count
    step = (speeds.high - speeds.low) / (count - 1)
    return [speeds.low + k * step for k in range(count - 1)] + [speeds.high]


def wrapped(heading_rad: float) -> float:
    """The heading in [-π, π]: the ring's fourth aircraft heads -90 deg, not 270 deg."""
    return math.remainder(heading_rad, 2.0 * math.pi)


def direction(heading_rad: float) -> Vec2:
    """The unit vector of a heading, clockwise from north (+y)."""
    return Vec2(math.sin(heading_rad), math.cos(heading_rad))


def make_aircraft(
    spec: GeneratorSpec,
    starts: Sequence[Vec2],
    headings: Sequence[float],
    speeds: Sequence[float],
    destinations: Sequence[Vec2],
) -> tuple[Aircraft, ...]:
    """The generated aircraft, named after the block, each pointing at the block's name."""
    names = aircraft_names(spec.name, len(starts))
    return tuple(
        Aircraft(n, p, h, v, d, spec.span)
        for n, p, h, v, d in zip(names, starts, headings, speeds, destinations, strict=True)
    )


def encounter(spec: Encounter) -> Generated | Refusal:
    n, time = spec.count, spec.time_to_conflict_s
    headings = [wrapped(spec.heading_rad + k * spec.angle_rad) for k in range(n)]
    speeds = spread(spec.speed, n)
    velocities = [
        Vec2(v * u.x, v * u.y) for v, u in zip(speeds, map(direction, headings), strict=True)
    ]
    for i in range(n):
        for j in range(i + 1, n):
            du = Vec2(velocities[j].x - velocities[i].x, velocities[j].y - velocities[i].y)
            if math.hypot(du.x, du.y) <= _SAME_VELOCITY * max(speeds):
                return _formation(spec, i, j)
    if n > 2 and spec.offset_m != 0:
        return Refusal(
            "E119",
            "offset",
            f"'offset' in encounter {spec.name} is the closest approach of two aircraft; with "
            f"{n} aircraft all of them meet at the centre",
            f"write offset 0 nm, or aircraft 2 for a pair that misses by {_km(spec.offset_m)}",
        )
    # At the conflict time the two are `offset` apart, across their relative velocity: then that
    # instant is their closest approach. A positive offset puts the second to the right of it.
    at = [spec.center] * n
    if n == 2 and spec.offset_m != 0:
        du = Vec2(velocities[1].x - velocities[0].x, velocities[1].y - velocities[0].y)
        norm = math.hypot(du.x, du.y)
        half = spec.offset_m / 2.0
        right = Vec2(du.y / norm * half, -du.x / norm * half)
        c = spec.center
        at = [Vec2(c.x - right.x, c.y - right.y), Vec2(c.x + right.x, c.y + right.y)]
    starts = [Vec2(p.x - u.x * time, p.y - u.y * time) for p, u in zip(at, velocities, strict=True)]
    # as far past the conflict point as before it: the unresolved flights cross it halfway
    ends = [Vec2(p.x + u.x * time, p.y + u.y * time) for p, u in zip(at, velocities, strict=True)]
    planes = make_aircraft(spec, starts, headings, speeds, ends)
    return Generated(spec, planes, (), ("",) * n)


def _formation(spec: Encounter, i: int, j: int) -> Refusal:
    angle = f"angle {_deg(spec.angle_rad)}"
    apart = angle if j - i == 1 else f"{j - i} × {angle} between them"
    return Refusal(
        "E119",
        "angle",
        f"aircraft {i + 1} and {j + 1} of encounter {spec.name} fly the same heading ({apart}) "
        "at the same speed: they never converge, they coincide",
        "give an angle for which no two aircraft head the same way (k × angle a multiple of "
        "360 deg for no k below the count), or, for an overtake (angle 0 deg), a speed range "
        "such as speed 180 .. 220 m/s",
    )


def circle(spec: Circle) -> Generated:
    n, r = spec.count, spec.radius_m
    headings = [wrapped(spec.heading_rad + 2.0 * math.pi * k / n) for k in range(n)]
    c = spec.center
    units = [direction(h) for h in headings]
    starts = [Vec2(c.x - r * u.x, c.y - r * u.y) for u in units]
    ends = [Vec2(c.x + r * u.x, c.y + r * u.y) for u in units]
    planes = make_aircraft(spec, starts, headings, [spec.speed_mps] * n, ends)
    return Generated(spec, planes, (), ("",) * n)


def _km(metres: float) -> str:
    return f"{abs(metres) / 1000.0:.3g} km"


def _deg(radians: float) -> str:
    return f"{math.degrees(radians):g} deg"
