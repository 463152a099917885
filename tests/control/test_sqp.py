"""Tests for atcctl.control.sqp (and the Ocp it solves) on small problems with known answers.

Every problem here is small (N ≤ 12, one or two aircraft) so that the whole file runs in seconds.
Geometry: x east, y north, heading φ clockwise from north, so heading east (φ = π/2) with β > 0
turns right, towards the south (y < 0).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from atcctl.control import sqp
from atcctl.control.backends import BACKENDS, DEFAULT_BACKEND, FALLBACK_BACKEND, backends_present
from atcctl.control.ocp import Ocp, QpBuilder, terminal_steps_for
from atcctl.control.qp import QpBackendError, check_backend, installed_backends
from atcctl.control.sqp import SqpOptions, SqpResult, SqpStatus, shift
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, SqpMode, Weights
from atcctl.units import DEG
from tests.control.conftest import (
    EAST,
    KM,
    ONLY_DESTINATION,
    WEST,
    FloatArray,
    assert_flyable,
    distances,
    make_ocp,
)

RADIUS = 10 * KM
GEOMETRY_TOL_M = 1e-6  # how far inside a constraint a returned plan may be, m


def greedy_straight_flight(
    v0: float, v_max: float, a_max: float, h: float, big_n: int, method: Discretization
) -> tuple[FloatArray, float]:
    """The analytic optimum of flying straight at a far target: accelerate at the bound until
    v_max (the speed bound holds at the samples), then cruise. The distance along the track is
    linear in α_k with a coefficient that falls with k, so accelerating as early as possible is
    optimal. Returns the accelerations and the distance flown."""
    v, distance = v0, 0.0
    alphas = []
    for _ in range(big_n):
        a = min(a_max, (v_max - v) / h)
        alphas.append(a)
        # exact: v h + ½ a h² under a held α; forward Euler uses the speed at the start
        distance += v * h + (0.5 * a * h * h if method is Discretization.EXACT else 0.0)
        v += a * h
    return np.array(alphas), distance


def straight_flight(
    method: Discretization = Discretization.EXACT, weights: Weights = ONLY_DESTINATION
) -> Ocp:
    """At 180 m/s straight at a target 1000 km ahead: out of reach, nothing in the way."""
    return make_ocp([0, 0, 180, EAST], [1000 * KM, 0], method=method, weights=weights)


def circle_ocp(
    center: tuple[float, float],
    heading: float = EAST,
    method: Discretization = Discretization.EXACT,
) -> Ocp:
    """One aircraft at the origin flying ``heading`` at 200 m/s towards a target 150 km ahead,
    a 10 km circle whose centre is given in (along-track, left-of-track) coordinates."""
    along = np.array([math.sin(heading), math.cos(heading)])
    left = np.array([-math.cos(heading), math.sin(heading)])
    c = center[0] * along + center[1] * left
    return make_ocp(
        [0, 0, 200, heading],
        150 * KM * along,
        horizon=12,
        centers=[c],
        radii=[RADIUS],
        method=method,
    )


def head_on_pair() -> Ocp:
    """AC1 at the origin heading east, AC2 100 km east heading west, each flying to the other's
    start: exactly symmetric under the point reflection about (50 km, 0)."""
    return make_ocp(
        [[0, 0, 200, EAST], [100 * KM, 0, 200, WEST]],
        [[100 * KM, 0.0], [0.0, 0.0]],
        horizon=12,
        separation_m=9260.0,
    )


def setpoint_ocp(step: int) -> Ocp:
    """Straight flight at v_max would put the aircraft at (6 km·k, 0) at step k; the setpoint
    circle is 3 km north of that point with a 1 km radius, so it is not on the free path."""
    return make_ocp(
        [0, 0, 200, EAST],
        [300 * KM, 0],
        setpoints=[(0, step, (6 * KM * step, 3 * KM), 1 * KM)],
    )


def advance(ocp: Ocp, result: SqpResult) -> Ocp:
    """The next period's OCP: the state after applying the plan's first input."""
    x1 = dynamics.step(ocp.x0, result.inputs[:, 0], ocp.period_s, ocp.method)
    return dataclasses.replace(ocp, x0=x1, u_prev=result.inputs[:, 0].copy())


# --- straight flight: the analytic optimum ---


def test_straight_flight_reaches_the_analytic_optimum() -> None:
    ocp = straight_flight()
    result = sqp.solve(ocp)
    alphas, distance = greedy_straight_flight(180.0, 200.0, 0.1, 30.0, 10, ocp.method)
    expected = 1000 * KM - distance
    # by hand: 30 s · (180 + 183 + … + 198 + 3 · 200) m/s + ½ · 900 s² · (6 · 0.1 + 2/30) m/s²
    assert expected == pytest.approx(1000 * KM - (30 * 1923 + 300), rel=1e-15)

    assert result.status is SqpStatus.SOLVED
    assert_flyable(ocp, result)
    assert result.objective == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(result.inputs[0, :, 0], alphas, rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.inputs[0, :, 1], 0.0, rtol=0, atol=1e-12)
    assert result.states[0, -1, 2] == pytest.approx(200.0, abs=1e-6)
    assert result.violation <= 1e-6


def test_straight_flight_with_euler_reaches_euler_s_analytic_optimum() -> None:
    ocp = straight_flight(Discretization.EULER)
    result = sqp.solve(ocp)
    alphas, distance = greedy_straight_flight(180.0, 200.0, 0.1, 30.0, 10, ocp.method)

    # Solved, although the last input is arbitrary (it moves no position under Euler).
    assert result.status is SqpStatus.SOLVED
    assert result.kkt <= SqpOptions().tolerance
    assert_flyable(ocp, result)
    assert result.objective == pytest.approx(1000 * KM - distance, rel=1e-9)
    # Under Euler the last input moves no position: only the earlier ones are determined.
    np.testing.assert_allclose(result.inputs[0, :-1, 0], alphas[:-1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.inputs[0, :-1, 1], 0.0, rtol=0, atol=1e-12)
    assert result.violation == 0.0


def test_exact_and_euler_discretizations_both_solve_an_avoidance_and_differ() -> None:
    results = {}
    for method in Discretization:
        ocp = circle_ocp((40 * KM, 1 * KM), method=method)
        result = sqp.solve(ocp)
        assert result.ok and not result.elastic
        assert_flyable(ocp, result)  # states are the rollout with *this* method
        d = distances(result.states[0, 1:, :2], ocp.centers[0])
        assert d.min() >= RADIUS - GEOMETRY_TOL_M
        assert result.states[0, :, 1].max() <= 1e-9  # south of the track, the shorter side
        results[method] = result
    # The model switch is effective: the two plans and costs differ by far more than tolerance.
    exact, euler = results[Discretization.EXACT], results[Discretization.EULER]
    assert abs(exact.objective - euler.objective) > 10.0
    assert exact.status is SqpStatus.SOLVED and euler.status is SqpStatus.SOLVED


def test_target_step_puts_the_terminal_cost_at_that_step() -> None:
    # 33 km ahead and 6 km per step at top speed: the shrinking horizon ends at step 5, where
    # the aircraft cannot yet be (30 km); flying straight at v_max is optimal.
    ocp = make_ocp([0, 0, 200, EAST], [33 * KM, 0])
    steps = terminal_steps_for(ocp.x0, ocp.targets, ocp.v_max, ocp.period_s, ocp.horizon)
    assert steps.tolist() == [5]
    shrunk = dataclasses.replace(ocp, target_step=steps)
    result = sqp.solve(shrunk)

    assert result.status is SqpStatus.SOLVED
    assert_flyable(shrunk, result)
    assert result.objective == pytest.approx(3 * KM, rel=1e-9)
    np.testing.assert_allclose(result.states[0, 5, :2], [30 * KM, 0.0], rtol=0, atol=1e-6)


# --- forbidden circles ---


def test_circle_off_the_track_is_avoided_on_the_shorter_side() -> None:
    north_center = circle_ocp((40 * KM, 1 * KM))  # centre 1 km north: south is shorter
    south = sqp.solve(north_center)

    assert south.status is SqpStatus.SOLVED
    assert_flyable(north_center, south)
    d = distances(south.states[0, 1:, :2], north_center.centers[0])
    assert d.min() >= RADIUS - GEOMETRY_TOL_M
    assert d.min() <= RADIUS + 1.0  # the constraint is active
    assert south.states[0, :, 1].max() <= 1e-9
    assert south.states[0, :, 1].min() < -5 * KM

    # The north side is a local optimum too (reached from a left turn), and a worse one.
    left_turn = np.zeros((1, 12, 2))
    left_turn[0, :4, 1] = -0.5 * DEG
    north = sqp.solve(north_center, guess=left_turn)
    assert north.ok
    assert north.states[0, :, 1].min() >= -1e-9
    assert north.objective > south.objective + 100.0

    # Mirrored circle (1 km south): the mirrored plan, to rounding.
    mirrored_ocp = circle_ocp((40 * KM, -1 * KM))
    mirrored = sqp.solve(mirrored_ocp)
    assert mirrored.status is SqpStatus.SOLVED
    assert mirrored.objective == pytest.approx(south.objective, rel=1e-9)
    np.testing.assert_allclose(mirrored.inputs[..., 0], south.inputs[..., 0], atol=1e-9)
    np.testing.assert_allclose(mirrored.inputs[..., 1], -south.inputs[..., 1], atol=1e-9)
    np.testing.assert_allclose(mirrored.states[..., 1], -south.states[..., 1], atol=1e-3)


@pytest.mark.parametrize("heading_deg", [0.0, 30.0, 90.0, 180.0, 270.0, -90.0])
def test_circle_exactly_on_the_track_is_avoided_to_the_right_deterministically(
    heading_deg: float,
) -> None:
    heading = heading_deg * DEG
    ocp = circle_ocp((40 * KM, 0.0), heading)
    first = sqp.solve(ocp)
    second = sqp.solve(ocp)

    assert first.status is SqpStatus.SOLVED
    assert_flyable(ocp, first)
    right = np.array([math.cos(heading), -math.sin(heading)])
    lateral = first.states[0, :, :2] @ right
    assert lateral.min() >= -1e-6  # never left of the track
    assert lateral.max() > 5 * KM  # well to the right
    assert distances(first.states[0, 1:, :2], ocp.centers[0]).min() >= RADIUS - GEOMETRY_TOL_M
    # bit-for-bit repeatable
    assert np.array_equal(first.inputs, second.inputs)
    assert np.array_equal(first.states, second.states)
    assert first.objective == second.objective
    # the problem is the same up to a rotation, so is its optimal cost
    reference = sqp.solve(circle_ocp((40 * KM, 0.0), EAST))
    assert first.objective == pytest.approx(reference.objective, rel=1e-9)


def overlapping_circles() -> Ocp:
    """Two overlapping circles one behind the other across the path (found by the SLSQP
    cross-check's generator before it excluded overlaps): straight flight crosses both."""
    return make_ocp(
        [0, 0, 180, 163.6 * DEG],
        [12.9 * KM, -115.2 * KM],
        horizon=6,
        period_s=60.0,
        accel=0.127,
        turn_deg=1.42,
        centers=[[4.4 * KM, -40.0 * KM], [7.8 * KM, -24.6 * KM]],
        radii=[9.9 * KM, 11.0 * KM],
    )


def test_overlapping_circles_have_a_feasible_optimum_reached_from_a_right_turn() -> None:
    ocp = overlapping_circles()
    guess = np.zeros((1, 6, 2))
    guess[0, :2, 1] = ocp.u_max[1]
    result = sqp.solve(ocp, guess=guess)
    assert result.status is SqpStatus.SOLVED and not result.elastic
    assert result.violation <= 1e-3
    assert result.objective == pytest.approx(47352.46, rel=1e-6)


def test_overlapping_circles_are_avoided_from_the_default_guess() -> None:
    # The straight plan's linearization is infeasible (elastic mode may be needed on the way),
    # but the plan returned passes the pair of circles on one side: the west, the better one.
    result = sqp.solve(overlapping_circles())
    assert result.status is SqpStatus.SOLVED
    assert result.violation <= 1e-3
    assert result.objective == pytest.approx(47352.46, rel=1e-6)


# --- exact L1 terms ---


def test_l1_weights_give_exactly_zero_inputs_where_they_are_not_worth_it() -> None:
    # Accelerating from 190 m/s would gain at most 0.9·9.5 ≈ 8.6 cost units per m/s² against
    # W_α2 = 10 per m/s²; any turn only loses distance. So every input is unnecessary.
    weights = Weights(destination=1e-3, accel=10.0, turn=10.0)
    ocp = make_ocp([0, 0, 190, EAST], [300 * KM, 0], weights=weights)
    result = sqp.solve(ocp)

    assert result.status is SqpStatus.SOLVED
    assert_flyable(ocp, result)
    assert np.all(result.inputs == 0.0)  # exactly, not ~1e-10
    assert result.objective == pytest.approx(1e-3 * (300 * KM - 190 * 300), rel=1e-12)

    # Without the L1 weights the same aircraft accelerates: the zeros come from the weights.
    free = sqp.solve(dataclasses.replace(ocp, weights=Weights(destination=1e-3)))
    assert free.inputs[0, 0, 0] == pytest.approx(0.1, abs=1e-8)


def test_change_weights_hold_the_previous_inputs_exactly() -> None:
    # A turn and an acceleration in progress; changing them costs 1e4 per deg/s and per m/s²,
    # far more than any gain of W_f = 1e-3 per metre: the plan holds them exactly.
    u_prev = np.array([[0.05, 0.2 * DEG]])
    weights = Weights(destination=1e-3, accel_change=1e4, turn_change=1e4)
    ocp = make_ocp([0, 0, 180, EAST], [300 * KM, 0], weights=weights, u_prev=u_prev)
    result = sqp.solve(ocp)

    assert result.ok
    assert_flyable(ocp, result)
    assert np.array_equal(result.inputs, np.broadcast_to(u_prev[:, None, :], (1, 10, 2)))
    assert result.violation == 0.0


def test_turn_change_weight_gives_a_piecewise_constant_turn_with_exact_ties() -> None:
    target = [100 * KM, -40 * KM]  # ahead and to the right: the plan must turn
    ocp = make_ocp([0, 0, 190, EAST], target, weights=Weights(destination=1.0, turn_change=1e3))
    result = sqp.solve(ocp)

    assert result.ok
    assert_flyable(ocp, result)
    beta = result.inputs[0, :, 1]
    changes = np.diff(np.concatenate([[0.0], beta]))
    assert np.abs(beta).max() > 0.1 * DEG  # it does turn
    # A total-variation cost: the turn changes at a few steps only and is held, exactly,
    # at the others.
    assert np.count_nonzero(changes) <= 3
    assert np.count_nonzero(changes == 0.0) >= 7

    # Without the weight the optimal turn varies at every step.
    free = sqp.solve(dataclasses.replace(ocp, weights=Weights(destination=1.0)))
    assert np.count_nonzero(np.diff(free.inputs[0, :, 1]) == 0.0) == 0


def test_l1_accel_weight_keeps_the_analytic_optimum() -> None:
    # W_α2 = 0.1 per m/s² is far below the distance gained: the greedy plan stays optimal and
    # the cost adds W_α2·Σ|α|.
    ocp = straight_flight(weights=Weights(destination=1.0, accel=0.1))
    result = sqp.solve(ocp)
    alphas, distance = greedy_straight_flight(180.0, 200.0, 0.1, 30.0, 10, ocp.method)

    assert result.ok
    assert_flyable(ocp, result)
    expected = 1000 * KM - distance + 0.1 * alphas.sum()
    assert result.objective == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(result.inputs[0, :, 0], alphas, rtol=0, atol=1e-8)
    assert np.all(result.inputs[0, 7:, 0] == 0.0)  # cruising: exactly zero
    np.testing.assert_allclose(result.inputs[0, :, 1], 0.0, rtol=0, atol=1e-12)


def test_l1_accel_weight_problem_reports_solved_with_small_kkt() -> None:
    result = sqp.solve(straight_flight(weights=Weights(destination=1.0, accel=0.1)))
    assert result.kkt <= SqpOptions().tolerance
    assert result.status is SqpStatus.SOLVED


# --- separation ---


def test_head_on_pair_keeps_separation_and_both_turn_right_symmetrically() -> None:
    ocp = head_on_pair()
    result = sqp.solve(ocp)
    again = sqp.solve(ocp)

    assert result.status is SqpStatus.SOLVED
    assert_flyable(ocp, result)
    p1, p2 = result.states[0, :, :2], result.states[1, :, :2]
    gap = np.linalg.norm(p1 - p2, axis=1)
    assert gap.min() >= 9260.0 - GEOMETRY_TOL_M  # at all N+1 states
    assert gap.min() <= 9260.0 + 1.0  # the constraint is active
    # AC1 heading east passes south of its start line, AC2 heading west passes north of it
    assert p1[:, 1].max() <= 1e-6 and p1[-1, 1] < -1 * KM
    assert p2[:, 1].min() >= -1e-6 and p2[-1, 1] > 1 * KM
    # symmetric: AC2's plan is AC1's reflected through (50 km, 0), its inputs are AC1's
    np.testing.assert_allclose(p2, np.array([100 * KM, 0.0]) - p1, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.inputs[1], result.inputs[0], rtol=0, atol=1e-12)
    assert np.array_equal(result.inputs, again.inputs)


def test_separation_off_lets_the_pair_fly_straight_through_each_other() -> None:
    ocp = dataclasses.replace(head_on_pair(), separation_m=None)
    result = sqp.solve(ocp)
    assert result.status is SqpStatus.SOLVED
    gap = np.linalg.norm(result.states[0, :, :2] - result.states[1, :, :2], axis=1)
    assert gap.min() < 9260.0 / 2
    np.testing.assert_allclose(result.states[:, :, 1], 0.0, atol=1e-6)


# --- setpoint circles ---


@pytest.mark.parametrize("step", [2, 5, 10])
@pytest.mark.parametrize("tolerance", [1e-6, 1e-9])
def test_setpoint_circle_is_honoured_at_exactly_its_step(step: int, tolerance: float) -> None:
    ocp = setpoint_ocp(step)
    center, radius = ocp.sp_center[0], float(ocp.sp_radius[0])
    free = sqp.solve(
        dataclasses.replace(
            ocp,
            sp_aircraft=ocp.sp_aircraft[:0],
            sp_step=ocp.sp_step[:0],
            sp_center=ocp.sp_center[:0],
            sp_radius=ocp.sp_radius[:0],
        )
    )
    assert distances(free.states[0, step, :2], center) > radius + 1 * KM  # not on the free path

    options = SqpOptions(tolerance=tolerance)
    result = sqp.solve(ocp, options=options)
    assert result.ok
    assert_flyable(ocp, result)
    d = distances(result.states[0, :, :2], center)
    # The stopping test bounds the violation by the tolerance in the QP's length unit (km).
    assert d[step] <= radius + max(GEOMETRY_TOL_M, tolerance * KM)
    assert d[step] >= radius - 1e-3  # active: on the circle, not deep inside
    # The neighbouring steps are not forced into the circle.
    for other in (step - 1, step + 1):
        if 0 <= other <= ocp.horizon:
            assert d[other] > radius + 1 * KM


# --- KKT residual ---

PROBLEMS: dict[str, Callable[[], Ocp]] = {
    "straight": straight_flight,
    "circle-off-track": lambda: circle_ocp((40 * KM, 1 * KM)),
    "circle-on-track": lambda: circle_ocp((40 * KM, 0.0)),
    "head-on-pair": head_on_pair,
    "setpoint": lambda: setpoint_ocp(5),
    "l1-zero": lambda: make_ocp(
        [0, 0, 190, EAST], [300 * KM, 0], weights=Weights(destination=1e-3, accel=10, turn=10)
    ),
}


@pytest.mark.parametrize("tolerance", [1e-6, 1e-8])
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_kkt_residual_is_below_tolerance_when_solved(name: str, tolerance: float) -> None:
    ocp = PROBLEMS[name]()
    result = sqp.solve(ocp, options=SqpOptions(tolerance=tolerance))
    assert result.status is SqpStatus.SOLVED
    assert 0.0 <= result.kkt <= tolerance
    assert result.iterations <= 10
    assert_flyable(ocp, result)
    # A solved plan's violation is within the tolerance in the QP's units (km, 10 m/s).
    assert result.violation <= tolerance * KM


# --- infeasible start: elastic mode, never an exception ---


def unavoidable_first_intrusion(ocp: Ocp) -> float:
    """R − the largest distance from the centre reachable at step 1 with inputs that keep the
    speed bound (a fine grid over the input box)."""
    v0 = float(ocp.x0[0, 2])
    a_hi = min(float(ocp.u_max[0]), (ocp.v_max - v0) / ocp.period_s)
    a, b = np.meshgrid(
        np.linspace(float(ocp.u_min[0]), a_hi, 21),
        np.linspace(float(ocp.u_min[1]), float(ocp.u_max[1]), 4001),
    )
    u = np.stack([a.ravel(), b.ravel()], axis=-1)
    x1 = dynamics.step(ocp.x0[0], u, ocp.period_s, ocp.method)
    return float(ocp.radii[0] - distances(x1[:, :2], ocp.centers[0]).max())


@pytest.mark.parametrize("mode", list(SqpMode))
@pytest.mark.parametrize(
    ("center", "method"),
    [
        ((5 * KM, 0.5 * KM), Discretization.EXACT),
        ((3 * KM, 0.0), Discretization.EXACT),  # on the track ahead: the tie turns right
        ((0.0, 0.0), Discretization.EXACT),  # centred on the aircraft
        ((5 * KM, 0.5 * KM), Discretization.EULER),
    ],
)
def test_start_inside_a_circle_returns_an_elastic_result(
    center: tuple[float, float], method: Discretization, mode: SqpMode
) -> None:
    ocp = make_ocp(
        [0, 0, 200, EAST], [300 * KM, 0], centers=[center], radii=[RADIUS], method=method
    )
    result = sqp.solve(ocp, options=SqpOptions(mode=mode))  # must not raise

    assert result.ok
    assert result.status in (
        SqpStatus.STALLED,
        SqpStatus.SOLVED,
        SqpStatus.RTI,
        SqpStatus.MAX_ITERATIONS,
    )
    assert result.elastic
    assert_flyable(ocp, result)
    # The reported violation is the intrusion that cannot be avoided at step 1, no more.
    unavoidable = unavoidable_first_intrusion(ocp)
    assert unavoidable > 0
    assert result.violation >= unavoidable - 1.0
    assert result.violation <= unavoidable + 1e-3
    # and the plan leaves the circle
    assert distances(result.states[0, -1, :2], center) > RADIUS
    if center == (3 * KM, 0.0) and method is Discretization.EXACT:
        assert result.states[0, -1, 1] < -1 * KM  # right, i.e. south


# --- warm start ---


@pytest.mark.parametrize("with_costates", [False, True])
def test_warm_start_from_the_shifted_plan_converges_in_few_iterations(
    with_costates: bool,
) -> None:
    ocp = circle_ocp((40 * KM, 1 * KM))
    first = sqp.solve(ocp)
    assert first.status is SqpStatus.SOLVED

    nxt = advance(ocp, first)
    warm = sqp.solve(
        nxt,
        guess=shift(first.inputs),
        costates=shift(first.costates) if with_costates else None,
    )
    cold = sqp.solve(nxt)

    assert warm.status is SqpStatus.SOLVED and cold.status is SqpStatus.SOLVED
    assert warm.iterations <= 3
    assert warm.iterations <= cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-6)
    assert_flyable(nxt, warm)


