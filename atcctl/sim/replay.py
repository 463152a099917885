"""The metrics of a run rebuilt from its log alone (``atcctl report``)."""

from __future__ import annotations

from typing import Any

from atcctl.io.mcap_log import LoggedRun
from atcctl.model.scenario import Scenario
from atcctl.sim.metrics import PlantPath, run_metrics


def metrics_from_log(logged: LoggedRun, scenario: Scenario) -> dict[str, Any]:
    path = PlantPath(logged.plant_times_ms, list(logged.names), logged.states, logged.inputs)
    arrivals: dict[str, int] = {
        e["data"]["aircraft"]: int(e["t_ms"]) for e in logged.events if e.get("kind") == "arrival"
    }
    arrival_ms = [arrivals.get(a.name) for a in scenario.aircraft]
    metrics = run_metrics(path, scenario, arrival_ms, logged.solves, logged.layers)
    metrics["interrupted"] = any(e.get("kind") == "interrupted" for e in logged.events) or (
        not logged.complete
    )
    return metrics
