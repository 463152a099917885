from __future__ import annotations

from pathlib import Path

import pytest

from atcctl.model.results import AircraftMetrics, Compute, LayerCompute, ResultDocument, RunMetrics

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SPEC = ROOT.parent / "shared" / "spec"


@pytest.fixture
def examples_dir() -> Path:
    return EXAMPLES


def made_up_result(
    total_s: float = 1.0,
    reduction: float | None = None,
    layers: tuple[LayerCompute, ...] = (),
    log: str | None = None,
) -> ResultDocument:
    """A result document with these compute figures, for the code that only tabulates results
    (a sweep's, say): one aircraft that flew 10 km and arrived, no intrusion."""
    metrics = RunMetrics(
        simulated_s=60.0,
        max_intrusion_m=0.0,
        intrusions=(),
        min_separation_m=None,
        los_events=(),
        aircraft=(AircraftMetrics("AC1", 10_000.0, 100.0, 60.0, 50.0),),
        compute=Compute(total_s, layers),
    )
    return ResultDocument("blc", None, log, metrics, reduction)