def test_shift_drops_the_first_step_and_repeats_the_last() -> None:
    u = np.arange(12.0).reshape(1, 6, 2)
    shifted = shift(u)
    assert shifted.shape == u.shape
    assert np.array_equal(shifted[:, :-1], u[:, 1:])
    assert np.array_equal(shifted[:, -1], u[:, -1])


# --- real-time iteration ---


def test_rti_mode_solves_exactly_one_qp_and_improves_the_plan() -> None:
    ocp = straight_flight()
    result = sqp.solve(ocp, options=SqpOptions(mode=SqpMode.RTI))
    straight = ocp.cost(np.zeros((1, 10, 2)), ocp.rollout(np.zeros((1, 10, 2))))

    assert result.iterations == 1
    assert result.status is SqpStatus.RTI
    assert_flyable(ocp, result)
    assert result.objective < straight - 1 * KM  # it accelerated


def test_rti_goes_on_as_a_full_solve_where_its_one_qp_was_no_real_time_step() -> None:
    circle = circle_ocp((40 * KM, 1 * KM))
    one_qp = sqp.solve(circle, options=SqpOptions(max_iterations=1, restarts=0))
    assert one_qp.violation > 100.0  # straight into the circle: one QP is far from enough

    rti = sqp.solve(circle, options=SqpOptions(mode=SqpMode.RTI))
    full = sqp.solve(circle)
    assert rti.status is SqpStatus.SOLVED
    assert rti.violation <= sqp.FEASIBLE_M
    assert rti.iterations > 1  # the one QP, then the full solve from its plan
    assert rti.objective == pytest.approx(full.objective, rel=1e-6)


