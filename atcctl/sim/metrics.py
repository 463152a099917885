"""The metrics of a run (docs/control.md, "Metrics"), from the plant path alone.

The plant path is the sequence of plant samples: times (T,), states (T, n, 4) and the inputs held
from each sample to the next (T, n, 2), NaN where an aircraft is absent (it has arrived). Between
samples the path is the exact arc of the held inputs, so intrusion, closest approach and arrival
are computed on the continuous path, refined on the arcs (atcctl/sim/arcs.py), not only at the
samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.model import dynamics
from atcctl.model.fuel import fuel_burned_kg
from atcctl.model.records import LayerInfo, SolveStats
from atcctl.model.results import AircraftMetrics, Compute, Intrusion, RunMetrics, SeparationLoss
from atcctl.model.scenario import Scenario
from atcctl.sim import arcs
from atcctl.sim.arcs import Track

Array = NDArray[np.float64]
# An interval counts (an intrusion, a loss of separation) when it passes the boundary by more
# than this: the figures are exact to a millimetre, and the SQP holds a constraint to 1e-6 km,
# so a plan that keeps δ exactly may graze it by nanometres between samples.
BOUNDARY_M = 1e-3


@dataclass(frozen=True)
class PlantPath:
    times_ms: NDArray[np.int64]  # (T,)
    names: list[str]
    states: Array  # (T, n, 4), NaN where absent
    inputs: Array  # (T, n, 2), held from sample k to k + 1

    @property
    def present(self) -> NDArray[np.bool_]:
        return np.asarray(~np.isnan(self.states[..., 0]))


def _steps(path: PlantPath, j: int) -> NDArray[np.int64]:
    """Sample indices k where aircraft j flies from k to k + 1."""
    p = path.present[:, j]
    return np.flatnonzero(p[:-1] & p[1:]).astype(np.int64)


def tracks(path: PlantPath) -> list[Track]:
    """Every aircraft's plant steps on their exact arcs, in order (the grid the metrics share)."""
    return [
        Track.of(path.times_ms, path.states[:, j], path.inputs[:, j])
        for j in range(len(path.names))
    ]


def intrusions(
    path: PlantPath, scenario: Scenario, flown: Sequence[Track] | None = None
) -> list[Intrusion]:
    """Every interval an aircraft spends inside a forbidden area, with its deepest intrusion, on
    the exact arcs (deeper than BOUNDARY_M). ``flown``: the aircraft's tracks, if already
    computed (:func:`tracks`)."""
    if flown is None:
        flown = tracks(path)
    out: list[Intrusion] = []
    for name, track in zip(path.names, flown, strict=True):
        for area in scenario.forbidden:
            centre = np.array([area.center.x, area.center.y])
            radius = area.radius_m
            for start, end, nearest in arcs.intervals(arcs.to_point(track, centre), radius):
                if nearest < radius - BOUNDARY_M:
                    out.append(Intrusion((name, area.name), start, end, radius - nearest))
    return sorted(out, key=lambda i: (i.start_s, i.subject))


def separation_losses(
    path: PlantPath, minimum_m: float, flown: Sequence[Track] | None = None
) -> tuple[float | None, list[SeparationLoss]]:
    """The smallest distance over every pair on the exact arcs (None for one aircraft) and every
    interval in which a pair is closer than the minimum (by more than BOUNDARY_M at its
    closest). ``flown`` as for intrusions."""
    n = len(path.names)
    if n < 2:
        return None, []
    if flown is None:
        flown = tracks(path)
    smallest: float | None = None
    losses: list[SeparationLoss] = []
    for i in range(n):
        for j in range(i + 1, n):
            rel = arcs.pair(flown[i], flown[j])
            nearest = arcs.smallest(rel)
            if nearest is None:
                continue
            smallest = nearest if smallest is None else min(smallest, nearest)
            subject = (path.names[i], path.names[j])
            for start, end, closest in arcs.intervals(rel, minimum_m):
                if closest < minimum_m - BOUNDARY_M:
                    losses.append(SeparationLoss(subject, start, end, closest))
    return smallest, sorted(losses, key=lambda x: (x.start_s, x.subject))


def arrival_s(path: PlantPath, j: int, destination: Array, radius_m: float, t_ms: int) -> float:
    """The instant aircraft j came within ``radius_m`` of its destination: the first crossing on
    the arc into its arrival sample ``t_ms`` (the first sample within the radius, at which the
    plant stops flying it), or that sample's time if the arc does not come closer before it."""
    k = int(np.searchsorted(path.times_ms, t_ms))
    present = path.present[:, j]
    if k == 0 or k >= path.times_ms.size or path.times_ms[k] != t_ms:
        return t_ms / 1000.0
    if not (present[k - 1] and present[k]):
        return t_ms / 1000.0
    span = slice(k - 1, k + 1)
    track = Track.of(path.times_ms[span], path.states[span, j], path.inputs[span, j])
    rel = arcs.to_point(track, destination)
    within = arcs.inside(rel, radius_m)
    if within.rows.size == 0 or rel.dt_s[within.rows[0]] == 0:
        return t_ms / 1000.0
    return float(rel.start_s[within.rows[0]] + within.entry[0])


