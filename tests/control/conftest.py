"""Builders of small OCPs for the control tests, and the checks every SQP result must pass."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from atcctl.control.ocp import Ocp
from atcctl.control.sqp import SqpResult
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, Weights
from atcctl.units import DEG

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

KM = 1000.0
EAST = math.pi / 2.0
WEST = -math.pi / 2.0
ONLY_DESTINATION = Weights(destination=1.0)


def make_ocp(
    x0: npt.ArrayLike,
    targets: npt.ArrayLike,
    *,
    horizon: int = 10,
    period_s: float = 30.0,
    accel: float = 0.1,
    turn_deg: float = 0.5,
    v_min: float = 180.0,
    v_max: float = 200.0,
    weights: Weights = ONLY_DESTINATION,
    u_prev: npt.ArrayLike | None = None,
    method: Discretization = Discretization.EXACT,
    centers: npt.ArrayLike | None = None,
    radii: npt.ArrayLike | None = None,
    separation_m: float | None = None,
    setpoints: list[tuple[int, int, tuple[float, float], float]] | None = None,
) -> Ocp:
    """An OCP with symmetric input bounds ±accel [m/s²], ±turn_deg [deg/s]; ``setpoints`` are
    (aircraft, step, centre, radius)."""
    start = np.atleast_2d(np.asarray(x0, dtype=np.float64))
    n = start.shape[0]
    sp = setpoints or []
    return Ocp(
        horizon=horizon,
        period_s=period_s,
        method=method,
        u_min=np.array([-accel, -turn_deg * DEG]),
        u_max=np.array([accel, turn_deg * DEG]),
        v_min=v_min,
        v_max=v_max,
        weights=weights,
        x0=start,
        targets=np.atleast_2d(np.asarray(targets, dtype=np.float64)),
        u_prev=np.zeros((n, 2)) if u_prev is None else np.atleast_2d(np.asarray(u_prev, float)),
        centers=np.zeros((0, 2)) if centers is None else np.atleast_2d(np.asarray(centers, float)),
        radii=np.zeros(0) if radii is None else np.atleast_1d(np.asarray(radii, dtype=float)),
        separation_m=separation_m,
        sp_aircraft=np.array([s[0] for s in sp], dtype=np.int64),
        sp_step=np.array([s[1] for s in sp], dtype=np.int64),
        sp_center=np.array([s[2] for s in sp], dtype=np.float64).reshape(len(sp), 2),
        sp_radius=np.array([s[3] for s in sp], dtype=np.float64),
    )


def assert_flyable(ocp: Ocp, result: SqpResult) -> None:
    """What every returned plan satisfies, whatever its status: the states are the rollout of
    the inputs with the layer's own model, the inputs are within their bounds, the numbers are
    finite and the reported objective and violation are those of the plan."""
    n, big_n = ocp.n_aircraft, ocp.horizon
    assert result.inputs.shape == (n, big_n, 2)
    assert result.states.shape == (n, big_n + 1, 4)
    assert np.all(np.isfinite(result.inputs)) and np.all(np.isfinite(result.states))
    assert np.all(result.inputs >= ocp.u_min) and np.all(result.inputs <= ocp.u_max)
    expected_states = dynamics.rollout(ocp.x0, result.inputs, ocp.period_s, ocp.method)
    np.testing.assert_allclose(result.states, expected_states, rtol=0.0, atol=1e-9)
    assert result.objective == ocp.cost(result.inputs, result.states)
    assert result.violation == ocp.violation(result.states)


def distances(points: FloatArray, center: npt.ArrayLike) -> FloatArray:
    """‖p − c‖ over the last axis."""
    d: FloatArray = np.linalg.norm(points - np.asarray(center, dtype=np.float64), axis=-1)
    return d
