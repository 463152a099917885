"""What the pictures read from a run log, and nothing else: one small function per thing read.

A :class:`~atcctl.io.mcap_log.LoggedRun` keeps its scenario as a JSON document (``model``)
and its layers, plans, setpoints and solves as typed records; every figure module asks this one
for them, as the plain values it draws, so what is read is in one place. The plant's arrays
(``names``, ``plant_times_ms``, ``states``, ``inputs``) are read where they are drawn. What
the documents hold is described in docs/LOG.md.

numpy only: importing this does not import matplotlib.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.io.mcap_log import LoggedRun

FloatArray = NDArray[np.float64]
Point = tuple[float, float]


@dataclass(frozen=True)
class Area:
    """A forbidden area, m."""

    name: str
    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Ends:
    """Where an aircraft of the scenario starts and where it is going, m."""

    name: str
    start: Point
    destination: Point


@dataclass(frozen=True)
class SetpointUpdate:
    """One update of the setpoints: their circles' radius (m) and each aircraft's centres."""

    radius_m: float
    positions: dict[str, list[Point]]


@dataclass(frozen=True)
class AircraftPlans:
    """One aircraft's global plans in the order they were solved: the solve's instant, the
    planned states (N+1, 4) and the planned inputs (N, 2)."""

    times_ms: list[int]
    states: list[FloatArray]
    inputs: list[FloatArray]


@dataclass(frozen=True)
class GlobalPlans:
    """The global layer's plans of one log by aircraft, and the layer's period (that of its
    last solve; 0 when there is none)."""

    period_ms: int
    by_aircraft: dict[str, AircraftPlans]


@dataclass(frozen=True)
class Layer:
    name: str
    role: str
    period_ms: int


@dataclass(frozen=True)
class Solve:
    """One solve of a layer: when, its wall time (NaN if not logged) and whether it failed."""

    t_ms: int
    seconds: float
    failed: bool


def scenario_title(r: LoggedRun) -> str:
    """The scenario's title, else its file, else "unnamed scenario"."""
    settings = r.model.get("settings", {})
    return str(settings.get("title") or r.path or "unnamed scenario")


def separation_minimum_m(r: LoggedRun) -> float | None:
    """The scenario's separation minimum, m, if it has one."""
    minimum = r.model.get("settings", {}).get("separation_m")
    return None if minimum is None else float(minimum)


def forbidden_areas(runs: Sequence[LoggedRun]) -> list[Area]:
    """The forbidden areas of all the logs' scenarios, each once."""
    out: list[Area] = []
    for r in runs:
        for a in r.model.get("forbidden", []):
            area = Area(
                str(a["name"]),
                float(a["center"]["x"]),
                float(a["center"]["y"]),
                float(a["radius_m"]),
            )
            if area not in out:
                out.append(area)
    return out


def aircraft_ends(r: LoggedRun) -> list[Ends]:
    """The start and destination of each aircraft of the log's scenario."""
    return [
        Ends(
            str(a["name"]),
            (float(a["position"]["x"]), float(a["position"]["y"])),
            (float(a["destination"]["x"]), float(a["destination"]["y"])),
        )
        for a in r.model.get("aircraft", [])
    ]


def setpoint_updates(r: LoggedRun) -> list[SetpointUpdate]:
    """Every update of the setpoints, in order (none for a single-level log)."""
    return [
        SetpointUpdate(
            u.radius_m,
            {
                name: [(float(x), float(y)) for x, y in points]
                for name, points in zip(u.names, u.positions, strict=True)
            },
        )
        for u in r.setpoints
    ]


def global_plans(r: LoggedRun) -> GlobalPlans:
    """The plans of the log's global layer, gathered by aircraft (none for a single-level
    log)."""
    by_aircraft: dict[str, AircraftPlans] = {}
    period_ms = 0
    for plan in r.plans:
        if plan.role != "global":
            continue
        period_ms = plan.period_ms
        for name, states, inputs in zip(plan.names, plan.states, plan.inputs, strict=True):
            plans = by_aircraft.setdefault(name, AircraftPlans([], [], []))
            plans.times_ms.append(plan.t_ms)
            plans.states.append(states)
            plans.inputs.append(inputs)
    return GlobalPlans(period_ms, by_aircraft)


def layers(r: LoggedRun) -> list[Layer]:
    """The controller's layers, in the order the log lists them."""
    return [Layer(x.layer, x.role, x.period_ms) for x in r.layers]


def solves(r: LoggedRun, layer: Layer) -> list[Solve]:
    """The solves of ``layer``, in order."""
    return [
        Solve(s.t_ms, s.total_time_s, s.failed)
        for s in r.solves
        if (s.layer, s.role) == (layer.name, layer.role)
    ]
