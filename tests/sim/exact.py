"""An independent recomputation of the metrics by brute force, for the tests to hold the metrics
to: dense sampling (20,000 substeps per plant step where it matters), then zooming in by dense
sampling again around each minimum and each crossing, with no Newton and no derivatives.

A curve is a function of absolute time (M,) → positions (M, 2): a closed form (straight line,
circle) for hand-made paths, or the plant's own exact arcs between its samples (:func:`flown`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.model import dynamics
from atcctl.model.scenario import Scenario
from atcctl.sim.metrics import PlantPath

Array = NDArray[np.float64]
Curve = Callable[[Array], Array]

COARSE = 200  # substeps per plant step to screen the steps that matter
FINE = 2_000  # substeps per plant step that can hold a minimum or a crossing
ZOOM = 101  # points per zoom, each zoom narrows the window 50-fold
ZOOMS = 8


def flown(path: PlantPath, j: int) -> Curve:
    """Aircraft j's plant path: on each step the exact arc from its sample under the held
    inputs (the plant's own model, evaluated here at any instant)."""
    times_s = path.times_ms / 1000.0

    def at(t: Array) -> Array:
        k = np.clip(np.searchsorted(times_s, t, side="right") - 1, 0, times_s.size - 1)
        return dynamics.position_at(path.states[k, j], path.inputs[k, j], t - times_s[k])

    return at


def straight_line(x0: float, y0: float, heading: float, speed: float) -> Curve:
    def at(t: Array) -> Array:
        return np.stack([x0 + speed * t * np.sin(heading), y0 + speed * t * np.cos(heading)], -1)

    return at


def circle(x0: float, y0: float, heading: float, speed: float, turn: float) -> Curve:
    """Constant speed and turn rate from (x0, y0) at t = 0: ẋ = v sin φ, ẏ = v cos φ, φ̇ = β."""
    rho = speed / turn

    def at(t: Array) -> Array:
        phi = heading + turn * t
        return np.stack(
            [
                x0 + rho * (np.cos(heading) - np.cos(phi)),
                y0 + rho * (np.sin(phi) - np.sin(heading)),
            ],
            -1,
        )

    return at


def difference(a: Curve, b: Curve) -> Curve:
    """a − b."""

    def at(t: Array) -> Array:
        return a(t) - b(t)

    return at


def from_point(a: Curve, point: Array) -> Curve:
    """a − point."""

    def at(t: Array) -> Array:
        return a(t) - point

    return at


def _distance(r: Curve, t: Array) -> Array:
    p = r(t)
    return np.asarray(np.hypot(p[..., 0], p[..., 1]))


def _zoom_minimum(r: Curve, lo: float, hi: float) -> tuple[float, float]:
    for _ in range(ZOOMS):
        t = np.linspace(lo, hi, ZOOM)
        m = int(np.argmin(_distance(r, t)))
        lo, hi = float(t[max(m - 1, 0)]), float(t[min(m + 1, ZOOM - 1)])
    t = np.linspace(lo, hi, ZOOM)
    d = _distance(r, t)
    m = int(np.argmin(d))
    return float(t[m]), float(d[m])


def _zoom_crossing(r: Curve, lo: float, hi: float, radius: float) -> float:
    """The instant in [lo, hi] where ‖r‖ crosses ``radius`` (lo and hi on either side)."""
    inside_lo = bool(_distance(r, np.array([lo]))[0] < radius)
    for _ in range(ZOOMS):
        t = np.linspace(lo, hi, ZOOM)
        flip = int(np.argmax((_distance(r, t) < radius) != inside_lo))
        lo, hi = float(t[flip - 1]), float(t[flip])
    return 0.5 * (lo + hi)


def separation(
    r: Curve, samples_s: Array, radius: float, speed: float
) -> tuple[float, list[tuple[float, float, float]]]:
    """The smallest ‖r‖ over [samples_s[0], samples_s[-1]] and every maximal interval (start,
    end, smallest) with ‖r‖ < radius. ``r`` is smooth between consecutive samples, and ``speed``
    bounds ‖ṙ‖ (so that a step whose coarse points are far enough away needs no closer look)."""
    t0, t1 = samples_s[:-1], samples_s[1:]
    coarse = t0[:, None] + (t1 - t0)[:, None] * np.linspace(0.0, 1.0, COARSE + 1)[None, :]
    d = _distance(r, coarse)
    bound = d.min(axis=1) - speed * (t1 - t0) / (2 * COARSE)
    smallest = float(d.min())
    times: list[Array] = []
    distances: list[Array] = []
    for k in range(t0.size):
        if bound[k] >= max(radius, smallest):
            times.append(coarse[k, :-1])
            distances.append(d[k, :-1])
            continue
        fine = np.linspace(t0[k], t1[k], FINE + 1)
        fd = _distance(r, fine)
        m = int(np.argmin(fd))
        tm, dm = _zoom_minimum(r, float(fine[max(m - 1, 0)]), float(fine[min(m + 1, FINE)]))
        smallest = min(smallest, dm)
        at = int(np.searchsorted(fine[:-1], tm))
        times.append(np.insert(fine[:-1], at, tm))
        distances.append(np.insert(fd[:-1], at, dm))
    t = np.concatenate([*times, samples_s[-1:]])
    dist = np.concatenate([*distances, _distance(r, samples_s[-1:])])
    inside = dist < radius
    out: list[tuple[float, float, float]] = []
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True):
        start = float(t[a]) if a == 0 else _zoom_crossing(r, float(t[a - 1]), float(t[a]), radius)
        end = float(t[b]) if b == t.size - 1 else _zoom_crossing(r, t[b], t[b + 1], radius)
        out.append((start, end, float(dist[a : b + 1].min())))
    return smallest, out