@pytest.mark.parametrize(
    ("push_m", "status", "qps"),
    [
        (0.0, SqpStatus.RTI, 1),  # the plan flown as predicted
        (150.0, SqpStatus.RTI, 1),  # 5 m/s of wind over the 30 s period
        (600.0, SqpStatus.SOLVED, 3),  # 20 m/s: the warm start is far from the solution
    ],
)
def test_rti_from_the_closed_loop_warm_start_keeps_its_one_qp_while_it_is_a_real_time_step(
    push_m: float, status: SqpStatus, qps: int
) -> None:
    """One period after a solve along the circle's edge, the aircraft pushed north by a wind
    the model does not know: within centimetres of the edge (RTI's own second-order error) the
    one QP's plan is kept; pushed far, the solve goes on as a full one."""
    circle = circle_ocp((40 * KM, 1 * KM))
    full = sqp.solve(circle)
    x1 = full.states[:, 1].copy()
    x1[:, 1] += push_m
    later = dataclasses.replace(circle, x0=x1, u_prev=full.inputs[:, 0])

    rti = sqp.solve(later, sqp.shift(full.inputs), SqpOptions(mode=SqpMode.RTI))
    assert (rti.status, rti.iterations) == (status, qps)
    assert rti.violation <= sqp.RTI_VIOLATION_M
    if status is SqpStatus.RTI:
        assert rti.kkt <= sqp.RTI_KKT


