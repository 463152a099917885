"""The log's records and the results read back what they wrote; a wrong document names its
field."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from atcctl.model.records import Event, LayerInfo, Plan, RecordError, SetpointUpdate, SolveStats
from atcctl.model.results import RunMetrics, SeparationLoss
from tests.model.test_results import LAYERS, metrics, solve


@pytest.mark.parametrize(
    "record",
    [
        LAYERS[1],
        metrics(2.0, interrupted=True),
        Event(5000, "arrival", {"aircraft": "AC1"}),
        solve("fine", "local", 0.25, 3, elastic=True),
        Plan(
            0, "rough", "global", 30_000, ("A", "B"), np.full((2, 3, 4), np.nan), np.ones((2, 2, 2))
        ),
        SetpointUpdate(
            30_000, ("A",), (60_000, 90_000), np.array([[[1.0, 2.0], [np.nan, 4.0]]]), 2e3
        ),
    ],
)
def test_each_record_reads_back_what_it_wrote(record: Any) -> None:
    back = type(record).from_json(json.loads(json.dumps(record.to_json())))
    if isinstance(record, SolveStats):  # NaN is not equal to itself
        assert math.isnan(back.kkt)
        assert back.to_json() | {"kkt": 0} == record.to_json() | {"kkt": 0}
    else:
        assert back == record


@pytest.mark.parametrize(
    ("cls", "document", "message"),
    [
        (LayerInfo, [1, 2], "a layer of /atcctl/run: expected an object, found list"),
        (LayerInfo, {"layer": "a", "role": "global", "period_ms": 1}, "no field 'horizon'"),
        (
            LayerInfo,
            {"layer": "a", "role": "global", "period_ms": "10", "horizon": 2},
            "field 'period_ms' should be an integer, found '10'",
        ),
        (Event, {"t_ms": 0, "kind": "arrival", "data": []}, "field 'data' should be an object"),
        (RunMetrics, {"simulated_s": True}, "field 'simulated_s' should be a number, found True"),
        (
            Plan,
            {
                "t_ms": 0,
                "layer": "r",
                "role": "global",
                "period_ms": 1,
                "names": ["A"],
                "states": [[[0, 0, 0]]],
                "inputs": [],
            },
            r"field 'states' should be numbers of shape \(1, \*, 4\)",
        ),
        (
            Plan,
            {
                "t_ms": 5000,
                "effective_ms": 4000,
                "layer": "r",
                "role": "local",
                "period_ms": 1,
                "names": ["A"],
                "states": [[[0, 0, 0, 0]]],
                "inputs": [[]],
            },
            r"field 'effective_ms' \(4000\) is before 't_ms' \(5000\)",
        ),
        (
            Plan,
            {
                "t_ms": 5000,
                "effective_ms": "soon",
                "layer": "r",
                "role": "local",
                "period_ms": 1,
                "names": ["A"],
                "states": [[[0, 0, 0, 0]]],
                "inputs": [[]],
            },
            "field 'effective_ms' should be an integer, found 'soon'",
        ),
        (
            SeparationLoss,
            {"pair": ["A"], "start_s": 0, "end_s": 1, "min_m": 2},
            "field 'pair' should hold two names",
        ),
    ],
)
def test_a_wrong_document_names_its_field(cls: Any, document: Any, message: str) -> None:
    with pytest.raises(RecordError, match=message):
        cls.from_json(document)


def test_a_solve_message_reads_as_the_format_allows() -> None:
    """Format 1's schema requires only the solve's identity; elastic may be a count, backend
    null, and other keys may be there."""
    identity = {"t_ms": 30_000, "layer": "rough", "role": "global", "aircraft": ["AC1"]}
    bare = SolveStats.from_json(identity)
    assert (bare.status, bare.iterations, bare.elastic, bare.backend, bare.failed) == (
        "unknown",
        0,
        False,
        None,
        False,
    )
    assert math.isnan(bare.total_time_s) and math.isnan(bare.objective)
    counted = SolveStats.from_json({**identity, "elastic": 3, "backend": None, "qp_count": 7})
    assert counted.elastic is True and counted.backend is None
    with pytest.raises(RecordError, match="'elastic' should be true, false or a count"):
        SolveStats.from_json({**identity, "elastic": "yes"})
    with pytest.raises(RecordError, match="no field 'aircraft'"):
        SolveStats.from_json({k: v for k, v in identity.items() if k != "aircraft"})


def test_a_plan_of_a_log_without_effective_ms_took_effect_at_once() -> None:
    plan = Plan(5000, "L", "single", 10_000, ("AC1",), np.zeros((1, 3, 4)), np.zeros((1, 2, 2)))
    old = plan.to_json()
    del old["effective_ms"]
    assert Plan.from_json(old) == plan and Plan.from_json(old).effective_ms == 5000
    late = replace(plan, delay_ms=None)
    assert late.to_json()["effective_ms"] is None and Plan.from_json(late.to_json()) == late
    delayed = replace(plan, delay_ms=250)
    assert (
        delayed.to_json()["effective_ms"] == 5250 and Plan.from_json(delayed.to_json()) == delayed
    )
