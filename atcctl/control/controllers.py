"""The controllers: single-level (one layer) and bi-level (thesis Algorithm 1).

A controller turns plant observations into plans. It knows nothing of the scheduler or the log:
it offers its events (period, priority, callback) and each callback returns what it did (solve
records, plans, setpoints) for the runner to log. The runner also decides when each plan takes
effect (at once, or after its layer's delay: atcctl/sim/delivery.py): the plant then flies a
single-level or local plan, and a bi-level controller adopts a global one
(:meth:`BiLevelController.adopt`). docs/control.md ("Controllers") says what each does. A
period's independent problems (per aircraft, or per conflict cluster) may be solved on worker
processes (atcctl.control.pool); the warm
starts stay here, so the results are the same either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from atcctl.control.backends import DEFAULT_BACKEND
from atcctl.control.ocp import IntArray, Ocp, chord_minima, terminal_steps_for
from atcctl.control.ocp.geometry import go_around
from atcctl.control.pool import SolveJob, SolvePool
from atcctl.control.sqp import (
    FEASIBLE_M,
    SqpOptions,
    SqpResult,
    SqpStatus,
    give_way_start,
    initial_guess,
    shift,
    solve,
    summed,
)
from atcctl.model import dynamics
from atcctl.model.arrays import destinations, forbidden_areas
from atcctl.model.records import EventKind
from atcctl.model.scenario import (
    BiLevel,
    Controller,
    Layer,
    Reactive,
    Role,
    Scenario,
    SingleLevel,
    Target,
)

if TYPE_CHECKING:
    from atcctl.control.reactive import ReactiveController

Array = NDArray[np.float64]
Solved = tuple[SqpResult, Array, bool]  # the result, the plan to use, whether the solve failed
# solves of one problem at most, when each plan's own chords need larger pair minima
# (LayerSolver._solve_between)
BETWEEN_ROUNDS = 3


class PlantView(Protocol):
    """What a controller may see of the plant: the measured states, the inputs held now, and
    who is still flying. It holds no inputs itself: its plans reach the plant through the
    runner, when they take effect."""

    states: Array
    inputs: Array

    def active_indices(self) -> NDArray[np.int64]: ...


@dataclass(frozen=True)
class SolveRecord:
    t_ms: int
    layer: str
    role: Role
    aircraft: tuple[int, ...]
    result: SqpResult
    failed: bool  # the SQP gave no usable plan: the shifted previous plan was applied


@dataclass(frozen=True)
class PlanRecord:
    t_ms: int
    layer: str
    role: Role
    aircraft: tuple[int, ...]
    states: Array  # (n, N+1, 4)
    inputs: Array  # (n, N, 2)
    period_ms: int
    # a reactive controller's: the heading (rad) and speed (m/s) its inputs track, (n, 2)
    commands: Array | None = None


@dataclass(frozen=True)
class StepRecord:
    """One step of a reactive controller (atcctl/control/reactive.py) for the aircraft flying:
    what it found, and its compute (wall and CPU time of the calling thread, s), which the
    runner logs as a solve: detecting, resolving, and the whole step."""

    t_ms: int
    layer: str  # the controller's name
    role: Role
    aircraft: tuple[int, ...]
    status: str  # "clear", "resolving" (mvp), "direct" (none)
    detect_time: float
    resolve_time: float
    total_time: float
    detect_cpu_time: float
    resolve_cpu_time: float
    total_cpu_time: float


@dataclass(frozen=True)
class EventRecord:
    """Something a controller saw or did (an ``/atcctl/event``): MVP's conflicts and
    resumptions. ``data`` names the aircraft already."""

    t_ms: int
    kind: EventKind
    aircraft: tuple[int, ...]
    data: Mapping[str, Any]


@dataclass(frozen=True)
class SetpointRecord:
    t_ms: int
    aircraft: tuple[int, ...]
    times_ms: NDArray[np.int64]  # (K,)
    positions: Array  # (n, K, 2)
    radius_m: float


Record = SolveRecord | PlanRecord | SetpointRecord | StepRecord | EventRecord
EventCallback = Callable[[int, PlantView], list[Record]]


@dataclass(frozen=True)
class ControllerEvent:
    period_ms: int
    kind: str  # "global", "setpoint", "local"
    callback: EventCallback
    # the plant is sampled at each firing, also between its steps (a reactive controller's)
    samples_plant: bool = False


def _options(layer: Layer) -> SqpOptions:
    s = layer.sqp
    return SqpOptions(
        mode=s.mode,
        tolerance=s.tolerance,
        max_iterations=s.max_iterations,
        qp=s.qp or DEFAULT_BACKEND,
    )


@dataclass
class _Memory:
    inputs: Array  # (N, 2)
    costates: Array  # (N, 4)
    t_ms: int


@dataclass
class LayerSolver:
    """Solves one layer for groups of aircraft, warm-starting each aircraft from its own shifted
    previous plan; independent problems go to ``pool`` (atcctl.control.pool)."""

    layer: Layer
    scenario: Scenario
    memory: dict[int, _Memory] = field(default_factory=dict)
    pool: SolvePool = field(default_factory=SolvePool)
    # the minimum its separation keeps; None: the layer's own (Layer.sample_minimum_m). A
    # bi-level controller's global layer gets BiLevel.global_minimum_m.
    minimum_m: float | None = None
    # with it, each solve keeps this between the samples instead: per pair and sample, the
    # minimum its start plan's chords need (ocp.chord_minima), at most minimum_m, fixed for the
    # solve. A bi-level controller's global layer gets BiLevel.between_samples_m.
    between_m: float | None = None

    def __post_init__(self) -> None:
        self.centers, self.radii = forbidden_areas(self.scenario)
        self.options = _options(self.layer)
        if self.minimum_m is None:
            self.minimum_m = self.layer.sample_minimum_m(self.scenario.settings.separation_m)

    def ocp(
        self,
        x0: Array,
        u_prev: Array,
        targets: Array,
        setpoints: tuple[Array, Array, Array, Array] | None = None,
    ) -> Ocp:
        layer = self.layer
        n = x0.shape[0]
        extra: dict[str, Array | IntArray | None] = {
            "target_step": terminal_steps_for(
                x0, targets, layer.speed.high, layer.period_s, layer.horizon
            )
        }
        if setpoints is not None:
            sp_ac, sp_step, sp_center, sp_radius = setpoints
            extra |= {
                "sp_aircraft": sp_ac.astype(np.int64),
                "sp_step": sp_step.astype(np.int64),
                "sp_center": sp_center,
                "sp_radius": sp_radius,
            }
        return Ocp(
            horizon=layer.horizon,
            period_s=layer.period_s,
            method=layer.model,
            u_min=np.array([layer.accel.low, layer.turn.low]),
            u_max=np.array([layer.accel.high, layer.turn.high]),
            v_min=layer.speed.low,
            v_max=layer.speed.high,
            weights=layer.weights,
            x0=x0,
            targets=targets,
            u_prev=u_prev,
            centers=self.centers,
            radii=self.radii,
            separation_m=self.minimum_m if layer.separation and n > 1 else None,
            closest_approach=layer.closest_approach,
            **extra,  # type: ignore[arg-type]
        )

    def reachable(self, x0: Array, destinations: Array) -> Array:
        """The destinations as this layer aims at them: a go-around point straight ahead for
        an aircraft whose destination lies inside its tightest turn (geometry.go_around; the
        turn at the layer's lowest speed and smaller turn-rate bound)."""
        layer = self.layer
        rate = min(layer.turn.high, -layer.turn.low)
        radius = max(layer.speed.low, 0.0) / rate if rate > 0 else math.inf
        reach = 2.0 * max(layer.speed.high, 1.0) * layer.lookahead_ms / 1000.0
        return go_around(x0, destinations, radius, self.scenario.settings.arrival_m, reach)

    def _warm(self, group: Sequence[int], t_ms: int) -> tuple[Array | None, Array | None]:
        if not all(i in self.memory for i in group):
            return None, None
        guess, lam = [], []
        for i in group:
            m = self.memory[i]
            u, c = m.inputs, m.costates
            for _ in range(max(1, (t_ms - m.t_ms) // self.layer.period_ms)):
                u = shift(u[None])[0]
                c = shift(c[None])[0]
            guess.append(u)
            lam.append(c)
        return np.stack(guess), np.stack(lam)

    def _start(self, ocp: Ocp, guess: Array | None) -> Array | None:
        """The plan a solve starts from: the warm start, with the right of way's tie-break
        unless the layer turns it off (`right_of_way off`)."""
        return give_way_start(ocp, guess) if self.layer.right_of_way else guess

    def solve(self, t_ms: int, group: Sequence[int], ocp: Ocp) -> Solved:
        """The SQP result, the plan to use (n, N, 2) and whether the solve failed (then the plan
        is the shifted previous one, or straight flight when there is none). The problem's
        conflict clusters (separation on) are solved on the pool's processes, when it has more
        than one."""
        guess, lam = self._warm(group, t_ms)
        clusters = None if self.pool.serial else self.pool.solve_clusters
        start = self._start(ocp, guess)
        if self.between_m is not None and ocp.separation_m is not None:
            ocp, result = self._solve_between(ocp, start, lam, self.between_m)
        else:
            result = solve(ocp, start, self.options, lam, clusters)
        return self.settle(t_ms, group, ocp, guess, result)

    def _solve_between(
        self, ocp: Ocp, start: Array | None, lam: Array | None, between_m: float
    ) -> tuple[Ocp, SqpResult]:
        """A solve that keeps ``between_m`` between its samples: each pair's minimum at each
        sample from the chords of the start plan's relative motion (ocp.chord_minima; straight
        flight without a start), fixed for the solve so that the SQP's rows do not move between
        its iterations. A plan whose own chords need more where it is nearer than that (it
        turned a pair into a steeper crossing: phase III, 20 aircraft seed 7, 12 of 51 global
        plans came within 1.7 km of D_d between their samples) is solved again from itself
        with the larger minima, at most BETWEEN_ROUNDS times; the minima only grow, to
        ``separation_m`` at most. The problem posed last and its result, with every round's
        time and iterations."""
        assert ocp.separation_m is not None
        clusters = None if self.pool.serial else self.pool.solve_clusters
        plan = ocp.rollout(ocp.clip(start) if start is not None else initial_guess(ocp))
        minima = chord_minima(plan, between_m, ocp.separation_m)
        tried: list[SqpResult] = []
        while True:
            posed = replace(ocp, pair_minimum_m=minima)
            result = solve(posed, start, self.options, lam, clusters)
            tried.append(result)
            if result.status is SqpStatus.FAILED or len(tried) == BETWEEN_ROUNDS:
                break
            needed = np.maximum(minima, chord_minima(result.states, between_m, ocp.separation_m))
            short = needed - posed.pair_distances(result.states) > FEASIBLE_M
            if not np.any(short & (needed > minima)):
                break
            minima, start, lam = needed, result.inputs, result.costates
        # the time and iterations of every round; elastic as the last round was
        return posed, replace(summed(result, tried), elastic=result.elastic)

    def solve_from(self, ocp: Ocp, start: SqpResult) -> SqpResult:
        """A solve of ``ocp`` started from a result's plan and costates (no tie-break: the
        plan has chosen its sides), not remembered: :meth:`settle` keeps the one used."""
        clusters = None if self.pool.serial else self.pool.solve_clusters
        return solve(ocp, start.inputs, self.options, start.costates, clusters)

    def solve_groups(
        self, t_ms: int, groups: Sequence[Sequence[int]], ocps: Sequence[Ocp]
    ) -> list[Solved]:
        """:meth:`solve` for each of ``groups`` (disjoint: no aircraft in two), on the pool's
        processes when it has more than one and there is more than one group (one group: its
        conflict clusters are; with :attr:`between_m`, a layer with separation, one group). The
        warm starts are taken and kept here, so the results do not depend on which process
        solved what."""
        if self.pool.serial or len(groups) < 2 or self.between_m is not None:
            return [self.solve(t_ms, g, ocp) for g, ocp in zip(groups, ocps, strict=True)]
        starts = [self._warm(g, t_ms) for g in groups]
        jobs = [
            SolveJob(ocp, self._start(ocp, guess), lam)
            for ocp, (guess, lam) in zip(ocps, starts, strict=True)
        ]
        results = self.pool.solve_all(jobs, self.options)
        return [
            self.settle(t_ms, g, ocp, guess, result)
            for g, ocp, (guess, _), result in zip(groups, ocps, starts, results, strict=True)
        ]

    def settle(
        self, t_ms: int, group: Sequence[int], ocp: Ocp, guess: Array | None, result: SqpResult
    ) -> Solved:
        """A solve's outcome: its plan remembered as the next warm start, or the fallback."""
        failed = result.status is SqpStatus.FAILED
        if failed:
            fallback = guess if guess is not None else ocp.clip(np.zeros_like(result.inputs))
            return result, fallback, True
        for row, i in enumerate(group):
            self.memory[i] = _Memory(result.inputs[row], result.costates[row], t_ms)
        return result, result.inputs, False


def _solve_groups(
    solver: LayerSolver,
    t_ms: int,
    groups: Sequence[Sequence[int]],
    ocps: Sequence[Ocp],
) -> list[Record]:
    """Solve the groups (on the solver's pool, atcctl.control.pool), and say what was done:
    each group's solve and its plan to fly, group after group. A group's problem reads only its
    own aircraft's states and held inputs, and no plan takes effect before the callback has
    returned (the runner delivers them), so this is what solving group by group gives."""
    records: list[Record] = []
    solved = solver.solve_groups(t_ms, groups, ocps)
    for group, ocp, outcome in zip(groups, ocps, solved, strict=True):
        records += _group_records(solver, t_ms, group, ocp, outcome)
    return records


def _group_records(
    solver: LayerSolver, t_ms: int, group: Sequence[int], ocp: Ocp, outcome: Solved
) -> list[Record]:
    """One group's solve and the plan to fly."""
    result, plan, failed = outcome
    layer = solver.layer
    states = ocp.rollout(plan) if failed else result.states
    return [
        SolveRecord(t_ms, layer.name, layer.role, tuple(group), result, failed),
        PlanRecord(t_ms, layer.name, layer.role, tuple(group), states, plan, layer.period_ms),
    ]


def _u_prev(plant: PlantView, group: Sequence[int]) -> Array:
    return np.asarray(plant.inputs[list(group)], dtype=float).reshape(len(group), 2)


@dataclass
class SingleLevelController:
    spec: SingleLevel
    scenario: Scenario
    pool: SolvePool = field(default_factory=SolvePool)  # for the independent solves

    def __post_init__(self) -> None:
        self.solver = LayerSolver(self.spec.layer, self.scenario, pool=self.pool)
        self.destinations = destinations(self.scenario)

    def events(self) -> list[ControllerEvent]:
        return [ControllerEvent(self.spec.layer.period_ms, "local", self.on_solve)]

    def on_solve(self, t_ms: int, plant: PlantView) -> list[Record]:
        idx = [int(i) for i in plant.active_indices()]
        groups = [g for g in ([idx] if self.spec.layer.separation else [[i] for i in idx]) if g]
        ocps = [
            self.solver.ocp(
                plant.states[g].copy(),
                _u_prev(plant, g),
                self.solver.reachable(plant.states[g], self.destinations[g]),
            )
            for g in groups
        ]
        return _solve_groups(self.solver, t_ms, groups, ocps)


@dataclass
class _Setpoints:
    times_ms: NDArray[np.int64]  # (K,) absolute
    positions: Array  # (K, 2)


@dataclass
class BiLevelController:
    """Thesis Algorithm 1: the global layer for all aircraft every c_r; its plan rolled out into
    setpoints every c_s; each aircraft's local layer every c_d, alone (or all together with local
    separation on), constrained by its next `count` setpoints."""

    spec: BiLevel
    scenario: Scenario
    setpoints: dict[int, _Setpoints] = field(default_factory=dict)
    predicted: dict[int, tuple[int, Array]] = field(default_factory=dict)  # t → next global x0
    pool: SolvePool = field(default_factory=SolvePool)  # for the independent solves

    def __post_init__(self) -> None:
        self.global_solver = LayerSolver(
            self.spec.global_layer,
            self.scenario,
            pool=self.pool,
            minimum_m=self.spec.global_minimum_m(self.scenario.settings.separation_m),
            between_m=self.spec.between_samples_m(self.scenario.settings.separation_m),
        )
        self.local_solver = LayerSolver(self.spec.local_layer, self.scenario, pool=self.pool)
        self.destinations = destinations(self.scenario)

    def events(self) -> list[ControllerEvent]:
        sp = self.spec
        return [
            ControllerEvent(sp.global_layer.period_ms, "global", self.on_global),
            ControllerEvent(sp.setpoints.every_ms, "setpoint", self.on_setpoint),
            ControllerEvent(sp.local_layer.period_ms, "local", self.on_local),
        ]

    def _global_start(self, t_ms: int, i: int, plant: PlantView) -> Array:
        """Feedback on: the measured state. Off: the global layer's own prediction for now
        (its plan's first step), when it has one for this instant and the aircraft is within
        the setpoint radius of it; else the measured state. Farther, the local layer did not
        keep the aircraft in its circle, and a prediction it is not at is no start: at a fixed
        speed the lag behind it never closes, every later setpoint is out of reach, and the
        global plan keeps apart where the aircraft are not (phase III: up to 14 km). Only with
        separation on at both levels (BiLevel.separation_on_both); else the prediction."""
        predicted = self.predicted.get(i)
        measured = np.asarray(plant.states[i], dtype=float)
        if not self.spec.setpoints.feedback and predicted is not None and predicted[0] == t_ms:
            drift = float(np.linalg.norm(measured[:2] - predicted[1][:2]))
            if drift <= self.spec.setpoints.radius_m or not self.spec.separation_on_both:
                return predicted[1]
        return measured

    def on_global(self, t_ms: int, plant: PlantView) -> list[Record]:
        group = [int(i) for i in plant.active_indices()]
        if not group:
            return []
        layer = self.spec.global_layer
        x0 = np.stack([self._global_start(t_ms, i, plant) for i in group])
        targets = self.global_solver.reachable(x0, self.destinations[group])
        ocp = self.global_solver.ocp(x0, _u_prev(plant, group), targets)
        result, plan, failed = self.global_solver.solve(t_ms, group, ocp)
        states = ocp.rollout(plan)
        return [
            SolveRecord(t_ms, layer.name, layer.role, tuple(group), result, failed),
            PlanRecord(t_ms, layer.name, layer.role, tuple(group), states, plan, layer.period_ms),
        ]

    def adopt(self, plan: PlanRecord) -> None:
        """A global plan takes effect: its setpoints, rolled out from the state it was computed
        from, and its prediction for the next global solve are the ones in force."""
        times, positions = self._rollout_setpoints(plan.t_ms, plan.states[:, 0], plan.inputs)
        for row, i in enumerate(plan.aircraft):
            self.setpoints[i] = _Setpoints(times, positions[row])
            self.predicted[i] = (plan.t_ms + plan.period_ms, plan.states[row, 1])

    def _rollout_setpoints(
        self, t_ms: int, x0: Array, plan: Array
    ) -> tuple[NDArray[np.int64], Array]:
        """Eqs. 15-16: the global plan, rolled out with the global layer's own model at the
        setpoint spacing c_s, each sub-step holding the global input of its period."""
        layer = self.spec.global_layer
        every = self.spec.setpoints.every_ms
        per_period = layer.period_ms // every
        held = np.repeat(plan, per_period, axis=1)  # (n, N_r·c_r/c_s, 2)
        states = dynamics.rollout(x0, held, every / 1000.0, layer.model)
        times = t_ms + every * np.arange(1, held.shape[1] + 1, dtype=np.int64)
        return times, states[:, 1:, :2]

    def on_setpoint(self, t_ms: int, plant: PlantView) -> list[Record]:
        """The setpoint counter advances: record the setpoints now in force."""
        group = [int(i) for i in plant.active_indices() if int(i) in self.setpoints]
        if not group:
            return []
        count = self.spec.setpoints.count
        ahead = [self._ahead(i, t_ms, count + 1) for i in group]
        k = min(len(a[0]) for a in ahead)
        if k == 0:
            return []
        return [
            SetpointRecord(
                t_ms,
                tuple(group),
                ahead[0][0][:k],
                np.stack([a[1][:k] for a in ahead]),
                self.spec.setpoints.radius_m,
            )
        ]

    def _ahead(self, i: int, t_ms: int, count: int) -> tuple[NDArray[np.int64], Array]:
        sp = self.setpoints[i]
        later = np.flatnonzero(sp.times_ms > t_ms)[:count]
        return sp.times_ms[later], sp.positions[later]

    def on_local(self, t_ms: int, plant: PlantView) -> list[Record]:
        idx = [int(i) for i in plant.active_indices()]
        layer = self.spec.local_layer
        groups = [g for g in ([idx] if layer.separation else [[i] for i in idx]) if g]
        ocps = []
        for group in groups:
            x0 = plant.states[group].copy()
            ocps.append(
                self.local_solver.ocp(
                    x0,
                    _u_prev(plant, group),
                    self._targets(t_ms, group, x0),
                    self._constraints(t_ms, group),
                )
            )
        if not self.spec.separation_on_both:
            return _solve_groups(self.local_solver, t_ms, groups, ocps)
        (group,), (ocp,) = groups, ocps
        outcome = self._separation_first(
            t_ms, group, ocp, self.local_solver.solve(t_ms, group, ocp)
        )
        return _group_records(self.local_solver, t_ms, group, ocp, outcome)

    def _separation_first(self, t_ms: int, group: Sequence[int], ocp: Ocp, first: Solved) -> Solved:
        """Separation before the setpoints: when the local plan breaks a pair's separation, the
        aircraft of the broken pairs are solved again without their setpoint circles, from that
        plan, while that lowers the worst separation violation (elastic mode prices every row
        alike, and traded the separation for the circles). Those aircraft leave their circles;
        the next global solve starts them from where they are (:meth:`_global_start`)."""
        best, _, failed = first
        tried = [best]
        dropped = np.zeros(ocp.n_aircraft, dtype=bool)
        has_circles = np.isin(np.arange(ocp.n_aircraft), ocp.sp_aircraft)
        i, j = np.triu_indices(ocp.n_aircraft, 1)
        while not failed:
            terms = ocp.violation_terms(best.states)
            broken = terms.get("separation", np.zeros((0, 0))).max(axis=1, initial=0.0) > FEASIBLE_M
            involved = np.zeros_like(dropped)
            involved[i[broken]] = involved[j[broken]] = True
            if not (involved & ~dropped & has_circles).any():
                break
            dropped |= involved
            keep = ~dropped[ocp.sp_aircraft]
            relaxed = replace(
                ocp,
                sp_aircraft=ocp.sp_aircraft[keep],
                sp_step=ocp.sp_step[keep],
                sp_center=ocp.sp_center[keep],
                sp_radius=ocp.sp_radius[keep],
            )
            trial = self.local_solver.solve_from(relaxed, best)
            tried.append(trial)
            if not trial.ok or _separation_violation(ocp, trial) >= _separation_violation(
                ocp, best
            ):
                break
            best = trial
        if len(tried) == 1:
            return first
        total = replace(
            summed(best, tried),
            violation=ocp.violation(best.states),  # the dropped circles count
            elastic=True,
        )
        return self.local_solver.settle(t_ms, group, ocp, None, total)

    def _targets(self, t_ms: int, group: Sequence[int], x0: Array) -> Array:
        """`target final`: the destination; `target next`: setpoint count+1 (the thesis's
        intermediate dynamic destination), or the destination when the plan has none — or
        when the destination itself is within the local look-ahead: the global plan's points
        past its own terminal step carry no cost, and aiming at them made aircraft pass their
        destination just outside the arrival radius and fly on."""
        destinations = self.destinations[list(group)]
        targets = self.local_solver.reachable(x0, destinations).copy()
        if self.spec.setpoints.target is Target.NEXT:
            count = self.spec.setpoints.count
            local = self.spec.local_layer
            reach = np.maximum(local.speed.high, x0[:, 2]) * local.lookahead_ms / 1000.0
            near = np.linalg.norm(x0[:, :2] - destinations, axis=1) <= reach
            for row, i in enumerate(group):
                if i in self.setpoints and not near[row]:
                    times, positions = self._ahead(i, t_ms, count + 1)
                    if len(times) == count + 1:
                        targets[row] = positions[count]
        return targets

    def _constraints(
        self, t_ms: int, group: Sequence[int]
    ) -> tuple[Array, Array, Array, Array] | None:
        """The next `count` setpoints of each aircraft as circles at the local steps that
        coincide with them in time (eqs. 23-26)."""
        sp = self.spec.setpoints
        c_d = self.spec.local_layer.period_ms
        horizon = self.spec.local_layer.horizon
        rows, steps, centers = [], [], []
        for row, i in enumerate(group):
            if i not in self.setpoints:
                continue
            times, positions = self._ahead(i, t_ms, sp.count)
            for t_s, pos in zip(times, positions, strict=True):
                k, rem = divmod(int(t_s) - t_ms, c_d)
                if rem == 0 and 1 <= k <= horizon:
                    rows.append(row)
                    steps.append(k)
                    centers.append(pos)
        if not rows:
            return None
        return (
            np.array(rows),
            np.array(steps),
            np.array(centers).reshape(-1, 2),
            np.full(len(rows), sp.radius_m),
        )


def _separation_violation(ocp: Ocp, result: SqpResult) -> float:
    """The worst separation violation of a result's plan (m)."""
    sep = ocp.violation_terms(result.states).get("separation")
    return float(sep.max()) if sep is not None and sep.size else 0.0


def build_controller(
    spec: Controller, scenario: Scenario, pool: SolvePool | None = None
) -> SingleLevelController | BiLevelController | ReactiveController:
    """The controller for ``spec``; its independent solves go to ``pool`` (default: solved in
    this process). A reactive controller solves nothing and needs no pool."""
    if isinstance(spec, Reactive):
        # imported here: atcctl.control.reactive builds on this module's records
        from atcctl.control.reactive import ReactiveController

        return ReactiveController(spec, scenario)
    pool = pool if pool is not None else SolvePool()
    if isinstance(spec, SingleLevel):
        return SingleLevelController(spec, scenario, pool)
    return BiLevelController(spec, scenario, pool=pool)