# --- Ocp validation ---

BASE = {
    "horizon": 6,
    "period_s": 30.0,
    "method": Discretization.EXACT,
    "u_min": np.array([-0.1, -0.5 * DEG]),
    "u_max": np.array([0.1, 0.5 * DEG]),
    "v_min": 180.0,
    "v_max": 200.0,
    "weights": Weights(destination=1.0),
    "x0": np.array([[0.0, 0.0, 190.0, EAST]]),
    "targets": np.array([[100 * KM, 0.0]]),
    "u_prev": np.zeros((1, 2)),
}
SETPOINT_1 = {
    "sp_aircraft": np.array([0]),
    "sp_center": np.array([[18 * KM, 0.0]]),
    "sp_radius": np.array([1 * KM]),
}


@pytest.mark.parametrize(
    ("change", "expected", "found"),
    [
        ({"x0": np.zeros((1, 3))}, "x0 (n, 4)", "(1, 3)"),
        ({"x0": np.zeros(4)}, "x0 (n, 4)", "(4,)"),
        ({"targets": np.zeros((2, 2))}, "targets (n, 2)", "(2, 2)"),
        ({"targets": np.zeros((1, 3))}, "targets (n, 2)", "(1, 3)"),
        ({"u_prev": np.zeros((1, 3))}, "u_prev (n, 2)", "(1, 3)"),
        ({"u_prev": np.zeros((2, 2))}, "u_prev (n, 2)", "(2, 2)"),
        ({"horizon": 0}, "horizon ≥ 1", "0"),
        ({"period_s": 0.0}, "period > 0", "0.0"),
        ({**SETPOINT_1, "sp_step": np.array([0])}, "1..6", "[0]"),
        ({**SETPOINT_1, "sp_step": np.array([7])}, "1..6", "[7]"),
        ({"target_step": np.array([0])}, "target_step (n,) in 1..6", "[0]"),
        ({"target_step": np.array([2, 3])}, "target_step (n,) in 1..6", "[2 3]"),
    ],
)
def test_ocp_rejects_wrong_shapes_naming_expected_and_found(
    change: dict[str, object], expected: str, found: str
) -> None:
    with pytest.raises(ValueError, match="found") as info:
        Ocp(**{**BASE, **change})  # type: ignore[arg-type]
    message = str(info.value)
    assert expected in message
    assert found in message.split("found", 1)[1]


