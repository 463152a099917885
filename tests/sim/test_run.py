"""Whole runs: repeatable trajectories, a log that gives back the run's metrics, Ctrl-C."""

from __future__ import annotations

import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mcap.data_stream
import numpy as np
import pytest
import zstandard

from atcctl.io.mcap_log import LogWriter, read_log
from atcctl.lang.compile import compile_source
from atcctl.model.records import SolveStats
from atcctl.model.resolve import derive_controller
from atcctl.model.results import LayerCompute, RunMetrics
from atcctl.model.scenario import Controller, Scenario
from atcctl.sim.replay import metrics_from_log
from atcctl.sim.run import Progress, RunResult, run
from tests.conftest import EXAMPLES
from tests.sim.conftest import compile_scenario

# measured (wall and CPU), not behaviour
TIMING = (
    "build_time_s",
    "solve_time_s",
    "total_time_s",
    "build_cpu_s",
    "solve_cpu_s",
    "total_cpu_s",
)
COMPUTE_TIMES = LayerCompute.MEASURED


def shortened(example: str, duration: str, replacement: str) -> Scenario:
    source = (EXAMPLES / example).read_text()
    assert duration in source
    return compile_scenario(source.replace(duration, replacement, 1), example)


def head_on(minutes: int = 6) -> Scenario:
    return shortened("head_on.atc", "duration    15 min", f"duration    {minutes} min")


def controller(scenario: Scenario, name: str) -> Controller:
    spec = derive_controller(scenario, name)
    assert spec is not None
    return spec


def without_compute_times(metrics: RunMetrics) -> dict[str, Any]:
    out = metrics.to_json()
    for layer in out["compute"]["layers"]:
        for key in COMPUTE_TIMES:
            del layer[key]
    del out["compute"]["total_s"]
    del out["compute"]["cpu_total_s"]
    return out


def without_timing(solves: list[SolveStats]) -> list[dict[str, Any]]:
    return [{k: v for k, v in s.to_json().items() if k not in TIMING} for s in solves]


def assert_same_path(a: RunResult, b: RunResult) -> None:
    np.testing.assert_array_equal(a.path.times_ms, b.path.times_ms)
    assert a.path.names == b.path.names
    # bit for bit, NaN where absent included
    assert np.array_equal(a.path.states, b.path.states, equal_nan=True)
    assert np.array_equal(a.path.inputs, b.path.inputs, equal_nan=True)


@pytest.mark.parametrize("name", ["blc", "sl-ac"])
def test_the_same_scenario_run_twice_gives_identical_trajectories(name: str) -> None:
    scenario = head_on(minutes=4)
    first = run(scenario, controller(scenario, name))
    second = run(scenario, controller(scenario, name))
    assert_same_path(first, second)
    assert first.arrival_ms == second.arrival_ms
    assert without_timing(first.solves) == without_timing(second.solves)
    assert without_compute_times(first.metrics) == without_compute_times(second.metrics)
    assert first.path.times_ms[-1] == 240_000 and not first.interrupted


def test_a_run_with_a_log_flies_as_one_without(tmp_path: Path) -> None:
    scenario = head_on(minutes=3)
    spec = controller(scenario, "blc")
    assert_same_path(run(scenario, spec), run(scenario, spec, tmp_path / "log.mcap"))


LOGGED = [
    # a loss of separation (AC1–AC2 at about 330 s) ...
    pytest.param("head_on.atc", "duration    15 min", "duration    6 min", "blc", id="head-on"),
    # ... and intrusions between the 240 s samples of SL-RC into the first wall (400 km)
    pytest.param(
        "scenario1_static.atc", "duration    3 h", "duration    40 min", "sl-rc", id="scenario1"
    ),
]


