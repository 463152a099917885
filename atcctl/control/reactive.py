"""The reactive controllers, without layers: ``mvp`` (BlueSky's conflict detection and
resolution, atcctl/control/mvp.py) and ``none`` (straight to the destination).

Every ``period`` the controller commands each flying aircraft a heading and a speed, as
BlueSky's autopilot and its conflict resolution do: the bearing to the destination at the
aircraft's initial speed, or, while MVP resolves a conflict of the aircraft, the resolution's.
The plant takes turn rate and acceleration, so the inputs held over the next period are those
that reach the commanded heading and speed at its end, within the bounds (BlueSky turns at its
bank-angle rate until within one step of the target, then takes it). docs/control.md
("Reactive controllers") says what each does, and where atcctl departs from BlueSky.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from atcctl.control import mvp
from atcctl.control.controllers import (
    ControllerEvent,
    EventRecord,
    PlanRecord,
    PlantView,
    Record,
    StepRecord,
)
from atcctl.model import dynamics
from atcctl.model.arrays import destinations
from atcctl.model.records import EventKind
from atcctl.model.scenario import Bounds, Reactive, ReactiveKind, Role, Scenario

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def track_inputs(states: Array, heading: Array, speed: Array, period_s: float, b: Bounds) -> Array:
    """(n, 2) the inputs that reach ``heading`` and ``speed`` after ``period_s``, each within
    its bounds: the shorter way round, a half turn to the left (BlueSky's rule)."""
    turn = np.clip(mvp.wrap(heading - states[:, 3]) / period_s, b.turn.low, b.turn.high)
    accel = np.clip((speed - states[:, 2]) / period_s, b.accel.low, b.accel.high)
    return np.stack([accel, turn], axis=1)


@dataclass
class ReactiveController:
    """One reactive controller over a run. Its state is BlueSky's: the last resolution's
    heading and speed per aircraft (``cr.trk``, ``cr.tas``), which aircraft follow it
    (``cr.active``) and the pairs still being resolved (``resopairs``, (n, n) [own, intruder])."""

    spec: Reactive
    scenario: Scenario
    heading: Array = field(init=False)
    speed: Array = field(init=False)
    resolving: BoolArray = field(init=False)
    pairs: BoolArray = field(init=False)
    conflicts: BoolArray = field(init=False)  # the last detection's, unordered

    def __post_init__(self) -> None:
        if self.spec.bounds is None:
            raise ValueError(
                f"controller {self.spec.name} has no bounds: choose it with "
                "atcctl.model.resolve.choose_controller, which fills them in"
            )
        self.bounds: Bounds = self.spec.bounds
        n = len(self.scenario.aircraft)
        self.destinations = destinations(self.scenario)
        self.names = [a.name for a in self.scenario.aircraft]
        self.nominal = np.clip(
            np.array([a.speed_mps for a in self.scenario.aircraft], dtype=float).reshape(n),
            self.bounds.speed.low,
            self.bounds.speed.high,
        )
        self.heading = np.zeros(n)
        self.speed = self.nominal.copy()
        self.resolving = np.zeros(n, dtype=bool)
        self.pairs = np.zeros((n, n), dtype=bool)
        self.conflicts = np.zeros((n, n), dtype=bool)
        self.separation_m = self.scenario.settings.separation_m

    def events(self) -> list[ControllerEvent]:
        return [ControllerEvent(self.spec.period_ms, "local", self.on_step, samples_plant=True)]

    def on_step(self, t_ms: int, plant: PlantView) -> list[Record]:
        flying = plant.active_indices()
        if not flying.size:
            return []
        present = np.zeros(len(self.names), dtype=bool)
        present[flying] = True
        states = np.asarray(plant.states, dtype=float)
        wall, cpu = time.perf_counter(), time.thread_time()
        velocity = mvp.velocities(states)
        found = self._detect(states, velocity, present)
        wall_detect, cpu_detect = time.perf_counter(), time.thread_time()
        resumed = self._resolve(states, velocity, present, found)
        heading, speed = self._commands(states)
        inputs = track_inputs(states, heading, speed, self.spec.period_s, self.bounds)
        wall_end, cpu_end = time.perf_counter(), time.thread_time()

        group = tuple(int(i) for i in flying)
        name, role = self.spec.name, Role.SINGLE
        step = StepRecord(
            t_ms,
            name,
            role,
            group,
            self._status(present),
            detect_time=wall_detect - wall,
            resolve_time=wall_end - wall_detect,
            total_time=wall_end - wall,
            detect_cpu_time=cpu_detect - cpu,
            resolve_cpu_time=cpu_end - cpu_detect,
            total_cpu_time=cpu_end - cpu,
        )
        held = inputs[flying][:, None, :]
        predicted = dynamics.rollout(states[flying], held, self.spec.period_s)
        commands = np.stack([heading[flying], speed[flying]], axis=1)
        plan = PlanRecord(t_ms, name, role, group, predicted, held, self.spec.period_ms, commands)
        return [step, plan, *self._new_conflicts(t_ms, found), *self._resumed(t_ms, resumed)]

    def _detect(self, states: Array, velocity: Array, present: BoolArray) -> mvp.Conflicts | None:
        if self.spec.kind is ReactiveKind.NONE:
            return None
        return mvp.detect(
            states[:, :2],
            velocity,
            self.separation_m,
            self.spec.lookahead_ms / 1000.0,
            present,
        )

    def _resolve(
        self, states: Array, velocity: Array, present: BoolArray, found: mvp.Conflicts | None
    ) -> BoolArray:
        """BlueSky's ``ConflictResolution.update``: a new resolution for every aircraft when
        there is any conflict (mvp.py's ``resolve``), then ``resumenav``. Returns the aircraft
        whose resolution ended."""
        n = len(self.names)
        if found is None:
            return np.zeros(n, dtype=bool)
        zone = self.separation_m * self.spec.margin
        if found.any:
            change = mvp.resolution_change(n, found, zone)
            heading, speed = mvp.commanded(velocity, states, change, self.spec.resolve)
            self.heading = heading
            self.speed = np.clip(speed, self.bounds.speed.low, self.bounds.speed.high)
        self.pairs |= found.matrix
        keep, had, keeps = mvp.still_resolving(
            self.pairs, states[:, :2], velocity, present, self.separation_m, self.spec.margin
        )
        was = self.resolving.copy()
        self.resolving = np.where(had, keeps, self.resolving)
        self.pairs = keep
        ended: BoolArray = was & ~self.resolving & present
        return ended

    def _commands(self, states: Array) -> tuple[Array, Array]:
        """The heading and speed to fly: the resolution's while resolving, else the bearing to
        the destination at the initial speed (BlueSky's autopilot after ``direct``)."""
        to = self.destinations - states[:, :2]
        bearing = np.arctan2(to[:, 0], to[:, 1])
        return (
            np.where(self.resolving, self.heading, bearing),
            np.where(self.resolving, self.speed, self.nominal),
        )

    def _status(self, present: BoolArray) -> str:
        if self.spec.kind is ReactiveKind.NONE:
            return "direct"
        return "resolving" if bool((self.resolving & present).any()) else "clear"

    def _new_conflicts(self, t_ms: int, found: mvp.Conflicts | None) -> list[Record]:
        """A ``conflict`` event for each pair in conflict now but not at the last step
        (BlueSky's ``confpairs_all``), with its closest approach as detected."""
        if found is None:
            return []
        now = found.matrix | found.matrix.T
        fresh = now & ~self.conflicts
        self.conflicts = now
        out: list[Record] = []
        for k in np.flatnonzero((found.own < found.intruder) & fresh[found.own, found.intruder]):
            i, j = int(found.own[k]), int(found.intruder[k])
            data = {
                "pair": [self.names[i], self.names[j]],
                "tcpa_s": float(found.tcpa_s[k]),
                "dcpa_m": float(found.dcpa_m[k]),
                "tlos_s": float(found.tlos_s[k]),
            }
            out.append(EventRecord(t_ms, EventKind.CONFLICT, (i, j), data))
        return out

    def _resumed(self, t_ms: int, ended: BoolArray) -> list[Record]:
        return [
            EventRecord(t_ms, EventKind.RESUME, (int(i),), {"aircraft": self.names[int(i)]})
            for i in np.flatnonzero(ended)
        ]