def first_within(r: Curve, t0: float, t1: float, radius: float) -> float:
    """The first instant in [t0, t1] at which ‖r‖ ≤ radius (inside at t1)."""
    fine = np.linspace(t0, t1, FINE + 1)
    first = int(np.argmax(_distance(r, fine) <= radius))
    if first == 0:
        return t0
    return _zoom_crossing(r, float(fine[first - 1]), float(fine[first]), radius)


Interval = tuple[tuple[str, str], float, float, float]  # subject, start, end, extreme


@dataclass(frozen=True)
class Reference:
    """The metrics of a plant path recomputed: the smallest separation, the losses of separation
    (their smallest distance) and the intrusions (their depth), each sorted by (start, subject),
    and the arrival times."""

    smallest: float | None
    losses: list[Interval]
    intrusions: list[Interval]
    arrivals: list[float | None]


def metrics(
    path: PlantPath, scenario: Scenario, arrival_ms: Sequence[int | None], boundary: float
) -> Reference:
    """Every figure the metrics compute on the continuous path, recomputed on ``path``; an
    interval counts when it passes the boundary by more than ``boundary``."""
    names, present = path.names, path.present
    separation_m = scenario.settings.separation_m
    times_s = path.times_ms / 1000.0
    step_s = float(np.max(np.diff(times_s), initial=0.0))
    # a bound on every aircraft's speed over a step (v̇ = α)
    top = float(np.nanmax(path.states[..., 2]) + np.nanmax(np.abs(path.inputs[..., 0])) * step_s)
    curves = [flown(path, j) for j in range(len(names))]
    smallest: float | None = None
    losses: list[Interval] = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            both = times_s[present[:, i] & present[:, j]]
            if both.size == 0:
                continue
            r = difference(curves[i], curves[j])
            nearest, found = separation(r, both, separation_m, 2 * top)
            smallest = nearest if smallest is None else min(smallest, nearest)
            losses += [((names[i], names[j]), *x) for x in found if x[2] < separation_m - boundary]
    intrusions: list[Interval] = []
    for j, curve in enumerate(curves):
        for area in scenario.forbidden:
            centre = np.array([area.center.x, area.center.y])
            r = from_point(curve, centre)
            _, found = separation(r, times_s[present[:, j]], area.radius_m, top)
            for start, end, d in found:
                if area.radius_m - d > boundary:
                    intrusions.append(((names[j], area.name), start, end, area.radius_m - d))
    arrivals: list[float | None] = []
    for j, (aircraft, arrived) in enumerate(zip(scenario.aircraft, arrival_ms, strict=True)):
        if arrived is None:
            arrivals.append(None)
            continue
        k = int(np.searchsorted(path.times_ms, arrived))
        destination = np.array([aircraft.destination.x, aircraft.destination.y])
        r = from_point(curves[j], destination)
        radius = scenario.settings.arrival_m
        arrivals.append(first_within(r, times_s[max(k - 1, 0)], times_s[k], radius))
    return Reference(
        smallest,
        sorted(losses, key=lambda x: (x[1], x[0])),
        sorted(intrusions, key=lambda x: (x[1], x[0])),
        arrivals,
    )
