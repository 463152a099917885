"""Whole runs: repeatable trajectories, a log that gives back the run's metrics, Ctrl-C, solver
processes (``workers``) that change nothing but the measured times."""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mcap.data_stream
import numpy as np
import pytest
import zstandard

from atcctl.control import pool as pool_module
from atcctl.control.controllers import PlanRecord, SetpointRecord, SolveRecord
from atcctl.control.pool import SolvePool
from atcctl.io.mcap_log import LogWriter, read_log
from atcctl.lang.compile import compile_source
from atcctl.model.records import SolveStats
from atcctl.model.resolve import derive_controller
from atcctl.model.results import LayerCompute, RunMetrics
from atcctl.model.scenario import Controller, Scenario
from atcctl.sim import run as run_module
from atcctl.sim.replay import metrics_from_log
from atcctl.sim.run import Progress, RunResult, SolverProcessLost, run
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


def four_aircraft(minutes: int, delay: str | None = None) -> Scenario:
    """scenario6_four_aircraft.atc, cut short: four aircraft whose local layers (and SL-DC's)
    have separation off, so each period's local solves are four problems. ``delay``: every
    layer's (docs/control.md, "Compute delay")."""
    source = (EXAMPLES / "scenario6_four_aircraft.atc").read_text()
    source = source.replace("duration    45 min", f"duration    {minutes} min", 1)
    if delay is not None:
        rough = "    right_of_way off"
        assert rough in source
        source = source.replace(rough, f"    delay       {delay}\n{rough}", 1)
    scenario = compile_scenario(source, "scenario6_four_aircraft.atc")
    if delay is not None:
        assert all(not layer.delay.off for layer in scenario.layers)
    return scenario


@dataclass
class Batches:
    """What a run's pool was given: the size of each batch, and every worker process seen."""

    sizes: list[int] = field(default_factory=list)
    processes: list[multiprocessing.process.BaseProcess] = field(default_factory=list)


@pytest.fixture
def batches(monkeypatch: pytest.MonkeyPatch) -> Batches:
    seen = Batches()
    real = SolvePool._map

    def batch(self: SolvePool, function: Any, jobs: Any, options: Any) -> Any:
        out = real(self, function, jobs, options)
        seen.sizes.append(len(jobs))
        seen.processes += [p for p in multiprocessing.active_children() if p not in seen.processes]
        return out

    monkeypatch.setattr(SolvePool, "_map", batch)
    return seen


def recorded(monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, int | None]]:
    """Every record the controller hands the runner, in order, as it hands them, with the delay
    after which the runner has a plan take effect (0 for the other records)."""
    records: list[tuple[Any, int | None]] = []
    real = run_module._Recorder.record

    def record(self: Any, rec: Any, delay_ms: int | None = 0) -> None:
        records.append((rec, delay_ms))
        real(self, rec, delay_ms)

    monkeypatch.setattr(run_module._Recorder, "record", record)
    return records


def assert_same_records(a: list[tuple[Any, int | None]], b: list[tuple[Any, int | None]]) -> None:
    """The same plans (taking effect after the same delays), setpoints and solves, arrays to the
    last bit; the solves' measured times aside."""
    assert [(type(r), delay) for r, delay in a] == [(type(r), delay) for r, delay in b]
    for (x, _), (y, _) in zip(a, b, strict=True):
        assert (x.t_ms, x.aircraft) == (y.t_ms, y.aircraft)
        if isinstance(x, PlanRecord):
            assert np.array_equal(x.states, y.states) and np.array_equal(x.inputs, y.inputs)
        elif isinstance(x, SetpointRecord):
            assert np.array_equal(x.times_ms, y.times_ms)
            assert np.array_equal(x.positions, y.positions)
        else:
            assert isinstance(x, SolveRecord) and isinstance(y, SolveRecord)
            assert x.failed == y.failed
            rx, ry = x.result, y.result
            assert np.array_equal(rx.inputs, ry.inputs) and np.array_equal(rx.states, ry.states)
            assert np.array_equal(rx.costates, ry.costates)
            assert (rx.status, rx.iterations, rx.objective, rx.kkt, rx.violation) == (
                ry.status,
                ry.iterations,
                ry.objective,
                ry.kkt,
                ry.violation,
            )