@pytest.mark.parametrize(
    "change",
    [
        pytest.param({"u_min": np.zeros(3)}, id="u_min-(3,)"),
        pytest.param({"u_max": np.array([[0.1, 0.01]])}, id="u_max-(1,2)"),
        pytest.param(
            {"centers": np.array([[20 * KM, 0.0, 0.0]]), "radii": np.array([1 * KM])},
            id="centers-(1,3)",
        ),
        pytest.param(
            {"centers": np.array([[20 * KM, 0.0]]), "radii": np.array([1 * KM, 2 * KM])},
            id="radii-longer-than-centers",
        ),
        pytest.param({"centers": np.array([[20 * KM, 0.0]])}, id="circle-without-radius"),
        pytest.param({**SETPOINT_1, "sp_step": np.array([3, 4])}, id="sp_step-longer"),
        pytest.param(
            {**SETPOINT_1, "sp_aircraft": np.array([3]), "sp_step": np.array([3])},
            id="sp_aircraft-out-of-range",
        ),
    ],
)
def test_ocp_rejects_inconsistent_bounds_circles_and_setpoints(change: dict[str, object]) -> None:
    with pytest.raises(ValueError, match="found"):
        Ocp(**{**BASE, **change})  # type: ignore[arg-type]


# --- QP backends ---


