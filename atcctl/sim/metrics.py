"""The metrics of a run (docs/control.md, "Metrics"), from the plant path alone.

The plant path is the sequence of plant samples: times (T,), states (T, n, 4) and the inputs held
from each sample to the next (T, n, 2), NaN where an aircraft is absent (it has arrived). Between
samples the path is the exact arc of the held inputs, so intrusion and closest approach are
computed on the continuous path, not only at the samples.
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

Array = NDArray[np.float64]
SUBSAMPLES = 32  # points per plant step on the exact arc (≤ 0.01 m error at 1 km steps)


@dataclass(frozen=True)
class PlantPath:
    times_ms: NDArray[np.int64]  # (T,)
    names: list[str]
    states: Array  # (T, n, 4), NaN where absent
    inputs: Array  # (T, n, 2), held from sample k to k + 1

    @property
    def present(self) -> NDArray[np.bool_]:
        return np.asarray(~np.isnan(self.states[..., 0]))


def _arcs(path: PlantPath, k: NDArray[np.int64], j: NDArray[np.int64]) -> Array:
    """Positions (len(k), SUBSAMPLES + 1, 2) on the exact arc of aircraft j from sample k."""
    dt = (path.times_ms[k + 1] - path.times_ms[k]) / 1000.0
    fractions = np.linspace(0.0, 1.0, SUBSAMPLES + 1)
    t = dt[:, None] * fractions[None, :]
    s = path.states[k, j][:, None, :]
    u = path.inputs[k, j][:, None, :]
    return dynamics.position_at(s, u, t)


def _steps(path: PlantPath, j: int) -> NDArray[np.int64]:
    """Sample indices k where aircraft j flies from k to k + 1."""
    p = path.present[:, j]
    return np.flatnonzero(p[:-1] & p[1:]).astype(np.int64)


def _runs(
    times: Array, values: Array, threshold: float, below: bool
) -> list[tuple[float, float, int, int]]:
    """Maximal runs where values < threshold (below) or > threshold, with crossing times by
    linear interpolation: (start, end, first index, last index)."""
    flag = values < threshold if below else values > threshold
    if not flag.any():
        return []
    edges = np.diff(np.concatenate([[0], flag.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1

    def cross(i0: int, i1: int) -> float:
        v0, v1 = values[i0], values[i1]
        if v1 == v0:
            return float(times[i0])
        f = (threshold - v0) / (v1 - v0)
        return float(times[i0] + f * (times[i1] - times[i0]))

    out = []
    for a_, b_ in zip(starts, ends, strict=True):
        a, b = int(a_), int(b_)
        start = cross(a - 1, a) if a > 0 else float(times[a])
        end = cross(b, b + 1) if b + 1 < len(values) else float(times[b])
        out.append((start, end, a, b))
    return out


def _dense(path: PlantPath, j: int) -> tuple[Array, Array]:
    """Times (M,) and positions (M, 2) of aircraft j along its continuous path."""
    k = _steps(path, j)
    if k.size == 0:
        present = np.flatnonzero(path.present[:, j])
        return path.times_ms[present] / 1000.0, path.states[present, j, :2]
    pts = _arcs(path, k, np.full(k.size, j))[:, :-1]  # each arc without its end point
    t0 = path.times_ms[k] / 1000.0
    dt = (path.times_ms[k + 1] - path.times_ms[k]) / 1000.0
    times = t0[:, None] + dt[:, None] * np.linspace(0.0, 1.0, SUBSAMPLES + 1)[None, :-1]
    last = k[-1] + 1
    times = np.concatenate([times.ravel(), [path.times_ms[last] / 1000.0]])
    pts = np.concatenate([pts.reshape(-1, 2), path.states[last, j, None, :2]])
    return times, pts


Dense = Sequence[tuple[Array, Array]]  # _dense of every aircraft, in order


def _all_dense(path: PlantPath) -> Dense:
    return [_dense(path, j) for j in range(len(path.names))]


def intrusions(path: PlantPath, scenario: Scenario, dense: Dense | None = None) -> list[Intrusion]:
    """Every interval an aircraft spends inside a forbidden area, with its deepest intrusion.
    ``dense``: the aircraft's continuous paths, if already computed (:func:`_all_dense`)."""
    if dense is None:
        dense = _all_dense(path)
    out: list[Intrusion] = []
    for j, name in enumerate(path.names):
        times, pts = dense[j]
        if times.size == 0:
            continue
        for area in scenario.forbidden:
            depth = area.radius_m - np.hypot(pts[:, 0] - area.center.x, pts[:, 1] - area.center.y)
            for start, end, a, b in _runs(times, depth, 0.0, below=False):
                out.append(Intrusion((name, area.name), start, end, float(depth[a : b + 1].max())))
    return sorted(out, key=lambda i: (i.start_s, i.subject))


def separation_losses(
    path: PlantPath, minimum_m: float, dense: Dense | None = None
) -> tuple[float | None, list[SeparationLoss]]:
    """The smallest distance over every pair on the continuous paths (None for one aircraft) and
    every interval in which a pair is closer than the minimum. ``dense`` as for intrusions."""
    n = len(path.names)
    if n < 2:
        return None, []
    if dense is None:
        dense = _all_dense(path)
    smallest = np.inf
    losses: list[SeparationLoss] = []
    for i in range(n):
        for j in range(i + 1, n):
            ti, pi = dense[i]
            tj, pj = dense[j]
            # The common times are the same grid (same plant steps) while both are present.
            common, ia, ja = np.intersect1d(ti, tj, return_indices=True)
            if common.size == 0:
                continue
            d = np.linalg.norm(pi[ia] - pj[ja], axis=1)
            smallest = min(smallest, float(d.min()))
            for start, end, a, b in _runs(common, d, minimum_m, below=True):
                losses.append(
                    SeparationLoss(
                        (path.names[i], path.names[j]), start, end, float(d[a : b + 1].min())
                    )
                )
    return (float(smallest) if np.isfinite(smallest) else None), sorted(
        losses, key=lambda x: (x.start_s, x.subject)
    )


def aircraft_metrics(
    path: PlantPath, scenario: Scenario, arrival_ms: Sequence[int | None]
) -> list[AircraftMetrics]:
    out = []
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
        out.append(
            AircraftMetrics(
                a.name, length, final, None if arrived is None else arrived / 1000.0, fuel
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
    dense = _all_dense(path)  # the expensive part, shared
    inside = intrusions(path, scenario, dense)
    smallest, losses = separation_losses(path, scenario.settings.separation_m, dense)
    return RunMetrics(
        simulated_s=float(path.times_ms[-1] / 1000.0) if path.times_ms.size else 0.0,
        max_intrusion_m=max((i.extreme_m for i in inside), default=0.0),
        intrusions=tuple(inside),
        min_separation_m=smallest,
        los_events=tuple(losses),
        aircraft=tuple(aircraft_metrics(path, scenario, arrival_ms)),
        compute=Compute.of(layers, solves),
        interrupted=interrupted,
    )