def _starts_and_ends(scenario: Scenario) -> tuple[Array, Array, Array]:
    """Every aircraft's start and destination (n, 2), m, and initial speed (n,), m/s."""
    start = np.array([[a.position.x, a.position.y] for a in scenario.aircraft])
    end = np.array([[a.destination.x, a.destination.y] for a in scenario.aircraft])
    speed = np.array([a.speed_mps for a in scenario.aircraft])
    return start, end, speed


def direct_flights(scenario: Scenario) -> tuple[Array, Array]:
    """Each aircraft's direct flight (m, s): the straight line from its start to its arrival
    circle, flown at its initial speed. What the extra path and the delay are against, and the
    flights that decide the conflicts."""
    start, end, speed = _starts_and_ends(scenario)
    length = np.maximum(np.linalg.norm(end - start, axis=1) - scenario.settings.arrival_m, 0.0)
    return length, length / speed


def conflicts(scenario: Scenario) -> tuple[tuple[str, str], ...]:
    """The pairs that would lose separation if nobody acted: on their direct flights (each
    until it reaches its arrival circle, within the scenario's duration), closer than δ at
    their closest approach."""
    n = len(scenario.aircraft)
    if n < 2:
        return ()
    _, flight_s = direct_flights(scenario)
    start, end, speed = _starts_and_ends(scenario)
    toward = end - start
    velocity = speed[:, None] * toward / np.maximum(np.linalg.norm(toward, axis=1), 1e-9)[:, None]
    i, j = np.triu_indices(n, 1)
    together = np.minimum(
        np.minimum(flight_s[i], flight_s[j]), scenario.settings.duration_cap_ms / 1000.0
    )
    closest = dynamics.straight_closest_m(start[i] - start[j], velocity[i] - velocity[j], together)
    names = [a.name for a in scenario.aircraft]
    hit = np.flatnonzero(closest < scenario.settings.separation_m - BOUNDARY_M)
    return tuple((names[i[p]], names[j[p]]) for p in hit)


def aircraft_metrics(
    path: PlantPath, scenario: Scenario, arrival_ms: Sequence[int | None]
) -> list[AircraftMetrics]:
    out = []
    direct_m, direct_s = direct_flights(scenario)
    for j, a in enumerate(scenario.aircraft):
        k = _steps(path, j)
        dt = (path.times_ms[k + 1] - path.times_ms[k]) / 1000.0
        v = path.states[k, j, 2]
        alpha = path.inputs[k, j, 0]
        length = float(np.sum(v * dt + 0.5 * alpha * dt**2))
        present = np.flatnonzero(path.present[:, j])
        last = path.states[present[-1], j] if present.size else np.full(4, np.nan)
        final = float(np.hypot(last[0] - a.destination.x, last[1] - a.destination.y))
        fuel = 0.0
        if present.size > 1:
            times = path.times_ms[present] / 1000.0
            accel = path.inputs[present, j, 0]
            fuel = float(fuel_burned_kg(times, path.states[present, j, 2], accel))
        arrived = arrival_ms[j]
        arrival = None
        to_arrival = None
        if arrived is not None:
            destination = np.array([a.destination.x, a.destination.y])
            arrival = arrival_s(path, j, destination, scenario.settings.arrival_m, arrived)
            # the path up to the arrival instant, without what the last plant step flew on
            # inside the arrival circle (up to v·step: 1 km at 200 m/s and 5 s)
            t0 = path.times_ms[k] / 1000.0
            tau = np.clip(arrival - t0, 0.0, dt)
            to_arrival = float(np.sum(v * tau + 0.5 * alpha * tau**2))
        out.append(
            AircraftMetrics(
                a.name,
                length,
                final,
                arrival,
                fuel,
                float(direct_m[j]),
                float(direct_s[j]),
                to_arrival,
            )
        )
    return out


def run_metrics(
    path: PlantPath,
    scenario: Scenario,
    arrival_ms: Sequence[int | None],
    solves: Sequence[SolveStats],
    layers: Sequence[LayerInfo],
    interrupted: bool,
) -> RunMetrics:
    """Everything `run` reports."""
    flown = tracks(path)  # the grids on every aircraft's arcs, shared
    inside = intrusions(path, scenario, flown)
    smallest, losses = separation_losses(path, scenario.settings.separation_m, flown)
    return RunMetrics(
        simulated_s=float(path.times_ms[-1] / 1000.0) if path.times_ms.size else 0.0,
        max_intrusion_m=max((i.extreme_m for i in inside), default=0.0),
        intrusions=tuple(inside),
        min_separation_m=smallest,
        los_events=tuple(losses),
        aircraft=tuple(aircraft_metrics(path, scenario, arrival_ms)),
        compute=Compute.of(layers, solves),
        interrupted=interrupted,
        conflicts=conflicts(scenario),
    )
