"""The scenario's aircraft and areas as numpy arrays (SI), for the plant and the controllers."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from atcctl.model.scenario import Scenario

Array = NDArray[np.float64]


def initial_states(scenario: Scenario) -> Array:
    """(n, 4): x, y [m], speed [m/s], heading [rad] of every aircraft at the start."""
    return np.array(
        [[a.position.x, a.position.y, a.speed_mps, a.heading_rad] for a in scenario.aircraft],
        dtype=float,
    ).reshape(len(scenario.aircraft), 4)


def destinations(scenario: Scenario) -> Array:
    """(n, 2) [m]."""
    return np.array(
        [[a.destination.x, a.destination.y] for a in scenario.aircraft], dtype=float
    ).reshape(len(scenario.aircraft), 2)


def forbidden_areas(scenario: Scenario) -> tuple[Array, Array]:
    """Centres (m, 2) and radii (m,) [m]."""
    centers = np.array([[f.center.x, f.center.y] for f in scenario.forbidden], dtype=float).reshape(
        -1, 2
    )
    return centers, np.array([f.radius_m for f in scenario.forbidden], dtype=float)
