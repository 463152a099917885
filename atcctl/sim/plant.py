"""The plant: the "real" aircraft, integrated exactly at the scenario's step with the inputs held
since the last local (or single-level) solve. It is the ground truth of every metric
(docs/control.md, "Plant")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from atcctl.model import dynamics
from atcctl.model.arrays import destinations, initial_states
from atcctl.model.scenario import Scenario

Array = NDArray[np.float64]


@dataclass
class Plant:
    """All aircraft of the scenario; an aircraft that has arrived leaves (``active`` False)."""

    scenario: Scenario
    states: Array = field(init=False)
    inputs: Array = field(init=False)
    active: NDArray[np.bool_] = field(init=False)
    arrival_ms: list[int | None] = field(init=False)

    def __post_init__(self) -> None:
        n = len(self.scenario.aircraft)
        self.states = initial_states(self.scenario)
        self.inputs = np.zeros((n, 2))
        self.active = np.ones(n, dtype=bool)
        self.arrival_ms = [None] * n
        self.destinations = destinations(self.scenario)

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.scenario.aircraft]

    def active_indices(self) -> NDArray[np.int64]:
        return np.flatnonzero(self.active).astype(np.int64)

    def hold(self, index: int, inputs: Array) -> None:
        self.inputs[index] = inputs

    def step(self, dt_s: float) -> None:
        idx = self.active_indices()
        if idx.size:
            self.states[idx] = dynamics.step(self.states[idx], self.inputs[idx], dt_s)

    def check_arrivals(self, t_ms: int) -> list[int]:
        """Aircraft within the arrival radius of their destination leave; returns them."""
        gone: list[int] = []
        arrival_m = self.scenario.settings.arrival_m
        for i in self.active_indices().tolist():
            # In Python floats, as np.linalg.norm computes it: √(dx² + dy²), correctly rounded.
            dx = float(self.states[i, 0] - self.destinations[i, 0])
            dy = float(self.states[i, 1] - self.destinations[i, 1])
            if math.sqrt(dx * dx + dy * dy) <= arrival_m:
                self.active[i] = False
                self.arrival_ms[i] = t_ms
                gone.append(i)
        return gone