def test_both_shipped_backends_give_the_same_optimum() -> None:
    ocp = circle_ocp((40 * KM, 1 * KM))
    results = {
        name: sqp.solve(ocp, options=SqpOptions(qp=name, fallback=None))
        for name in (DEFAULT_BACKEND, FALLBACK_BACKEND)
    }
    for name, result in results.items():
        assert result.status is SqpStatus.SOLVED
        assert result.backend == name
        assert result.kkt <= SqpOptions().tolerance
    piqp, clarabel = results["piqp"], results["clarabel"]
    assert piqp.objective == pytest.approx(clarabel.objective, rel=1e-7)
    np.testing.assert_allclose(piqp.inputs, clarabel.inputs, rtol=0, atol=1e-7)


def test_default_backend_is_piqp_with_clarabel_as_fallback() -> None:
    assert SqpOptions().qp == DEFAULT_BACKEND == "piqp"
    assert SqpOptions().fallback == FALLBACK_BACKEND == "clarabel"
    assert {"piqp", "clarabel"} <= set(installed_backends())
    assert sqp.solve(straight_flight()).backend == "piqp"


def test_unknown_backend_raises_an_error_listing_the_installed_ones() -> None:
    with pytest.raises(QpBackendError) as info:
        sqp.solve(straight_flight(), options=SqpOptions(qp="no-such-qp"))
    message = str(info.value)
    assert "no-such-qp" in message
    for name in installed_backends():
        assert name in message
    with pytest.raises(QpBackendError):
        check_backend("no-such-qp")


