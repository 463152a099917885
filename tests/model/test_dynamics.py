"""Tests for atcctl.model.dynamics: exact and Euler steps, derivatives, rollout, continuous path."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from atcctl.model import dynamics
from atcctl.model.dynamics import (
    position_at,
    rollout,
    step,
    step_hessian_weighted,
    step_jacobians,
)
from atcctl.model.scenario import Discretization

FloatArray = npt.NDArray[np.float64]
METHODS = [Discretization.EXACT, Discretization.EULER]


def rk4(
    states: FloatArray,
    inputs: FloatArray,
    h: float,
    wind: tuple[float, float] = (0.0, 0.0),
    substeps: int = 4000,
) -> FloatArray:
    """Reference: classical RK4 on the continuous model with the inputs held constant."""
    alpha, beta = inputs[..., 0], inputs[..., 1]

    def rhs(s: FloatArray) -> FloatArray:
        v, phi = s[..., 2], s[..., 3]
        return np.stack(
            [v * np.sin(phi) + wind[0], v * np.cos(phi) + wind[1], alpha, beta], axis=-1
        )

    dt = h / substeps
    s = states.astype(np.float64).copy()
    for _ in range(substeps):
        k1 = rhs(s)
        k2 = rhs(s + 0.5 * dt * k1)
        k3 = rhs(s + 0.5 * dt * k2)
        k4 = rhs(s + dt * k3)
        s = s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return s


def textbook_exact(states: FloatArray, inputs: FloatArray, h: float) -> FloatArray:
    """The closed form by integration by parts, written plainly; only valid away from β = 0."""
    x, y, v, phi = (states[..., i] for i in range(4))
    a, b = inputs[..., 0], inputs[..., 1]

    def prim_x(t: float) -> FloatArray:
        return -(v + a * t) * np.cos(phi + b * t) / b + a * np.sin(phi + b * t) / b**2

    def prim_y(t: float) -> FloatArray:
        return (v + a * t) * np.sin(phi + b * t) / b + a * np.cos(phi + b * t) / b**2

    return np.stack(
        [x + prim_x(h) - prim_x(0.0), y + prim_y(h) - prim_y(0.0), v + a * h, phi + b * h], axis=-1
    )


def random_points(rng: np.random.Generator, n: int) -> tuple[FloatArray, FloatArray]:
    states = np.column_stack(
        [
            rng.uniform(-1e3, 1e3, n),
            rng.uniform(-1e3, 1e3, n),
            rng.uniform(100.0, 260.0, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )
    inputs = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-0.1, 0.1, n)])
    return states, inputs


# --- straight flight and turns ---------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_straight_flight_moves_v_h_along_heading(method: Discretization) -> None:
    states = np.array([[0.0, 0.0, 200.0, math.pi / 2], [10.0, 20.0, 200.0, 0.0]])
    nxt = step(states, np.zeros((2, 2)), 10.0, method)
    # Heading 90° is east (+x), heading 0° is north (+y).
    np.testing.assert_allclose(nxt[0], [2000.0, 0.0, 200.0, math.pi / 2], atol=1e-9)
    np.testing.assert_allclose(nxt[1], [10.0, 2020.0, 200.0, 0.0], atol=1e-9)


def test_wind_adds_its_drift() -> None:
    state = np.array([0.0, 0.0, 200.0, 0.0])
    nxt = step(state, np.array([0.0, 0.01]), 60.0, wind=(5.0, -3.0))
    still = step(state, np.array([0.0, 0.01]), 60.0)
    np.testing.assert_allclose(nxt[:2] - still[:2], [300.0, -180.0], atol=1e-9)


@pytest.mark.parametrize("beta", [0.01, -0.004])
def test_constant_turn_traces_circular_arc(beta: float) -> None:
    x0, y0, v, phi0, h = 1000.0, -500.0, 220.0, 0.7, 120.0
    radius = v / abs(beta)
    # Unit vector from the aircraft to the turn centre: to the right (clockwise turn) for β > 0.
    side = math.copysign(1.0, beta)
    normal = side * np.array([math.cos(phi0), -math.sin(phi0)])
    centre = np.array([x0, y0]) + radius * normal

    state = np.array([x0, y0, v, phi0])
    inputs = np.array([0.0, beta])
    nxt = step(state, inputs, h)

    phi1 = phi0 + beta * h
    endpoint = centre - radius * side * np.array([math.cos(phi1), -math.sin(phi1)])
    np.testing.assert_allclose(nxt[:2], endpoint, rtol=0, atol=1e-8)
    np.testing.assert_allclose(nxt[2:], [v, phi1], atol=1e-12)

    times = np.linspace(0.0, h, 13)
    path = position_at(state, inputs, times)
    np.testing.assert_allclose(np.linalg.norm(path - centre, axis=-1), radius, rtol=1e-13)


# --- accuracy of the exact step --------------------------------------------------------------


def test_exact_step_matches_fine_rk4() -> None:
    rng = np.random.default_rng(1)
    states, inputs = random_points(rng, 64)
    h, wind = 60.0, (4.0, -7.0)
    np.testing.assert_allclose(
        step(states, inputs, h, wind=wind), rk4(states, inputs, h, wind), rtol=0, atol=1e-6
    )


def test_exact_step_agrees_with_textbook_formula_across_series_switch() -> None:
    # The implementation switches from a series to a closed form at |β·h| = 1; on both sides and
    # far beyond 2π it must agree with the plain integration-by-parts formula.
    h = 30.0
    thetas = np.array([-1.0 - 1e-9, -1.0 + 1e-9, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 0.3, 2.0, 7.0, 40.0])
    n = thetas.size
    states = np.column_stack(
        [np.zeros(n), np.zeros(n), np.full(n, 230.0), np.linspace(-3.0, 3.0, n)]
    )
    inputs = np.column_stack([np.full(n, 0.8), thetas / h])
    np.testing.assert_allclose(
        step(states, inputs, h), textbook_exact(states, inputs, h), rtol=1e-12, atol=1e-9
    )


def test_small_turn_rates_are_smooth_and_accurate() -> None:
    h = 60.0
    state = np.array([0.0, 0.0, 210.0, 0.4])
    alpha = 0.6
    # β = 0 exactly: constant heading, v h + α h²/2 along it.
    straight = step(state, np.array([alpha, 0.0]), h)
    along = 210.0 * h + 0.5 * alpha * h**2
    np.testing.assert_allclose(
        straight[:2], [along * math.sin(0.4), along * math.cos(0.4)], rtol=1e-15, atol=1e-9
    )

    _, _, b0 = step_jacobians(state, np.array([alpha, 0.0]), h)
    curv = np.array(
        [
            step_hessian_weighted(state, np.array([alpha, 0.0]), h, Discretization.EXACT, e)[5, 5]
            for e in np.eye(4)
        ]
    )
    for beta in [1e-12, 1e-8, 1e-5, 1e-3]:
        inputs = np.array([alpha, beta])
        nxt = step(state, inputs, h)
        np.testing.assert_allclose(nxt, rk4(state, inputs, h, substeps=2000), rtol=0, atol=1e-6)
        # Second-order Taylor expansion about β = 0: the remainder is O(β³ v h⁴), so any jump,
        # 1/β round-off or wrong branch would show up far above this bound.
        remainder = nxt - straight - beta * b0[:, 1] - 0.5 * beta**2 * curv
        assert np.all(np.abs(remainder) <= 1e-9 + beta**3 * 210.0 * h**4)


# --- derivatives -----------------------------------------------------------------------------

# Per-variable finite-difference steps for (x, y, v, φ, α, β): small where the function curves.
FD_STEPS = np.array([1e-2, 1e-2, 1e-3, 1e-6, 1e-4, 1e-7])


def derivative_points() -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(7)
    states, inputs = random_points(rng, 12)
    inputs[:4, 1] = [0.0, 1e-11, -1e-7, 1.0 / 30.0]  # β = 0, ≈ 0, and at the series switch
    return states, inputs


def central_difference_jacobian(
    states: FloatArray, inputs: FloatArray, h: float, method: Discretization
) -> FloatArray:
    z = np.concatenate([states, inputs], axis=-1)
    columns = []
    for j, eps in enumerate(FD_STEPS):
        dz = np.zeros(6)
        dz[j] = eps
        plus = step((z + dz)[..., :4], (z + dz)[..., 4:], h, method)
        minus = step((z - dz)[..., :4], (z - dz)[..., 4:], h, method)
        columns.append((plus - minus) / (2 * eps))
    return np.stack(columns, axis=-1)


@pytest.mark.parametrize("method", METHODS)
def test_jacobians_match_central_differences(method: Discretization) -> None:
    states, inputs = derivative_points()
    h = 30.0
    nxt, a_mat, b_mat = step_jacobians(states, inputs, h, method, wind=(3.0, 1.0))
    np.testing.assert_allclose(nxt, step(states, inputs, h, method, wind=(3.0, 1.0)), atol=1e-9)
    assert a_mat.shape == (12, 4, 4)
    assert b_mat.shape == (12, 4, 2)
    fd = central_difference_jacobian(states, inputs, h, method)
    np.testing.assert_allclose(a_mat, fd[..., :4], rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(b_mat, fd[..., 4:], rtol=1e-7, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_weighted_hessian_matches_differences_of_weighted_jacobian(method: Discretization) -> None:
    states, inputs = derivative_points()
    h = 30.0
    lam = np.random.default_rng(3).normal(size=(12, 4))

    def weighted_gradient(z: FloatArray) -> FloatArray:
        _, a_mat, b_mat = step_jacobians(z[..., :4], z[..., 4:], h, method)
        jac = np.concatenate([a_mat, b_mat], axis=-1)
        gradient: FloatArray = np.einsum("...i,...ij->...j", lam, jac)
        return gradient

    z = np.concatenate([states, inputs], axis=-1)
    columns = []
    for j, eps in enumerate(FD_STEPS):
        dz = np.zeros(6)
        dz[j] = eps
        columns.append((weighted_gradient(z + dz) - weighted_gradient(z - dz)) / (2 * eps))
    fd = np.stack(columns, axis=-1)

    hess = step_hessian_weighted(states, inputs, h, method, lam)
    assert hess.shape == (12, 6, 6)
    np.testing.assert_array_equal(hess, np.swapaxes(hess, -1, -2))
    scale = np.max(np.abs(hess), axis=(-1, -2), keepdims=True)
    np.testing.assert_allclose(hess, fd, rtol=1e-6, atol=0)
    assert np.all(np.abs(hess - fd) <= 1e-7 * scale)


# --- discretization error --------------------------------------------------------------------


def test_euler_is_far_off_over_a_long_turn() -> None:
    v, h = 200.0, 240.0
    beta = math.radians(0.5)  # 120° of turn in one period
    state = np.array([0.0, 0.0, v, 0.0])
    inputs = np.array([0.0, beta])
    exact = step(state, inputs, h, Discretization.EXACT)
    euler = step(state, inputs, h, Discretization.EULER)

    # Exact: the arc of radius R from north turning right; Euler: straight ahead for v·h.
    radius, turn = v / beta, beta * h
    arc_end = np.array([radius * (1 - math.cos(turn)), radius * math.sin(turn)])
    np.testing.assert_allclose(exact[:2], arc_end, atol=1e-8)
    np.testing.assert_allclose(euler[:2], [0.0, v * h], atol=1e-9)
    np.testing.assert_allclose(euler[2:], exact[2:])

    error = float(np.linalg.norm(exact[:2] - euler[:2]))
    assert error == pytest.approx(math.hypot(arc_end[0], arc_end[1] - v * h), rel=1e-12)
    assert error == pytest.approx(44_434.0, rel=1e-3)  # ≈ 44 km, about 9 separation minima


# --- composition -----------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_rollout_equals_repeated_steps(method: Discretization) -> None:
    rng = np.random.default_rng(11)
    state0, _ = random_points(rng, 5)
    inputs = np.stack([rng.uniform(-0.5, 0.5, (5, 8)), rng.uniform(-0.02, 0.02, (5, 8))], axis=-1)
    wind = np.array([[1.0, 2.0]] * 5)
    states = rollout(state0, inputs, 15.0, method, wind)
    assert states.shape == (5, 9, 4)
    np.testing.assert_array_equal(states[:, 0], state0)
    expected = state0
    for k in range(8):
        expected = step(expected, inputs[:, k], 15.0, method, wind)
        np.testing.assert_allclose(states[:, k + 1], expected, rtol=0, atol=1e-9)


def test_step_broadcasts_over_aircraft_and_steps() -> None:
    rng = np.random.default_rng(5)
    states, inputs = random_points(rng, 12)
    grid = step(states.reshape(3, 4, 4), inputs.reshape(3, 4, 2), 20.0)
    # Not bit-equal: numpy's SIMD sin/cos/exp may round differently for different array lengths.
    np.testing.assert_allclose(grid.reshape(12, 4), step(states, inputs, 20.0), rtol=1e-14)
    # One input for every aircraft broadcasts too.
    shared = step(states, inputs[0], 20.0)
    np.testing.assert_allclose(shared[3], step(states[3], inputs[0], 20.0), rtol=1e-14)


def test_position_at_spans_the_step() -> None:
    rng = np.random.default_rng(13)
    states, inputs = random_points(rng, 6)
    h, wind = 45.0, (2.0, -1.0)
    np.testing.assert_allclose(
        position_at(states, inputs, h, wind), step(states, inputs, h, wind=wind)[:, :2], atol=1e-9
    )
    np.testing.assert_array_equal(position_at(states, inputs, 0.0, wind), states[:, :2])
    times = np.linspace(0.0, h, 7)
    path = position_at(states[:, None, :], inputs[:, None, :], times, wind)
    assert path.shape == (6, 7, 2)
    np.testing.assert_allclose(
        path[:, 3], step(states, inputs, times[3], wind=wind)[:, :2], atol=1e-9
    )


def test_bad_shapes_are_rejected_with_the_shape_found() -> None:
    with pytest.raises(
        ValueError, match=r"states must have shape \(\.\.\., 4\); found shape \(3,\)"
    ):
        step(np.zeros(3), np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="inputs"):
        step(np.zeros(4), np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="hold period"):
        step(np.zeros(4), np.zeros(2), -1.0)


@pytest.mark.parametrize("method", [Discretization.EXACT, Discretization.EULER])
def test_position_jacobians_match_finite_differences_and_the_step(method: Discretization) -> None:
    rng = np.random.default_rng(3)
    s = np.column_stack(
        [
            rng.normal(size=6) * 1e4,
            rng.normal(size=6) * 1e4,
            200 + rng.normal(size=6),
            rng.normal(size=6),
        ]
    )
    u = np.column_stack([rng.normal(size=6) * 0.1, rng.normal(size=6) * 0.005])
    t = rng.uniform(0.0, 60.0, size=6)
    p, p_x, p_u = dynamics.position_jacobians(s, u, t, method)
    if method is Discretization.EXACT:
        np.testing.assert_allclose(p, dynamics.position_at(s, u, t), rtol=0, atol=1e-9)
    for i, eps in enumerate((1e-3, 1e-3, 1e-5, 1e-8)):
        e = np.zeros(4)
        e[i] = eps
        fd = (
            dynamics.position_jacobians(s + e, u, t, method)[0]
            - dynamics.position_jacobians(s - e, u, t, method)[0]
        ) / (2 * eps)
        np.testing.assert_allclose(p_x[..., i], fd, rtol=1e-6, atol=1e-6)
    for i, eps in enumerate((1e-6, 1e-9)):
        e = np.zeros(2)
        e[i] = eps
        fd = (
            dynamics.position_jacobians(s, u + e, t, method)[0]
            - dynamics.position_jacobians(s, u - e, t, method)[0]
        ) / (2 * eps)
        np.testing.assert_allclose(p_u[..., i], fd, rtol=1e-5, atol=1e-3)
    # at the end of the period: the position rows of step_jacobians
    h = 45.0
    p, p_x, p_u = dynamics.position_jacobians(s, u, np.full(6, h), method)
    nxt, a, b = dynamics.step_jacobians(s, u, h, method)
    np.testing.assert_array_equal(p, nxt[:, :2])
    np.testing.assert_allclose(p_x, a[:, :2], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(p_u, b[:, :2], rtol=1e-12, atol=1e-9)


def test_straight_closest_approach_within_the_interval() -> None:
    """Head-on 10 km apart closing at 400 m/s: they meet at 25 s; by 10 s they are 6 km apart;
    a pair moving apart is closest now; one passing 3 km abeam, at 3 km."""
    r = np.array([[10_000.0, 0.0], [10_000.0, 0.0], [10_000.0, 0.0], [10_000.0, 3000.0]])
    w = np.array([[-400.0, 0.0], [-400.0, 0.0], [400.0, 0.0], [-400.0, 0.0]])
    until = np.array([100.0, 10.0, 100.0, 100.0])
    np.testing.assert_allclose(
        dynamics.straight_closest_m(r, w, until), [0.0, 6000.0, 10_000.0, 3000.0], atol=1e-9
    )