@pytest.mark.parametrize("delay", [None, "7 s"])
@pytest.mark.parametrize("name", ["blc", "sl-dc"])
def test_solver_processes_fly_and_log_the_bits_of_one_process(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, batches: Batches, name: str, delay: str | None
) -> None:
    """Also with a fixed delay (7 s: off the 5 s plant steps, so each plan is a plant sample of
    its own), whose plans take effect in the runner after the whole batch is back."""
    scenario = four_aircraft(minutes=15, delay=delay)
    spec = controller(scenario, name)
    records = recorded(monkeypatch)
    serial = run(scenario, spec, tmp_path / "serial.mcap", workers=1)
    serial_records = records[:]
    assert not batches.processes
    records.clear()
    parallel = run(scenario, spec, tmp_path / "parallel.mcap", workers=2)
    assert max(batches.sizes) == 4 and len(batches.processes) == 2  # the batches went out
    assert not multiprocessing.active_children()  # and the pool ended with the run
    assert all(not p.is_alive() for p in batches.processes)

    assert_same_path(serial, parallel)
    assert_same_records(serial_records, records)
    delays = {d for r, d in records if isinstance(r, PlanRecord)}
    assert delays == ({0} if delay is None else {7000})
    assert without_timing(serial.solves) == without_timing(parallel.solves)
    assert without_compute_times(serial.metrics) == without_compute_times(parallel.metrics)
    a, b = read_log(tmp_path / "serial.mcap"), read_log(tmp_path / "parallel.mcap")
    assert a.complete and b.complete
    assert a.plans == b.plans and a.setpoints == b.setpoints and a.events == b.events
    assert np.array_equal(a.states, b.states, equal_nan=True)
    assert without_timing(a.solves) == without_timing(b.solves)


def two_head_on_pairs(minutes: int, delay: str | None) -> Scenario:
    """head_on.atc with a second head-on pair 200 km north, cut short: a layer with separation
    on has two conflict clusters, one per pair (sqp.solve)."""
    source = (EXAMPLES / "head_on.atc").read_text()
    source = source.replace("duration    15 min", f"duration    {minutes} min", 1)
    pair = "destination (0, 0) km }\n"
    assert pair in source
    north = (
        "aircraft AC3 { position (0, 200) km    heading 90 deg   speed 200 m/s  "
        "destination (140, 200) km }\n"
        "aircraft AC4 { position (140, 200) km  heading -90 deg  speed 200 m/s  "
        "destination (0, 200) km }\n"
    )
    source = source.replace(pair, pair + north, 1)
    if delay is not None:
        rough = "separation samples            # pairwise separation (eq. 11)"
        assert rough in source
        source = source.replace(rough, f"delay {delay}\n    {rough}", 1)
    return compile_scenario(source, "head_on.atc")


@pytest.mark.parametrize("delay", [None, "3 s"])
def test_the_conflict_clusters_of_a_coupled_layer_go_to_the_workers_with_the_same_bits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, batches: Batches, delay: str | None
) -> None:
    """blc-sep: both layers have separation on, one problem each for the four aircraft, and
    each splits into the two pairs, solved on the two workers."""
    scenario = two_head_on_pairs(minutes=4, delay=delay)
    spec = controller(scenario, "blc-sep")
    records = recorded(monkeypatch)
    serial = run(scenario, spec, tmp_path / "serial.mcap", workers=1)
    serial_records = records[:]
    records.clear()
    assert not batches.processes
    parallel = run(scenario, spec, tmp_path / "parallel.mcap", workers=2)
    assert 2 in batches.sizes and len(batches.processes) == 2
    assert not multiprocessing.active_children()
    assert_same_path(serial, parallel)
    assert_same_records(serial_records, records)
    plans = [r for r, _ in records if isinstance(r, PlanRecord)]
    assert {r.aircraft for r in plans} == {(0, 1, 2, 3)}  # one plan per layer and period
    assert {d for r, d in records if isinstance(r, PlanRecord)} == (
        {0} if delay is None else {3000}
    )
    assert without_timing(serial.solves) == without_timing(parallel.solves)
    a, b = read_log(tmp_path / "serial.mcap"), read_log(tmp_path / "parallel.mcap")
    assert a.plans == b.plans and a.setpoints == b.setpoints and a.events == b.events