def test_the_backends_found_without_importing_them_are_those_qpsolvers_imports() -> None:
    """Lint's list (found by module, no import) is qpsolvers' list (found by importing)."""
    assert backends_present() == sorted(installed_backends())


def test_known_but_missing_backend_says_how_to_install_it() -> None:
    missing = [name for name in BACKENDS if name not in installed_backends()]
    if not missing:
        pytest.skip("every registered backend is installed")
    with pytest.raises(QpBackendError, match=rf"pip install qpsolvers\[{missing[0]}\]"):
        check_backend(missing[0])


def test_a_backend_out_of_memory_is_not_a_failed_qp(monkeypatch: pytest.MonkeyPatch) -> None:
    """A MemoryError is not a QP the fallback could solve (a native fallback would abort the
    process trying): it reaches the run, which ends cleanly on it."""
    import qpsolvers

    calls: list[str] = []

    def out_of_memory(*args: object, solver: str = "", **kwargs: object) -> None:
        calls.append(solver)
        raise MemoryError("Unable to allocate 7.70 GiB for an array")

    monkeypatch.setattr(qpsolvers, "solve_problem", out_of_memory)
    with pytest.raises(MemoryError):
        sqp.solve(straight_flight())
    assert calls == [DEFAULT_BACKEND]


# CPU time of the solving thread beside wall time (issue 12): the backend is wrapped so that each
# QP also sleeps or burns the CPU for a known time.
QP_EXTRA_S = 0.03


def _wrapped_backend(monkeypatch: pytest.MonkeyPatch, extra: Callable[[], None]) -> None:
    import qpsolvers

    real = qpsolvers.solve_problem

    def slowed(*args: object, **kwargs: object) -> object:
        extra()
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr("atcctl.control.qp.qpsolvers.solve_problem", slowed)


def test_a_solve_s_cpu_time_is_positive_and_at_most_its_wall_time() -> None:
    result = sqp.solve(circle_ocp((60 * KM, 2 * KM)))
    assert 0 < result.total_cpu_time <= result.total_time + 1e-3
    assert 0 < result.solve_cpu_time <= result.solve_time + 1e-3
    assert 0 < result.build_cpu_time <= result.build_time + 1e-3
    assert result.build_cpu_time + result.solve_cpu_time <= result.total_cpu_time + 1e-3


def test_a_backend_that_waits_costs_wall_time_but_no_cpu_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """What a loaded machine does to a solve: the time it waits counts on the wall clock only."""
    import time

    _wrapped_backend(monkeypatch, lambda: time.sleep(QP_EXTRA_S))
    result = sqp.solve(straight_flight())
    waited = QP_EXTRA_S * result.iterations
    assert result.solve_time >= waited
    assert result.solve_cpu_time < result.solve_time - 0.8 * waited
    assert result.total_cpu_time < result.total_time - 0.8 * waited


