"""One run: a scenario, a controller, the scheduler and the plant, logged as it goes.

An interrupted run (Ctrl-C), a solver that fails or a solve that runs out of memory keeps
everything logged until then: the log is always closed with the metrics of what ran.
docs/architecture.md walks through the steps.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from atcctl.control.controllers import (
    ControllerEvent,
    EventRecord,
    PlanRecord,
    Record,
    SetpointRecord,
    SolveRecord,
    StepRecord,
    build_controller,
)
from atcctl.control.pool import SolvePool, WorkerLost

if TYPE_CHECKING:
    from atcctl.io.mcap_log import LogWriter
from atcctl.io.format import LogWriteError
from atcctl.model.overrides import Override
from atcctl.model.records import EventKind, LayerInfo, SolveStats
from atcctl.model.results import RunMetrics
from atcctl.model.scenario import (
    BiLevel,
    Controller,
    Layer,
    Reactive,
    Role,
    Scenario,
    SingleLevel,
)
from atcctl.model.size import layer_size
from atcctl.sim.delivery import Delivery, LatePlan, Splits
from atcctl.sim.metrics import PlantPath, run_metrics
from atcctl.sim.plant import Plant
from atcctl.sim.scheduler import Priority, Scheduler

Array = NDArray[np.float64]

_PRIORITY = {"global": Priority.GLOBAL, "setpoint": Priority.SETPOINT, "local": Priority.LOCAL}


@dataclass(frozen=True)
class Progress:
    t_ms: int
    end_ms: int
    solves: int
    worst_margin: float  # largest solve time / period so far
    active: int


class SolveOutOfMemory(Exception):
    """A solve ran out of memory (a MemoryError in Python: numpy, or a backend that reports it);
    raised once the log is closed with what ran. A backend that aborts on a native allocation
    failure cannot be caught: lint's E261 is the guard against that."""

    def __init__(self, layer: str, t_ms: int, estimate: str, log: Path | None) -> None:
        self.layer, self.t_ms, self.estimate, self.log = layer, t_ms, estimate, log
        kept = "; the log keeps what ran" if log is not None else ""
        super().__init__(
            f"out of memory solving layer {layer} at t = {t_ms / 1000:g} s "
            f"(estimated {estimate}){kept}"
        )


class SolverProcessLost(Exception):
    """A solver process (``--workers``) ended in the middle of a solve: killed, or crashed in a
    QP backend's native code; raised once the log is closed with what ran."""

    def __init__(self, layer: str, t_ms: int, why: str, log: Path | None) -> None:
        self.layer, self.t_ms, self.log = layer, t_ms, log
        kept = "; the log keeps what ran" if log is not None else ""
        super().__init__(f"{why}, solving layer {layer} at t = {t_ms / 1000:g} s{kept}")


def _estimate(scenario: Scenario, spec: Controller, layer: Layer) -> str:
    size = layer_size(scenario, spec, layer)
    return "no estimate" if size is None else size.summary()


def _solving_layer(spec: Controller, kind: str) -> Layer | None:
    """The layer an event of ``kind`` solves (the setpoint event solves none)."""
    if isinstance(spec, BiLevel):
        return {"global": spec.global_layer, "local": spec.local_layer}.get(kind)
    return spec.layer if isinstance(spec, SingleLevel) and kind == "local" else None


@dataclass
class _SolveFailure:
    """A solve that stopped the run: its layer and time, and what went wrong (``lost``, a
    solver process ended: why; else it ran out of memory)."""

    layer: Layer | None = None
    t_ms: int = 0
    lost: str | None = None

    def reason(self) -> str:
        """The ``interrupted`` event's reason."""
        return "out of memory" if self.lost is None else "solver process lost"


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    controller: Controller
    path: PlantPath
    arrival_ms: list[int | None]
    solves: list[SolveStats]
    layers: tuple[LayerInfo, ...]
    metrics: RunMetrics
    interrupted: bool
    log: Path | None
    log_error: str | None = None  # why the log stopped being written, if it did (the run too)