@pytest.mark.parametrize(("example", "duration", "replacement", "name"), LOGGED)
def test_the_log_gives_back_the_run_s_metrics(
    tmp_path: Path, example: str, duration: str, replacement: str, name: str
) -> None:
    scenario = shortened(example, duration, replacement)
    log = tmp_path / "run.mcap"
    result = run(scenario, controller(scenario, name), log)
    assert result.log == log and not result.interrupted
    if name == "blc":
        assert result.metrics.los_events
    else:
        assert result.metrics.intrusions and result.metrics.max_intrusion_m > 1000.0

    logged = read_log(log)
    assert logged.complete
    assert logged.controller == name
    np.testing.assert_array_equal(logged.plant_times_ms, result.path.times_ms)
    assert np.array_equal(logged.states, result.path.states, equal_nan=True)
    assert np.array_equal(logged.inputs, result.path.inputs, equal_nan=True)
    assert logged.solves == result.solves  # the compute times are the logged numbers too
    if name == "blc":  # setpoints every c_s = c_r = 30 s, the next count + 1 = 3 after now
        assert logged.setpoints
        for update in logged.setpoints:
            assert update.times_ms == tuple((update.t_ms // 30_000 + n) * 30_000 for n in (1, 2, 3))
    # the whole metrics document, exactly: rebuilt from the log alone, and as logged
    compiled = compile_source(logged.source, logged.path)
    assert compiled.scenario is not None
    assert metrics_from_log(logged, compiled.scenario) == result.metrics
    assert logged.metrics == result.metrics


def test_an_interrupted_run_leaves_a_finished_log(tmp_path: Path) -> None:
    scenario = head_on(minutes=15)
    log = tmp_path / "interrupted.mcap"
    calls: list[int] = []

    def progress(p: Progress) -> None:
        calls.append(p.t_ms)
        if len(calls) == 30:
            raise KeyboardInterrupt

    result = run(scenario, controller(scenario, "blc"), log, progress)
    assert result.interrupted
    assert result.metrics.interrupted is True
    step_ms = scenario.settings.step_ms
    assert calls[-1] == 29 * step_ms
    assert int(result.path.times_ms[-1]) == 29 * step_ms  # everything up to the interruption
    assert result.metrics.simulated_s == 29 * step_ms / 1000.0
    assert result.solves and result.metrics.compute.layers[0].solves > 0

    logged = read_log(log)
    assert logged.complete
    assert logged.metrics is not None and logged.metrics.interrupted is True
    interrupted = [e for e in logged.events if e.kind == "interrupted"]
    assert [e.t_ms for e in interrupted] == [29 * step_ms]
    assert logged.metrics == result.metrics
    compiled = compile_source(logged.source, logged.path)
    assert compiled.scenario is not None
    assert metrics_from_log(logged, compiled.scenario) == result.metrics


def interrupt_on_call(n: int, function: Callable[..., Any]) -> Callable[..., Any]:
    """``function``, except that a real SIGINT arrives as its n-th call begins: a Ctrl-C landing
    there. The run is deterministic, so the n-th call is always the same one. (Python's default
    handler raises KeyboardInterrupt at once; a run that handles the signal itself would not.)"""
    calls = [0]

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == n:
            signal.raise_signal(signal.SIGINT)
        return function(*args, **kwargs)

    return wrapper


# Where a real SIGINT lands in a run that logs (found by sending it to `atcctl run`, about one
# run in four shows one of these): the run catches KeyboardInterrupt wherever it is raised, also
# in the middle of writing the log, and then goes on writing to it.
MID_WRITE = [
    pytest.param(
        LogWriter,
        "plant",
        30,
        id="in LogWriter.plant: the sample is in the run's metrics, not in the log",
    ),
    pytest.param(
        zstandard,
        "compress",
        5,
        id="compressing a chunk: the chunk's messages are lost, the log still reads as complete",
    ),
    pytest.param(
        mcap.data_stream.RecordBuilder,
        "finish_record",
        200,
        id="between a record's bytes and its length: the log no longer reads (LogError)",
    ),
]


@pytest.mark.parametrize(("owner", "attribute", "n"), MID_WRITE)
def test_a_ctrl_c_in_the_middle_of_logging_leaves_a_log_equal_to_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, owner: Any, attribute: str, n: int
) -> None:
    scenario = head_on(minutes=15)
    log = tmp_path / "interrupted.mcap"
    monkeypatch.setattr(owner, attribute, interrupt_on_call(n, getattr(owner, attribute)))
    result = run(scenario, controller(scenario, "blc"), log)
    monkeypatch.undo()
    assert result.interrupted
    logged = read_log(log)
    assert logged.complete and logged.metrics is not None
    np.testing.assert_array_equal(logged.plant_times_ms, result.path.times_ms)
    compiled = compile_source(logged.source, logged.path)
    assert compiled.scenario is not None
    assert metrics_from_log(logged, compiled.scenario) == result.metrics


def test_ctrl_c_stops_then_interrupts_but_waits_while_the_run_closes() -> None:
    import os
    import signal

    from atcctl.sim.run import _sigint_stops

    before = signal.getsignal(signal.SIGINT)  # SIG_IGN when started in the background
    with _sigint_stops() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.asked()  # the first asks the run to stop after the current instant
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)  # a second interrupts at once
        stop.closing = True
        os.kill(os.getpid(), signal.SIGINT)  # while closing the log it waits
        assert stop.asked()
    assert signal.getsignal(signal.SIGINT) is before  # restored


CLOSE_START = """
scenario "Too close" { duration 1 min  step 10 s  separation 5 nm }
aircraft A { position (0, 0) km  heading 90 deg   speed 200 m/s  destination (100, 0) km }
aircraft B { position (0, 4) km  heading 90 deg   speed 200 m/s  destination (100, 4) km }
layer sl { period 10 s;  horizon 6;  speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
           weights { destination 1e-4 }  separation on }
controller sl-ac { layer sl }
"""


def test_a_solve_in_elastic_mode_is_an_event_in_the_log(tmp_path: Path) -> None:
    """Two aircraft that start 4 km apart cannot be separated at once: the first solves need
    elastic mode, and each such solve is an event one can find in the log."""
    scenario = compile_scenario(CLOSE_START, "close.atc")
    log = tmp_path / "close.mcap"
    result = run(scenario, controller(scenario, "sl-ac"), log)
    elastic = [s for s in result.solves if s.elastic and not s.failed]
    assert elastic
    logged = read_log(log)
    events = [e for e in logged.events if e.kind == "elastic"]
    assert [e.t_ms for e in events] == [s.t_ms for s in elastic]
    assert events[0].data["layer"] == "sl" and events[0].data["aircraft"] == ["A", "B"]
