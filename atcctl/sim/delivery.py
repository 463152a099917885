"""When plans take effect: at once, or after their layer's delay (docs/control.md, "Compute delay").

A solve returns its plan; this is where the plan reaches the plant (a single-level or local
layer's: the aircraft fly it) or the controller (a global layer's: its setpoints come into force,
:meth:`BiLevelController.adopt`). With `delay off` that is at once, the thesis's assumption that
solves take no time, and an aircraft flies the first input of each plan until the next.

With a delay D (fixed, or the solve's measured CPU time), a plan computed from the state at t
takes effect at t + D, an event on the scheduler. Until then the aircraft fly the plan they
have, on its own time grid: the input it planned for [t' + k·c, t' + (k+1)·c) during that
interval (its last input past its end), so a delayed layer's aircraft switch inputs at the
period instants too. A plan that would take effect after the layer's next solve has started, at
t + c, is discarded there (``late``), and the aircraft keep flying what they had.

A flying plan that takes effect between two plant steps asks the runner to sample the plant at
that instant too (``split``), so that the inputs change at exactly t + D.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atcctl.control.controllers import (
    BiLevelController,
    PlanRecord,
    SingleLevelController,
    SolveRecord,
)
from atcctl.control.reactive import ReactiveController
from atcctl.model.resolve import flying_layer
from atcctl.model.scenario import Controller, DelayMode, Layer, Role
from atcctl.sim.plant import Plant
from atcctl.sim.scheduler import Priority, Scheduler

Array = NDArray[np.float64]


def delay_ms(layer: Layer, solve: SolveRecord) -> int:
    """How long after the instant it was computed from the plan of ``solve`` takes effect: the
    layer's fixed delay, or the solve's CPU time (SqpResult.total_cpu_time, the figure `compare`
    reports) rounded up to the millisecond."""
    delay = layer.delay
    if delay.mode is DelayMode.FIXED and delay.fixed_ms is not None:
        return delay.fixed_ms
    if delay.mode is DelayMode.MEASURED:
        cpu_s = solve.result.total_cpu_time
        return max(0, math.ceil(cpu_s * 1000.0)) if math.isfinite(cpu_s) else 0
    return 0


@dataclass(frozen=True)
class LatePlan:
    """A plan discarded at ``t_ms``, its layer's next solve, before which it did not arrive."""

    t_ms: int
    layer: str
    aircraft: tuple[int, ...]  # those still flying
    computed_ms: int
    would_arrive_ms: int

    def data(self, names: Sequence[str]) -> dict[str, Any]:
        """The ``late_plan`` event's fields (docs/LOG.md)."""
        return {
            "layer": self.layer,
            "aircraft": [names[i] for i in self.aircraft],
            "computed_ms": self.computed_ms,
            "would_arrive_ms": self.would_arrive_ms,
        }


