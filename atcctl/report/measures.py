"""Measures of a logged run for the thesis's findings: how much a path curves and bows, how
closely the plant follows its setpoints, whether the two levels of a bi-level controller agree.
The results page (benchmarks/results.py) and the findings tests (tests/findings) use the same
ones, so the page's verdicts and the tests judge a run alike."""

from __future__ import annotations

import itertools
import math

import numpy as np

from atcctl.io.mcap_log import LoggedRun

DEG = math.pi / 180
ASKED = 0.01  # m/s²: a smaller planned acceleration is holding the speed


def turn_reversals(log: LoggedRun, threshold_deg_s: float = 0.02) -> int:
    """How often an aircraft's applied turn rate changes direction (|β| above a threshold)."""
    total = 0
    for j in range(len(log.names)):
        beta = log.inputs[:, j, 1] / DEG
        signs = np.sign(beta[np.abs(beta) > threshold_deg_s])
        total += int(np.count_nonzero(np.diff(signs)))
    return total


def turning_deg(log: LoggedRun) -> float:
    """∫|β| dt over the run, degrees: how much the path curves."""
    dt = np.diff(log.plant_times_ms) / 1000.0
    beta = np.abs(np.nan_to_num(log.inputs[:-1, :, 1])) / DEG
    return float(np.sum(beta * dt[:, None]))


def level_disagreement(log: LoggedRun, asked_mps2: float = ASKED) -> tuple[int, int]:
    """(global periods in which the local layer did not follow the speed change the global plan
    asked for, periods in which the global plan asked for one). The global plan asks when its
    first acceleration is more than ``asked_mps2``; the local layer follows when its mean applied
    acceleration over the period goes the same way by at least half as much."""
    globals_ = [p for p in log.plans if p.role == "global"]
    times = log.plant_times_ms
    asked = ignored = 0
    for a, b in itertools.pairwise(globals_):
        planned = a.inputs[:, 0, 0]
        inside = (times >= a.t_ms) & (times < b.t_ms)
        applied = np.nanmean(log.inputs[inside, :, 0], axis=0)
        for p, q in zip(planned, applied, strict=True):
            if abs(p) > asked_mps2:
                asked += 1
                ignored += int(q * np.sign(p) < abs(p) / 2)
    return ignored, asked


def setpoints_in_force(log: LoggedRun) -> dict[tuple[int, int], list[float]]:
    """Every setpoint position (m) by (aircraft index, time ms), as last updated: setpoints are
    published ahead of their time, and the latest update is the one the local layer flies to."""
    in_force: dict[tuple[int, int], list[float]] = {}
    for update in log.setpoints:
        for j, positions in enumerate(update.positions.tolist()):
            for k, t_ms in enumerate(update.times_ms):
                in_force[j, t_ms] = positions[k]
    return in_force


def setpoint_distances(log: LoggedRun) -> list[float]:
    """The plant's distance from each setpoint it reached, at that setpoint's time, m, in order
    of aircraft and time."""
    index = {int(t): k for k, t in enumerate(log.plant_times_ms)}
    return [
        math.dist(log.states[index[t], j, :2], xy)
        for (j, t), xy in sorted(setpoints_in_force(log).items())
        if t in index and not np.isnan(log.states[index[t], j, 0])
    ]


def farthest_from_setpoints(log: LoggedRun) -> float:
    """The plant's largest distance from a setpoint at that setpoint's time, over every
    aircraft and setpoint, m."""
    distances = setpoint_distances(log)
    if not distances:
        raise ValueError("no setpoint was reached")
    return max(distances)


def bow(log: LoggedRun, start_ms: int, end_ms: int) -> tuple[float, float]:
    """Aircraft 0 from start_ms to end_ms: (largest distance of its path from the straight line
    joining the path's ends, largest distance of the setpoints in force there from that line), m.
    Where the shortest path is straight, the first is the curve the thesis sees in Figs. 11 and 17;
    the second is the global plan's own."""
    inside = (log.plant_times_ms >= start_ms) & (log.plant_times_ms <= end_ms)
    path = log.states[inside, 0, :2]
    chord = path[-1] - path[0]
    normal = np.array([-chord[1], chord[0]]) / math.hypot(*chord)
    in_force = [
        xy for (j, t), xy in setpoints_in_force(log).items() if j == 0 and start_ms <= t <= end_ms
    ]
    if len(path) < 2 or not in_force:
        raise ValueError(f"no plant path or no setpoints in {start_ms}..{end_ms} ms")
    setpoints = np.array(in_force)
    return (
        float(np.max(np.abs((path - path[0]) @ normal))),
        float(np.max(np.abs((setpoints - path[0]) @ normal))),
    )


def y_at_x(log: LoggedRun, j: int, x_m: float) -> float | None:
    """Aircraft j's y where its path first crosses x = x_m (linear between samples), m."""
    xs, ys = log.states[:, j, 0], log.states[:, j, 1]
    ok = ~np.isnan(xs)
    xs, ys = xs[ok], ys[ok]
    for k in range(len(xs) - 1):
        if (xs[k] - x_m) * (xs[k + 1] - x_m) <= 0 and xs[k] != xs[k + 1]:
            f = (x_m - xs[k]) / (xs[k + 1] - xs[k])
            return float(ys[k] + f * (ys[k + 1] - ys[k]))
    return None
