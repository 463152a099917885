"""The metrics of a run rebuilt from its log alone (``atcctl report``)."""

from __future__ import annotations

from atcctl.io.mcap_log import LoggedRun
from atcctl.model.records import EventKind
from atcctl.model.results import RunMetrics
from atcctl.model.scenario import Scenario
from atcctl.sim.metrics import PlantPath, run_metrics


def metrics_from_log(logged: LoggedRun, scenario: Scenario) -> RunMetrics:
    path = PlantPath(logged.plant_times_ms, list(logged.names), logged.states, logged.inputs)
    arrivals: dict[str, int] = {
        e.data["aircraft"]: e.t_ms for e in logged.events if e.kind == EventKind.ARRIVAL
    }
    arrival_ms = [arrivals.get(a.name) for a in scenario.aircraft]
    interrupted = any(e.kind == EventKind.INTERRUPTED for e in logged.events) or (
        not logged.complete
    )
    return run_metrics(path, scenario, arrival_ms, logged.solves, logged.layers, interrupted)