@dataclass(frozen=True)
class _Flown:
    """One aircraft's inputs (N, 2) of a plan computed at ``t_ms``, one per period."""

    t_ms: int
    period_ms: int
    inputs: Array

    def input_at(self, t_ms: int) -> Array:
        k = min((t_ms - self.t_ms) // self.period_ms, len(self.inputs) - 1)
        return np.asarray(self.inputs[k])


@dataclass
class Splits:
    """The plant's samples between its steps: the instants at which a delayed plan takes
    effect, still ahead of the plant. Each cuts the step it falls in, so that the plant flies
    the old inputs to it and the new ones from it."""

    step_ms: int
    at_ms: int = 0  # the instant the plant's states are at
    ahead: list[int] = field(default_factory=list)  # a heap

    def add(self, t_ms: int) -> bool:
        """Whether ``t_ms`` is a new sample: off the step grid, and not behind the plant (a plan
        of a solve between plant steps, whose period is not a multiple of the step, can fall
        there: it takes effect at the plant's next sample, as such a solve's plan does)."""
        if t_ms % self.step_ms == 0 or t_ms < self.at_ms or t_ms in self.ahead:
            return False
        heapq.heappush(self.ahead, t_ms)
        return True

    def next_sample(self, t_ms: int) -> int:
        """The plant's next sample after its sample at ``t_ms``: the next step, or a split
        before it. The plant is integrated to it."""
        until = (t_ms // self.step_ms + 1) * self.step_ms
        while self.ahead and self.ahead[0] <= t_ms:
            heapq.heappop(self.ahead)
        if self.ahead and self.ahead[0] < until:
            until = self.ahead[0]
        self.at_ms = until
        return until


@dataclass
class Delivery:
    """Every plan of one run's controller, from its solve to the instant it takes effect."""

    scheduler: Scheduler
    plant: Plant
    controller: SingleLevelController | BiLevelController | ReactiveController
    spec: Controller
    end_ms: int  # no plan takes effect at or after the end: no solve runs there either
    split: Callable[[int], None]  # a flying plan takes effect at this instant
    late: Callable[[LatePlan], None]
    flown: dict[int, _Flown] = field(default_factory=dict)  # by aircraft, with a delay only

    def __post_init__(self) -> None:
        self.layers = {(layer.name, layer.role): layer for layer in self.spec.layers}
        flying = flying_layer(self.spec)  # None: a reactive controller's plans, at once
        if flying is not None and not flying.delay.off:  # flown from one period to the next
            self.scheduler.every(
                flying.period_ms,
                Priority.DELIVERY,
                self._next_step,
                start_ms=flying.period_ms,
                name="plan step",
            )

    def submit(self, plan: PlanRecord, solve: SolveRecord | None) -> int | None:
        """Deliver ``plan`` now, or schedule it; how long after ``plan.t_ms`` it takes effect,
        None when it never will (it arrives after the layer's next solve has started, or after
        the end)."""
        layer = self.layers.get((plan.layer, plan.role))
        delay = 0 if solve is None or layer is None else delay_ms(layer, solve)
        at = plan.t_ms + delay
        if layer is None or delay == 0:
            self._take_effect(plan, layer, at)
            return 0
        next_solve = plan.t_ms + layer.period_ms
        if at > next_solve:
            if next_solve < self.end_ms:
                self.scheduler.at(
                    next_solve,
                    Priority.DELIVERY,
                    lambda t_ms: self._discard(plan, at, t_ms),
                    name="late plan",
                )
            return None
        if at >= self.end_ms:
            return None
        self.scheduler.at(
            at, Priority.DELIVERY, lambda t_ms: self._take_effect(plan, layer, t_ms), name="plan"
        )
        if plan.role is not Role.GLOBAL:
            self.split(at)
        return delay

    def _take_effect(self, plan: PlanRecord, layer: Layer | None, t_ms: int) -> None:
        """``layer`` None: a reactive controller's plan, flown at once (it has no delay)."""
        if plan.role is Role.GLOBAL:
            assert isinstance(self.controller, BiLevelController)
            self.controller.adopt(plan)
            return
        for row, i in enumerate(plan.aircraft):
            if not self.plant.active[i]:
                continue
            if layer is None or layer.delay.off:
                self.plant.hold(i, plan.inputs[row, 0])
            else:
                self.flown[i] = _Flown(plan.t_ms, plan.period_ms, plan.inputs[row])
                self.plant.hold(i, self.flown[i].input_at(t_ms))

    def _next_step(self, t_ms: int) -> None:
        """A period instant: each aircraft flies its plan's input for the period that begins."""
        for i, flown in self.flown.items():
            if self.plant.active[i]:
                self.plant.hold(i, flown.input_at(t_ms))

    def _discard(self, plan: PlanRecord, would_arrive_ms: int, t_ms: int) -> None:
        flying = tuple(i for i in plan.aircraft if self.plant.active[i])
        if flying:
            self.late(LatePlan(t_ms, plan.layer, flying, plan.t_ms, would_arrive_ms))