def test_a_backend_that_computes_is_charged_the_cpu_time_it_burns(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import time

    def burn() -> None:
        end = time.thread_time() + QP_EXTRA_S
        while time.thread_time() < end:
            pass

    _wrapped_backend(monkeypatch, burn)
    result = sqp.solve(straight_flight())
    burnt = QP_EXTRA_S * result.iterations
    assert result.solve_cpu_time >= burnt
    # at most the wall time, which also holds what other processes took meanwhile (so no lower
    # bound against it: on a loaded machine a thread gets well under half the wall clock)
    assert result.solve_cpu_time <= result.solve_time + 1e-3


# --- active separation: the circles' curvature in the Hessian ---


def crossing_pair(angle_deg: float) -> Ocp:
    """AC1 flying east through the origin, AC2 through a point 1 km east of it at ``angle_deg``
    to AC1's track; both 60 km before the crossing at 200 m/s, fixed speed: their separation is
    active mid-horizon and the optimum slides along it."""
    heading = math.radians(90.0 - angle_deg)
    back = -60 * KM * np.array([math.sin(heading), math.cos(heading)])
    return make_ocp(
        [[-60 * KM, 0.0, 200.0, EAST], [back[0] + 1 * KM, back[1], 200.0, heading]],
        [[600 * KM, 0.0], [600 * KM * math.sin(heading), 600 * KM * math.cos(heading)]],
        horizon=15,
        accel=0.0,
        v_min=200.0,
        v_max=200.0,
        separation_m=9260.0,
    )


@pytest.mark.parametrize("angle_deg", [45.0, 60.0, 120.0])
def test_a_crossing_pair_on_its_separation_converges_to_the_tolerance(angle_deg: float) -> None:
    # Without the separation's curvature these ended "stalled": the QP's model overestimated the
    # curvature along the circle, the steps halved each iteration and the merit function's
    # decrease fell below its stall test with a KKT residual of 1e-4.
    ocp = crossing_pair(angle_deg)
    result = sqp.solve(ocp)
    assert result.status is SqpStatus.SOLVED
    assert result.kkt <= 1e-6
    assert result.iterations <= 10
    gap = np.linalg.norm(result.states[0, :, :2] - result.states[1, :, :2], axis=1)
    assert gap.min() >= 9260.0 - 1e-3
    assert gap.min() <= 9260.0 + 1.0  # active


def test_the_qp_gets_each_pair_row_s_curvature_from_its_multiplier() -> None:
    ocp = crossing_pair(60.0)
    inputs = sqp.initial_guess(ocp)
    states = ocp.rollout(inputs)
    lam = ocp.adjoint_costates(inputs, states)
    builder = QpBuilder(ocp)
    plain = builder.build(inputs, states, lam, None)
    (pairs,) = [b for b in builder.circle_rows if b.cols_j is not None]
    z = np.zeros(plain.G.shape[0])
    outside = np.flatnonzero(pairs.outside)
    inside = np.flatnonzero(~pairs.outside)
    assert outside.size and inside.size  # straight flight runs through the separation circle
    z[pairs.rows] = 2.0
    curved = builder.build(inputs, states, lam, None, z)
    diff = (curved.P - plain.P).toarray()

    expected = np.zeros_like(diff)
    assert pairs.cols_j is not None
    for r in outside:
        t = pairs.tangent[r]
        weight = -2.0 * 1000.0 / pairs.distance[r]  # z·L/‖d‖, positions in km
        ci, cj = pairs.cols_i[r], pairs.cols_j[r]
        for a, b, sign in ((ci, ci, 1), (cj, cj, 1), (ci, cj, -1), (cj, ci, -1)):
            expected[np.ix_(a, b)] += sign * weight * np.outer(t, t)
    np.testing.assert_allclose(diff, expected, rtol=1e-12, atol=1e-12)
    # negative semidefinite: the feasible side of a circle is not convex
    assert np.linalg.eigvalsh(diff).max() <= 1e-12
    assert np.linalg.eigvalsh(diff).min() < 0


# --- conflict clusters: independent groups of aircraft solved alone ---


def two_head_on_pairs(gap_km: float) -> Ocp:
    """Two copies of head_on_pair(), the second ``gap_km`` north of the first."""
    one = head_on_pair()
    north = np.array([0.0, gap_km * KM])
    x0 = np.concatenate([one.x0, one.x0 + np.concatenate([north, [0.0, 0.0]])])
    return dataclasses.replace(
        one,
        x0=x0,
        targets=np.concatenate([one.targets, one.targets + north]),
        u_prev=np.zeros((4, 2)),
    )


def test_far_apart_conflicts_are_solved_alone_with_the_plans_of_each_alone() -> None:
    ocp = two_head_on_pairs(200.0)
    result = sqp.solve(ocp)
    first = sqp.solve(ocp.subset(np.array([0, 1])))
    second = sqp.solve(ocp.subset(np.array([2, 3])))

    assert result.status is SqpStatus.SOLVED
    assert np.array_equal(result.inputs, np.concatenate([first.inputs, second.inputs]))
    assert np.array_equal(result.states, np.concatenate([first.states, second.states]))
    assert result.objective == pytest.approx(first.objective + second.objective, rel=1e-12)
    assert result.iterations == first.iterations + second.iterations
    assert result.violation <= 1e-3


def test_clusters_whose_plans_conflict_are_joined() -> None:
    ocp = two_head_on_pairs(200.0)
    groups = [np.array([0, 1]), np.array([2]), np.array([3])]
    states = ocp.rollout(sqp.initial_guess(ocp))
    # aircraft 2 and 3 fly head-on into each other: their clusters join, 0-1 stays
    joined = sqp._joined_clusters(ocp, groups, states)
    assert joined is not None
    assert [g.tolist() for g in joined] == [[0, 1], [2, 3]]
    assert sqp._joined_clusters(ocp, [np.array([0, 1]), np.array([2, 3])], states) is None
