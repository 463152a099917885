"""A run's results as data: the ``--json`` document, and eq. 29's reduction against SL-AC."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def result_document(
    metrics: Mapping[str, Any], controller: str, derived_from: str | None, log: str | None
) -> dict[str, Any]:
    """One entry of ``results`` in the JSON output (see the README)."""
    return {
        "controller": controller,
        "derived": derived_from is not None,
        "derived_from": derived_from,
        "log": log,
        "interrupted": bool(metrics.get("interrupted", False)),
        "simulated_s": metrics["simulated_s"],
        "max_intrusion_m": metrics["max_intrusion_m"],
        "intrusions": metrics["intrusions"],
        "min_separation_m": metrics["min_separation_m"],
        "los_events": metrics["los_events"],
        "aircraft": metrics["aircraft"],
        "compute": metrics["compute"],
        "reduction_vs_sl_ac": None,
    }


def reduction(t_sl_ac: float, t_x: float) -> float | None:
    """Eq. 29: (T_SL-AC − T_X) / T_SL-AC."""
    return (t_sl_ac - t_x) / t_sl_ac if t_sl_ac > 0 else None


def add_reductions(results: list[dict[str, Any]]) -> None:
    """Eq. 29 for every controller, when SL-AC ran to the end (a run stopped early spent less
    than a whole run, so it gives no reduction, nor is one taken against it)."""
    base = next((r for r in results if r["controller"] == "sl-ac"), None)
    if base is None:
        return
    for r in results:
        stopped = r["interrupted"] or base["interrupted"]
        r["reduction_vs_sl_ac"] = (
            None if stopped else reduction(base["compute"]["total_s"], r["compute"]["total_s"])
        )