@contextmanager
def on_sigint(handler: Callable[[int, FrameType | None], None]) -> Iterator[None]:
    """``handler`` takes SIGINT (Ctrl-C) while inside, and the previous one after. Only on the
    main thread, where Python delivers signals; elsewhere nothing is installed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass
class _Stop:
    """What Ctrl-C has asked of a run: ``requested`` to stop after the current instant;
    ``closing`` once the run is writing its metrics and closing its log, when Ctrl-C waits."""

    requested: bool = False
    closing: bool = False

    def asked(self) -> bool:
        return self.requested


@contextmanager
def _sigint_stops() -> Iterator[_Stop]:
    """While running, Ctrl-C asks the run to stop after the current instant (it must not land
    in the middle of a log write); a second Ctrl-C interrupts at once, as usual, unless the run
    is already closing its log: that takes a moment, and an interrupted close would lose it."""
    stop = _Stop()

    def handler(signum: int, frame: FrameType | None) -> None:
        if stop.closing:
            return
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True

    with on_sigint(handler):
        yield stop


def layer_infos(spec: Controller) -> tuple[LayerInfo, ...]:
    """The layers that solve, as the log names them; a reactive controller's steps are those
    of one single-level "layer" of its own name, planning one period ahead."""
    if isinstance(spec, Reactive):
        return (LayerInfo(spec.name, str(Role.SINGLE), spec.period_ms, 1),)
    return tuple(
        LayerInfo(layer.name, str(layer.role), layer.period_ms, layer.horizon)
        for layer in spec.layers
    )


@dataclass
class _Recorder:
    """Plant samples and solve statistics, kept for the metrics and written to the log."""

    names: list[str]
    log: LogWriter | None
    times: list[int] = field(default_factory=list)
    states: list[Array] = field(default_factory=list)
    inputs: list[Array] = field(default_factory=list)
    solves: list[SolveStats] = field(default_factory=list)
    worst_margin: float = 0.0

    def sample(self, t_ms: int, plant: Plant) -> None:
        n = len(self.names)
        idx = plant.active_indices()
        states, inputs = plant.states[idx], plant.inputs[idx]  # copies
        s = np.full((n, 4), np.nan)
        u = np.full((n, 2), np.nan)
        s[idx], u[idx] = states, inputs
        self.times.append(t_ms)
        self.states.append(s)
        self.inputs.append(u)
        if self.log is not None:
            self.log.plant(t_ms, [self.names[i] for i in idx.tolist()], states, inputs)

    def record(self, rec: Record, delay_ms: int | None = 0) -> None:
        """Keep and log ``rec``; a plan takes effect ``delay_ms`` after it was computed (None:
        never)."""
        names = [self.names[i] for i in rec.aircraft]
        if isinstance(rec, SolveRecord):
            r = rec.result
            stats = SolveStats(
                t_ms=rec.t_ms,
                layer=rec.layer,
                role=str(rec.role),
                aircraft=tuple(names),
                status=str(r.status),
                iterations=r.iterations,
                objective=r.objective,
                violation=r.violation,
                kkt=r.kkt,
                build_time_s=r.build_time,
                solve_time_s=r.solve_time,
                total_time_s=r.total_time,
                build_cpu_s=r.build_cpu_time,
                solve_cpu_s=r.solve_cpu_time,
                total_cpu_s=r.total_cpu_time,
                elastic=r.elastic,
                backend=r.backend,
                failed=rec.failed,
            )
            self.solves.append(stats)
            if self.log is not None:
                self.log.solve(stats)
                what = {"layer": rec.layer, "aircraft": names, "status": str(r.status)}
                if rec.failed:
                    self.log.event(rec.t_ms, EventKind.SOLVER_FAILURE, what)
                elif r.elastic:  # a plan that breaks a constraint: worth finding in the log
                    self.log.event(rec.t_ms, EventKind.ELASTIC, what)
        elif isinstance(rec, StepRecord):
            stats = SolveStats(
                t_ms=rec.t_ms,
                layer=rec.layer,
                role=str(rec.role),
                aircraft=tuple(names),
                status=rec.status,
                iterations=0,
                objective=math.nan,
                violation=math.nan,
                kkt=math.nan,
                build_time_s=rec.detect_time,
                solve_time_s=rec.resolve_time,
                total_time_s=rec.total_time,
                build_cpu_s=rec.detect_cpu_time,
                solve_cpu_s=rec.resolve_cpu_time,
                total_cpu_s=rec.total_cpu_time,
                elastic=False,
                backend=None,
                failed=False,
            )
            self.solves.append(stats)
            if self.log is not None:
                self.log.solve(stats)
        elif isinstance(rec, PlanRecord):
            if self.log is not None:
                self.log.plan(
                    rec.t_ms,
                    rec.layer,
                    str(rec.role),
                    names,
                    rec.states,
                    rec.inputs,
                    rec.period_ms,
                    delay_ms,
                    rec.commands,
                )
        elif isinstance(rec, SetpointRecord) and self.log is not None:
            self.log.setpoints(rec.t_ms, names, rec.times_ms, rec.positions, rec.radius_m)
        elif isinstance(rec, EventRecord) and self.log is not None:
            self.log.event(rec.t_ms, rec.kind, rec.data)

    def path(self) -> PlantPath:
        n = len(self.names)
        return PlantPath(
            times_ms=np.array(self.times, dtype=np.int64),
            names=self.names,
            states=np.array(self.states).reshape(len(self.times), n, 4),
            inputs=np.array(self.inputs).reshape(len(self.times), n, 2),
        )


def run(
    scenario: Scenario,
    spec: Controller,
    log_path: Path | None = None,
    progress: Callable[[Progress], None] | None = None,
    overrides: Sequence[Override] = (),
    workers: int = 1,
) -> RunResult:
    """Run ``spec`` on ``scenario``; ``overrides`` (the settings a sweep gave outside the file)
    are recorded in the log so that `report` rebuilds the same scenario. ``workers`` processes
    solve a period's independent problems (atcctl.control.pool; 1: all in this process): the
    run flies and logs the same either way, but for the measured times (and what they decide: a
    `delay measured` layer's delays)."""
    plant = Plant(scenario)
    # no processes until a period has more than one problem; ended after the log is closed
    pool = SolvePool(workers)
    controller = build_controller(spec, scenario, pool)
    layers = layer_infos(spec)
    derived = spec.derived_from
    log = None
    if log_path:
        from atcctl.io.mcap_log import LogWriter

        log = LogWriter(log_path, scenario, spec.name, derived, layers, overrides)
    rec = _Recorder(plant.names, log)
    scheduler = Scheduler()
    end_ms = scenario.settings.duration_cap_ms
    step_ms = scenario.settings.step_ms
    periods = {layer.key: layer.period_s for layer in layers}
    failure = _SolveFailure()

    splits = Splits(step_ms)

    def plant_step(t_ms: int) -> None:
        rec.sample(t_ms, plant)
        for i in plant.check_arrivals(t_ms):
            if log is not None:
                log.event(t_ms, EventKind.ARRIVAL, {"aircraft": plant.names[i]})
        if t_ms < end_ms:
            plant.step((splits.next_sample(t_ms) - t_ms) / 1000.0)
        if progress is not None:
            progress(
                Progress(t_ms, end_ms, len(rec.solves), rec.worst_margin, int(plant.active.sum()))
            )

    def split(t_ms: int) -> None:
        if splits.add(t_ms):
            scheduler.at(t_ms, Priority.PLANT, plant_step, name="plant (a plan takes effect)")

    def late(plan: LatePlan) -> None:
        if log is not None:
            log.event(plan.t_ms, EventKind.LATE_PLAN, plan.data(plant.names))

    delivery = Delivery(scheduler, plant, controller, spec, end_ms, split, late)

    def controller_event(event: ControllerEvent) -> Callable[[int], None]:
        kind = event.kind

        def fire(t_ms: int) -> None:
            if t_ms >= end_ms:
                return
            if event.samples_plant and t_ms + event.period_ms < end_ms:
                # the next firing sees the plant at its own instant, also between plant steps
                split(t_ms + event.period_ms)
            try:
                records = event.callback(t_ms, plant)
            except MemoryError:
                # Remember where, and stop: leaving the handler drops the traceback and with it
                # the failed solve's arrays, so that the metrics and the log can still be written.
                failure.layer, failure.t_ms = _solving_layer(spec, kind), t_ms
                records = []
            except WorkerLost as e:
                failure.layer, failure.t_ms, failure.lost = _solving_layer(spec, kind), t_ms, str(e)
                records = []
            if failure.layer is not None:
                return
            solves = {
                (r.layer, r.role, r.aircraft): r for r in records if isinstance(r, SolveRecord)
            }
            for r in records:
                if isinstance(r, PlanRecord):
                    rec.record(r, delivery.submit(r, solves.get((r.layer, r.role, r.aircraft))))
                    continue
                rec.record(r)
                if isinstance(r, SolveRecord | StepRecord):
                    period = periods[(r.layer, str(r.role))]
                    took = r.result.total_time if isinstance(r, SolveRecord) else r.total_time
                    rec.worst_margin = max(rec.worst_margin, took / period)

        return fire

    for event in controller.events():
        scheduler.every(
            event.period_ms, _PRIORITY[event.kind], controller_event(event), name=event.kind
        )

    scheduler.every(step_ms, Priority.PLANT, plant_step, name="plant")
    interrupted = False
    log_error: LogWriteError | None = None
    # Whatever ends the run (the end, Ctrl-C, a failure), the log gets the metrics of what ran
    # and is closed; the SIGINT handler stays in place until then and ignores Ctrl-C while the
    # run closes, so a Ctrl-C cannot cut it. The solver processes end after that (waiting for
    # any solve still running when the run was cut), before the handler goes.
    with _sigint_stops() as stop, pool:
        try:
            try:
                scheduler.run(
                    end_ms,
                    stop=lambda: (
                        stop.asked() or failure.layer is not None or not plant.active.any()
                    ),
                )
                interrupted = stop.asked() or failure.layer is not None
            except KeyboardInterrupt:  # raised by a caller's progress callback, say
                interrupted = True
            except LogWriteError as e:  # a full disk: the run stops, what it logged stays
                interrupted, log_error = True, e
            if interrupted and log is not None and log_error is None:
                reason = "SIGINT" if failure.layer is None else failure.reason()
                try:
                    log.event(scheduler.now_ms, EventKind.INTERRUPTED, {"reason": reason})
                except LogWriteError as e:
                    log_error = e
        finally:
            stop.closing = True  # from here a Ctrl-C waits for the log to be closed
            path = rec.path()
            metrics = run_metrics(path, scenario, plant.arrival_ms, rec.solves, layers, interrupted)
            if log is not None:
                try:
                    _close_log(log, metrics)
                except LogWriteError as e:
                    log_error = e
    if failure.layer is not None and failure.lost is not None:
        raise SolverProcessLost(failure.layer.name, failure.t_ms, failure.lost, log_path)
    if failure.layer is not None:
        raise SolveOutOfMemory(
            failure.layer.name, failure.t_ms, _estimate(scenario, spec, failure.layer), log_path
        )
    return RunResult(
        scenario,
        spec,
        path,
        plant.arrival_ms,
        rec.solves,
        layers,
        metrics,
        interrupted,
        log_path,
        None if log_error is None else str(log_error),
    )


def _close_log(log: LogWriter, metrics: RunMetrics) -> None:
    """The run's findings as events, its metrics, then the footer: unless a write failed, when
    the log ends where it was cut (its last complete chunk reads)."""
    try:
        if log.failed is None:
            for inside in metrics.intrusions:
                log.event(int(inside.start_s * 1000), EventKind.INTRUSION, inside.to_json())
            for loss in metrics.los_events:
                log.event(int(loss.start_s * 1000), EventKind.LOSS_OF_SEPARATION, loss.to_json())
            log.metrics(metrics)
    finally:
        log.close()