def test_with_a_measured_delay_each_plan_waits_for_its_own_solve_s_cpu_time_in_its_worker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, batches: Batches
) -> None:
    """`delay measured` with solver processes: each aircraft's local plan is delayed by the CPU
    time of its own solve (measured in the worker that ran it), not by the batch's."""
    scenario = four_aircraft(minutes=6, delay="measured")
    records = recorded(monkeypatch)
    run(scenario, controller(scenario, "blc"), tmp_path / "measured.mcap", workers=2)
    assert max(batches.sizes) == 4 and len(batches.processes) == 2
    solves = {
        (r.t_ms, r.layer, r.aircraft): r.result.total_cpu_time
        for r, _ in records
        if isinstance(r, SolveRecord)
    }
    plans = [(r, d) for r, d in records if isinstance(r, PlanRecord)]
    local = [(r, d) for r, d in plans if r.layer == "detailed"]
    assert len({r.aircraft for r, _ in local}) == 4
    for plan, delay in plans:
        cpu_s = solves[(plan.t_ms, plan.layer, plan.aircraft)]
        assert delay == math.ceil(cpu_s * 1000.0) > 0  # none is late: the periods are 30 s on


def test_a_ctrl_c_while_the_workers_solve_ends_the_run_and_its_pool(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, batches: Batches
) -> None:
    """Two Ctrl-C while the run waits for a batch: the first asks it to stop, the second
    interrupts the wait; the log is finished and no solver process outlives the run."""
    scenario = four_aircraft(minutes=15)
    log = tmp_path / "stopped.mcap"

    def twice(function: Callable[..., Any]) -> Callable[..., Any]:
        return interrupt_on_call(30, interrupt_on_call(30, function))

    monkeypatch.setattr(Future, "result", twice(Future.result))
    result = run(scenario, controller(scenario, "blc"), log, workers=2)
    monkeypatch.undo()
    assert result.interrupted and batches.processes
    assert not multiprocessing.active_children()
    logged = read_log(log)
    assert logged.complete and logged.metrics is not None and logged.metrics.interrupted
    assert [e.data["reason"] for e in logged.events if e.kind == "interrupted"] == ["SIGINT"]


def _lost(ocp: Any, guess: Any, options: Any, costates: Any) -> Any:
    """In place of sqp.solve in a worker: the worker dies (module-level: it is sent by name)."""
    os._exit(1)


def test_a_lost_solver_process_stops_the_run_with_its_log_closed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = four_aircraft(minutes=15)
    log = tmp_path / "lost.mcap"
    monkeypatch.setattr(pool_module, "solve", _lost)
    with pytest.raises(SolverProcessLost) as caught:
        run(scenario, controller(scenario, "blc"), log, workers=2)
    assert (caught.value.layer, caught.value.t_ms, caught.value.log) == ("detailed", 0, log)
    assert str(caught.value).startswith("a solver process ended in the middle of a solve")
    assert str(caught.value).endswith("solving layer detailed at t = 0 s; the log keeps what ran")
    assert not multiprocessing.active_children()
    logged = read_log(log)
    assert logged.complete and logged.metrics is not None and logged.metrics.interrupted
    reasons = [e.data["reason"] for e in logged.events if e.kind == "interrupted"]
    assert reasons == ["solver process lost"]
    assert [s.layer for s in logged.solves] == ["rough"]  # the global solve before it
