"""The run's results: compute per layer, eq. 29, and the result document's JSON shape."""

from __future__ import annotations

import json
import math

import pytest

from atcctl.model.comparison import add_reductions, merge_repeats
from atcctl.model.records import LayerInfo, SolveStats
from atcctl.model.results import (
    AircraftMetrics,
    Compute,
    Intrusion,
    LayerCompute,
    ResultDocument,
    RunMetrics,
    SeparationLoss,
)


def solve(
    layer: str, role: str, seconds: float, iterations: int, cpu: float | None = None, **flags: bool
) -> SolveStats:
    """A solve of ``seconds`` wall time and ``cpu`` CPU time (default: half of it)."""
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
        build_cpu_s=0.0,
        solve_cpu_s=0.0,
        total_cpu_s=seconds / 2 if cpu is None else cpu,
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
    assert rough == LayerCompute(
        "rough", "global", 60.0, 4, 2, 8, 2.0, 1.0, 1.5, 1, 0, 1.5 / 60, 1.0, 0.5, 0.75, 0.75 / 60
    )
    assert (fine.solves, fine.sqp_iterations) == (3, 7)
    assert fine.total_s == pytest.approx(0.6) and fine.mean_s == pytest.approx(0.2)
    assert fine.max_s == 0.3 and (fine.elastic, fine.failures) == (1, 2)
    assert fine.realtime_margin == pytest.approx(0.03)
    assert fine.cpu_total_s == pytest.approx(0.3) and fine.cpu_max_s == 0.15
    assert idle == LayerCompute(
        "idle", "local", 5.0, 2, 0, 0, 0.0, 0.0, 0.0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0
    )
    assert compute.total_s == pytest.approx(2.6)  # the layers' totals; the stray row is not one
    assert compute.cpu_total_s == pytest.approx(1.3)
    assert (compute.solves, compute.max_s, compute.cpu_max_s) == (5, 1.5, 0.75)
    assert Compute.of([], []) == Compute(0.0, (), 0.0)


def test_the_real_time_ratio_is_the_longest_cpu_solve_over_the_period() -> None:
    solves = [
        solve("rough", "global", 9.0, 1, cpu=30.0),  # wall time plays no part
        solve("rough", "global", 1.0, 1, cpu=45.0),
        solve("fine", "local", 1.0, 1, cpu=2.5),
        solve("fine", "local", 1.0, 1, cpu=10.0),  # as long as the period: not in time
    ]
    compute = Compute.of(LAYERS[:2], solves)
    rough, fine = compute.layers
    assert rough.cpu_realtime_margin == 45.0 / 60.0 and rough.keeps_up is True
    assert fine.cpu_realtime_margin == 1.0 and fine.keeps_up is False
    assert compute.keeps_up is False
    assert Compute.of(LAYERS[:2], solves[:3]).keeps_up is True
    back = LayerCompute.from_json(json.loads(json.dumps(rough.to_json())))
    assert back == rough and rough.to_json()["cpu_realtime_margin"] == 0.75
    # medians over repeats, as each measured figure
    assert "cpu_realtime_margin" in LayerCompute.MEASURED
    # a document from before the ratio: taken from its longest CPU solve; unknown without one
    old = rough.to_json()
    del old["cpu_realtime_margin"]
    assert LayerCompute.from_json(old).cpu_realtime_margin == 0.75
    built = LayerCompute("fine", "local", 10.0, 6, 1, 1, 0.1, 0.1, 0.1, 0, 0, 0.01, 2.5, 2.5, 2.5)
    assert built.cpu_realtime_margin == 0.25  # built without it, as older code does
    del old["cpu_max_s"]
    unknown = LayerCompute.from_json(old)
    assert math.isnan(unknown.cpu_realtime_margin) and unknown.keeps_up is None
    assert Compute(1.0, (unknown, fine), 1.0).keeps_up is None


def test_compute_without_cpu_times_reads_as_unknown() -> None:
    """A log written before CPU time was measured: its solves and metrics have no cpu keys."""
    old = solve("rough", "global", 0.5, 3).to_json()
    for key in ("build_cpu_s", "solve_cpu_s", "total_cpu_s"):
        del old[key]
    stats = SolveStats.from_json(old)
    assert math.isnan(stats.total_cpu_s) and stats.total_time_s == 0.5
    compute = Compute.of(LAYERS[:1], [stats])
    assert math.isnan(compute.cpu_total_s) and compute.total_s == 0.5
    doc = metrics(1.0).compute.to_json()
    del doc["cpu_total_s"]
    for layer in doc["layers"]:
        for key in ("cpu_total_s", "cpu_mean_s", "cpu_max_s"):
            del layer[key]
    back = Compute.from_json(doc)
    assert math.isnan(back.cpu_total_s) and math.isnan(back.layers[0].cpu_max_s)
    assert back.total_s == 1.0


