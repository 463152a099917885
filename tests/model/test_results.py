"""The run's results: compute per layer, eq. 29, and the result document's JSON shape."""

from __future__ import annotations

import json
import math

import pytest

from atcctl.model.records import LayerInfo, SolveStats
from atcctl.model.results import (
    AircraftMetrics,
    Compute,
    Intrusion,
    LayerCompute,
    ResultDocument,
    RunMetrics,
    SeparationLoss,
    add_reductions,
)


def solve(layer: str, role: str, seconds: float, iterations: int, **flags: bool) -> SolveStats:
    return SolveStats(
        t_ms=0,
        layer=layer,
        role=role,
        aircraft=("AC1",),
        status="converged",
        iterations=iterations,
        objective=1.0,
        violation=0.0,
        kkt=math.nan,
        build_time_s=0.0,
        solve_time_s=0.0,
        total_time_s=seconds,
        elastic=flags.get("elastic", False),
        backend="piqp",
        failed=flags.get("failed", False),
    )


LAYERS = (
    LayerInfo("rough", "global", 60_000, 4),
    LayerInfo("fine", "local", 10_000, 6),
    LayerInfo("idle", "local", 5_000, 2),
)


def test_compute_per_layer_from_solve_statistics() -> None:
    solves = [
        solve("rough", "global", 0.5, 3),
        solve("fine", "local", 0.1, 2),
        solve("rough", "global", 1.5, 5, elastic=True),
        solve("fine", "local", 0.3, 1, failed=True),
        solve("fine", "local", 0.2, 4, elastic=True, failed=True),
        solve("rough", "local", 9.0, 9),  # same layer name, another role: not "rough global"
    ]
    compute = Compute.of(LAYERS, solves)
    rough, fine, idle = compute.layers
    assert rough == LayerCompute("rough", "global", 60.0, 4, 2, 8, 2.0, 1.0, 1.5, 1, 0, 1.5 / 60)
    assert (fine.solves, fine.sqp_iterations) == (3, 7)
    assert fine.total_s == pytest.approx(0.6) and fine.mean_s == pytest.approx(0.2)
    assert fine.max_s == 0.3 and (fine.elastic, fine.failures) == (1, 2)
    assert fine.realtime_margin == pytest.approx(0.03)
    assert idle == LayerCompute("idle", "local", 5.0, 2, 0, 0, 0.0, 0.0, 0.0, 0, 0, 0.0)
    assert compute.total_s == pytest.approx(2.6)  # the layers' totals; the stray row is not one
    assert (compute.solves, compute.max_s) == (5, 1.5)
    assert Compute.of([], []) == Compute(0.0, ())


def metrics(total_s: float, interrupted: bool = False) -> RunMetrics:
    return RunMetrics(
        simulated_s=600.0,
        max_intrusion_m=12.5,
        intrusions=(Intrusion(("AC1", "F1"), 10.0, 20.0, 12.5),),
        min_separation_m=8000.0,
        los_events=(SeparationLoss(("AC1", "AC2"), 300.0, 310.0, 8000.0),),
        aircraft=(AircraftMetrics("AC1", 1e5, 20.0, None, 900.0),),
        compute=Compute(total_s, (LayerCompute.of(LAYERS[0], [solve("rough", "global", 1, 2)]),)),
        interrupted=interrupted,
    )


def doc(controller: str, total_s: float, interrupted: bool = False) -> ResultDocument:
    return ResultDocument(controller, None, None, metrics(total_s, interrupted))


def test_reductions_against_sl_ac() -> None:
    results = add_reductions([doc("blc", 0.25), doc("sl-ac", 1.0), doc("sl-rc", 2.0)])
    assert [r.reduction_vs_sl_ac for r in results] == [0.75, 0.0, -1.0]


def test_no_reduction_from_or_against_a_run_stopped_early() -> None:
    stopped = add_reductions([doc("blc", 0.1, interrupted=True), doc("sl-ac", 1.0)])
    assert stopped[0].reduction_vs_sl_ac is None
    assert stopped[1].reduction_vs_sl_ac == pytest.approx(0.0)
    base_stopped = add_reductions([doc("blc", 0.5), doc("sl-ac", 0.2, interrupted=True)])
    assert [r.reduction_vs_sl_ac for r in base_stopped] == [None, None]


def test_without_sl_ac_there_is_no_reduction() -> None:
    assert add_reductions([doc("blc", 0.5)])[0].reduction_vs_sl_ac is None


def test_the_result_document_keeps_the_json_shape() -> None:
    result = ResultDocument("sl-ac", "blc", "runs/x.mcap", metrics(1.0), 0.25)
    out = result.to_json()
    assert list(out) == [
        "controller",
        "derived",
        "derived_from",
        "log",
        "interrupted",
        "simulated_s",
        "max_intrusion_m",
        "intrusions",
        "min_separation_m",
        "los_events",
        "aircraft",
        "compute",
        "reduction_vs_sl_ac",
    ]
    assert out["derived"] is True and out["los_events"][0]["pair"] == ["AC1", "AC2"]
    assert out["intrusions"][0] == {
        "subject": ["AC1", "F1"],
        "start_s": 10.0,
        "end_s": 20.0,
        "max_m": 12.5,
    }
    assert ResultDocument.from_json(json.loads(json.dumps(out))) == result