def metrics(total_s: float, interrupted: bool = False, cpu_s: float | None = None) -> RunMetrics:
    return RunMetrics(
        simulated_s=600.0,
        max_intrusion_m=12.5,
        intrusions=(Intrusion(("AC1", "F1"), 10.0, 20.0, 12.5),),
        min_separation_m=8000.0,
        los_events=(SeparationLoss(("AC1", "AC2"), 300.0, 310.0, 8000.0),),
        aircraft=(AircraftMetrics("AC1", 1e5, 20.0, None, 900.0),),
        compute=Compute(
            total_s,
            (LayerCompute.of(LAYERS[0], [solve("rough", "global", 1, 2)]),),
            total_s if cpu_s is None else cpu_s,
        ),
        interrupted=interrupted,
    )


def doc(
    controller: str, total_s: float, interrupted: bool = False, cpu_s: float | None = None
) -> ResultDocument:
    return ResultDocument(controller, None, None, metrics(total_s, interrupted, cpu_s))


def test_eq_29_is_taken_on_cpu_time_and_on_wall_time_beside_it() -> None:
    # a loaded machine: SL-AC's wall time doubled by other work, its CPU time not
    blc, _ = add_reductions([doc("blc", 0.5, cpu_s=0.25), doc("sl-ac", 2.0, cpu_s=1.0)])
    assert blc.reduction_vs_sl_ac == 0.75
    assert blc.reduction_vs_sl_ac_wall == 0.75
    blc, _ = add_reductions([doc("blc", 0.5, cpu_s=0.25), doc("sl-ac", 4.0, cpu_s=1.0)])
    assert blc.reduction_vs_sl_ac == 0.75 and blc.reduction_vs_sl_ac_wall == 0.875
    unknown, _ = add_reductions([doc("blc", 0.5, cpu_s=math.nan), doc("sl-ac", 1.0)])
    assert unknown.reduction_vs_sl_ac is None and unknown.reduction_vs_sl_ac_wall == 0.5


def test_repeats_give_medians_their_spread_and_eq_29_per_repeat() -> None:
    blc = merge_repeats([doc("blc", t, cpu_s=t / 2) for t in (0.3, 0.1, 0.2)])
    sl_ac = merge_repeats([doc("sl-ac", t, cpu_s=t / 2) for t in (1.0, 0.8, 1.2)])
    assert blc.repeats == 3 and blc.repeats_identical
    assert blc.compute.total_s == pytest.approx(0.2)
    assert blc.compute.cpu_total_s == pytest.approx(0.1)
    assert blc.spread(lambda c: c.total_s) == (0.1, 0.3)
    assert blc.metrics.compute.total_s == 0.3  # the first repeat's, as in its log
    blc, sl_ac = add_reductions([blc, sl_ac])
    assert blc.reduction_vs_sl_ac == pytest.approx(0.8)  # of the medians
    assert blc.reduction_runs == pytest.approx((0.7, 0.875, 5 / 6))
    out = blc.to_json()
    assert out["repeats"] == 3 and out["repeats_identical"] is True
    assert [c["total_s"] for c in out["compute_runs"]] == [0.3, 0.1, 0.2]
    assert out["compute_median"]["total_s"] == pytest.approx(0.2)
    assert out["compute"]["total_s"] == 0.3
    back = ResultDocument.from_json(json.loads(json.dumps(out)))
    assert back.compute_runs == blc.compute_runs and back.reduction_runs == blc.reduction_runs
    # one repeat is as before: no repeat keys
    assert "repeats" not in merge_repeats([doc("blc", 0.3)]).to_json()


def test_repeats_that_flew_differently_are_told() -> None:
    other = doc("blc", 0.2)
    other = ResultDocument(
        "blc", None, None, RunMetrics(**{**vars(other.metrics), "max_intrusion_m": 13.0})
    )
    assert not merge_repeats([doc("blc", 0.1), other]).repeats_identical


def test_a_repeat_stopped_early_is_left_out_of_the_medians() -> None:
    merged = merge_repeats([doc("blc", 0.1), doc("blc", 0.3), doc("blc", 0.05, interrupted=True)])
    assert merged.repeats == 2 and not merged.interrupted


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
        "conflicts",
        "max_intrusion_m",
        "intrusions",
        "min_separation_m",
        "los_events",
        "aircraft",
        "compute",
        "reduction_vs_sl_ac",
        "reduction_vs_sl_ac_wall",
    ]
    assert out["derived"] is True and out["los_events"][0]["pair"] == ["AC1", "AC2"]
    assert out["intrusions"][0] == {
        "subject": ["AC1", "F1"],
        "start_s": 10.0,
        "end_s": 20.0,
        "max_m": 12.5,
    }
    assert ResultDocument.from_json(json.loads(json.dumps(out))) == result
