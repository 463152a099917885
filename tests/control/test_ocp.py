"""ocp's closest point of approach between samples (the layer setting `closest_approach on`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from atcctl.control import sqp
from atcctl.control.ocp import Ocp, closest_approach
from atcctl.control.ocp.geometry import give_way, go_around
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization
from tests.control.conftest import make_ocp

KM = 1000.0
EAST, WEST = math.pi / 2, -math.pi / 2
DELTA = 9260.0


def dense_min(a: np.ndarray, ua: np.ndarray, b: np.ndarray, ub: np.ndarray, h: float) -> float:
    """The closest approach of two exact arcs over [0, h], by brute force."""
    t = np.linspace(0.0, h, 20001)
    pa = dynamics.position_at(a[None, :], ua[None, :], t)
    pb = dynamics.position_at(b[None, :], ub[None, :], t)
    return float(np.min(np.linalg.norm(pa - pb, axis=-1)))


def test_closest_approach_matches_brute_force() -> None:
    rng = np.random.default_rng(7)
    h = 30.0
    for _ in range(40):
        a = np.array([0.0, 0.0, 200.0, rng.uniform(-np.pi, np.pi)])
        b = np.array([*rng.uniform(-8 * KM, 8 * KM, 2), 200.0, rng.uniform(-np.pi, np.pi)])
        ua = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.5, 0.5) * math.pi / 180])
        ub = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.5, 0.5) * math.pi / 180])
        t_star, d = closest_approach(a, ua, b, ub, h, Discretization.EXACT)
        expected = dense_min(a, ua, b, ub, h)
        assert d == pytest.approx(expected, abs=1e-3)
        assert 0.0 <= t_star <= h
        at_t = dynamics.position_at(a, ua, t_star) - dynamics.position_at(b, ub, t_star)
        assert float(np.linalg.norm(at_t)) == pytest.approx(float(d), abs=1e-9)


def test_closest_approach_just_after_a_sample_is_found() -> None:
    # head-on pair offset by exactly δ laterally, abreast at t = h/32 (inside the grid's first
    # cell): the closest approach is δ there, not the larger distance at t = h/16
    h, v = 30.0, 250.0
    t0 = h / 32
    a = np.array([-v * t0, 0.0, v, EAST])
    b = np.array([v * t0, DELTA, v, WEST])
    t_star, d = closest_approach(a, np.zeros(2), b, np.zeros(2), h, Discretization.EXACT)
    assert float(t_star) == pytest.approx(t0, abs=1e-6)
    assert float(d) == pytest.approx(DELTA, abs=1e-6)


def test_an_interval_starting_within_separation_still_counts_its_dip() -> None:
    # a head-on pair 100 m short of δ when abreast, inside interval 1, whose sample 1 is 1 μm
    # short of δ: the dip inside the interval counts, not only the sample's micrometre
    ocp = dataclasses.replace(crossing_pair(True), horizon=3)
    h, v, y = 30.0, 200.0, DELTA - 100.0
    x0 = math.sqrt((DELTA - 1e-6) ** 2 - y**2)
    states = np.zeros((2, 4, 4))
    for k in range(4):
        t = h * (k - 1)  # sample 1 at t = 0
        states[0, k] = [-x0 / 2 + v * t, 0.0, v, EAST]
        states[1, k] = [x0 / 2 - v * t, y, v, WEST]
    assert ocp.violation(states) == pytest.approx(100.0, abs=1e-6)


def test_closest_approach_of_euler_segments_is_the_segment_distance() -> None:
    # two straight segments crossing at right angles: the closest approach is known exactly
    a = np.array([0.0, -3 * KM, 200.0, 0.0])  # north from (0, -3 km)
    b = np.array([-3 * KM, 1 * KM, 200.0, EAST])  # east from (-3 km, 1 km)
    t_star, d = closest_approach(a, np.zeros(2), b, np.zeros(2), 30.0, Discretization.EULER)
    # relative position r(t) = (3 km − 200 t, −4 km + 200 t): closest at t = 17.5 s, 0.5·√2 km
    assert float(t_star) == pytest.approx(17.5, abs=1e-9)
    assert float(d) == pytest.approx(0.5 * math.sqrt(2) * KM, abs=1e-6)


def crossing_pair(closest: bool) -> Ocp:
    """Two aircraft crossing at right angles with a 30 s period: 30 s at 200 m/s is more than
    eq. 31's δ/(2v) = 23 s, so separation held at the samples can be lost between them."""
    ocp = make_ocp(
        [[0, -60 * KM, 200, 0.0], [-60 * KM, 0, 200, EAST]],
        [[0, 200 * KM], [200 * KM, 0]],
        horizon=12,
        period_s=30.0,
        separation_m=DELTA,
    )
    return dataclasses.replace(ocp, closest_approach=closest)


def plan_closest_approach(ocp: Ocp, result: sqp.SqpResult) -> float:
    states = result.states
    return min(
        dense_min(states[0, k], result.inputs[0, k], states[1, k], result.inputs[1, k], 30.0)
        for k in range(ocp.horizon)
    )


def test_samples_only_plan_dips_below_separation_between_samples() -> None:
    ocp = crossing_pair(closest=False)
    result = sqp.solve(ocp)
    assert result.ok and result.violation <= sqp.FEASIBLE_M
    samples = np.linalg.norm(result.states[0, :, :2] - result.states[1, :, :2], axis=-1)
    assert samples.min() >= DELTA - 1e-3
    assert plan_closest_approach(ocp, result) < DELTA - 100.0


def test_closest_approach_plan_keeps_separation_between_samples() -> None:
    ocp = crossing_pair(closest=True)
    result = sqp.solve(ocp)
    # like the samples-only solve, it ends on merit stagnation (linear convergence while the
    # pair's rows are active), feasible
    assert result.ok and result.violation <= sqp.FEASIBLE_M
    assert plan_closest_approach(ocp, result) >= DELTA - 1e-2
    # the same plan checked by the OCP's own violation
    assert ocp.violation(result.states) <= sqp.FEASIBLE_M


def test_closest_approach_changes_nothing_for_one_aircraft() -> None:
    ocp = make_ocp([0, 0, 200, EAST], [300 * KM, 0], horizon=8)
    a = sqp.solve(ocp)
    b = sqp.solve(dataclasses.replace(ocp, closest_approach=True))
    assert np.array_equal(a.inputs, b.inputs)


def test_conflict_clusters_group_the_aircraft_that_pair_rows_join() -> None:
    from atcctl.control.ocp.sparsity import conflict_clusters

    km = 1000.0
    east, west = math.pi / 2, -math.pi / 2
    # 0 and 1 head-on; 2 far north alone; 3 and 4 head-on far south
    ocp = make_ocp(
        [
            [0, 0, 200, east],
            [100 * km, 0, 200, west],
            [0, 300 * km, 200, east],
            [0, -300 * km, 200, east],
            [100 * km, -300 * km, 200, west],
        ],
        np.array(
            [[100 * km, 0], [0, 0], [100 * km, 300 * km], [100 * km, -300 * km], [0, -300 * km]]
        ),
        horizon=12,
        separation_m=9260.0,
    )
    straight = np.zeros((5, 12, 2))
    groups = conflict_clusters(ocp, straight)
    assert [g.tolist() for g in groups] == [[0, 1], [2], [3, 4]]
    assert [
        g.tolist() for g in conflict_clusters(dataclasses.replace(ocp, separation_m=None), straight)
    ] == [[0, 1, 2, 3, 4]]


def test_subset_keeps_the_chosen_aircraft_and_their_setpoints() -> None:
    ocp = make_ocp(
        np.array([[0, 0, 200, 0.0], [1000, 0, 200, 0.0], [2000, 0, 200, 0.0]]),
        np.array([[0, 1e5], [1000, 1e5], [2000, 1e5]]),
        setpoints=[(0, 2, (0.0, 12000.0), 500.0), (2, 3, (2000.0, 18000.0), 400.0)],
    )
    sub = ocp.subset(np.array([0, 2]))
    assert sub.n_aircraft == 2
    np.testing.assert_array_equal(sub.x0, ocp.x0[[0, 2]])
    np.testing.assert_array_equal(sub.targets, ocp.targets[[0, 2]])
    assert sub.sp_aircraft.tolist() == [0, 1]
    assert sub.sp_step.tolist() == [2, 3]
    np.testing.assert_array_equal(sub.sp_radius, [500.0, 400.0])
    only_second = ocp.subset(np.array([1]))
    assert only_second.sp_aircraft.size == 0


def test_give_way_is_decided_by_who_has_the_other_on_its_right() -> None:
    """Per pair: +1 when the first aircraft gives way, -1 the second, 0 undecided."""
    deg = np.pi / 180
    horizon = 600.0

    def state(x_km: float, y_km: float, heading_deg: float) -> list[float]:
        return [1000 * x_km, 1000 * y_km, 200.0, heading_deg * deg]

    # converging at 60°, meeting at the origin after 300 s: A (from the south-west, heading 30°)
    # has B (from the south-east, heading -30°) on its right: A gives way
    a, b = state(-30, -51.96, 30), state(30, -51.96, -30)
    assert give_way(np.array([a, b]), horizon, 9260.0).tolist() == [1.0]
    assert give_way(np.array([b, a]), horizon, 9260.0).tolist() == [-1.0]
    # head-on on one line, an overtake on one line, and a conflict beyond the horizon: undecided
    head_on = np.array([state(-60, 0, 90), state(60, 0, -90)])
    overtake = np.array([state(0, 0, 90), [20_000.0, 0.0, 150.0, 90 * deg]])
    assert give_way(head_on, horizon, 9260.0).tolist() == [0.0]
    assert give_way(overtake, horizon, 9260.0).tolist() == [0.0]
    assert give_way(np.array([a, b]), 200.0, 9260.0).tolist() == [0.0]


def test_chord_minima_keep_the_minimum_between_samples_head_on_and_side_by_side() -> None:
    from atcctl.control.ocp import chord_minima

    # 0 and 1 head-on, 1 and 2 side by side 20 km apart at the same speed and heading
    ocp = make_ocp(
        [[0, 0, 200, EAST], [100 * KM, 0, 200, WEST], [100 * KM, 20 * KM, 200, WEST]],
        [[300 * KM, 0], [-200 * KM, 0], [-200 * KM, 20 * KM]],
        horizon=6,
        separation_m=11_200.0,
    )
    minima = chord_minima(ocp.rollout(np.zeros((3, 6, 2))), 9_480.0, 11_200.0)
    assert minima.shape == (3, 6)
    head_on = math.hypot(9_480.0, 200.0 * 30.0)  # c/2 = v·c: eq. 34's margin, above the cap
    np.testing.assert_allclose(minima[0], min(head_on, 11_200.0))
    np.testing.assert_allclose(minima[2], 9_480.0)  # pair (1, 2): no relative motion
    # the pair minima are what the violation and the rows measure against
    tight = dataclasses.replace(ocp, pair_minimum_m=minima)
    d = tight.pair_distances(tight.rollout(np.zeros((3, 6, 2))))
    np.testing.assert_allclose(
        tight.violation_terms(tight.rollout(np.zeros((3, 6, 2))))["separation"],
        np.maximum(0.0, minima - d),
    )


def test_pair_minima_equal_to_the_scalar_build_the_same_qp() -> None:
    from atcctl.control.ocp import QpBuilder

    ocp = crossing_pair(closest=True)
    assert ocp.separation_m is not None
    same = dataclasses.replace(ocp, pair_minimum_m=np.full((1, ocp.horizon), ocp.separation_m))
    inputs = np.zeros((2, ocp.horizon, 2))
    states = ocp.rollout(inputs)
    costates = ocp.adjoint_costates(inputs, states)
    a = QpBuilder(ocp).build(inputs, states, costates, None)
    b = QpBuilder(same).build(inputs, states, costates, None)
    assert (a.G != b.G).nnz == 0
    np.testing.assert_array_equal(a.h, b.h)


def test_subset_keeps_the_pair_minima_of_the_chosen_aircraft() -> None:
    ocp = make_ocp(
        np.array([[0, 0, 200, 0.0], [1000, 0, 200, 0.0], [2000, 0, 200, 0.0]]),
        np.array([[0, 1e5], [1000, 1e5], [2000, 1e5]]),
        horizon=2,
        separation_m=10_000.0,
    )
    # pairs (0, 1), (0, 2), (1, 2)
    minima = np.array([[9_000.0, 9_100.0], [9_200.0, 9_300.0], [9_400.0, 9_500.0]])
    ocp = dataclasses.replace(ocp, pair_minimum_m=minima)
    np.testing.assert_array_equal(ocp.subset(np.array([2, 0])).pair_minimum_m, minima[[1]])
    np.testing.assert_array_equal(ocp.subset(np.array([1, 2])).pair_minimum_m, minima[[2]])
    with pytest.raises(ValueError, match="at most separation_m"):
        dataclasses.replace(ocp, pair_minimum_m=minima + 1_000.0)


def test_go_around_replaces_only_a_destination_inside_the_tightest_turn() -> None:
    """Heading north at the origin, a 20 km turn radius and a 5 km arrival radius: the
    right-hand circle is centred at (20, 0) km. A destination nearer its centre than 17 km
    (R less 0.6 of the arrival radius) is replaced by the point 100 km ahead; one the turn
    passes within 3 km of, or one ahead, or one outside both circles, is kept."""
    x0 = np.zeros((6, 4))  # heading 0: north
    km = 1000.0
    targets = km * np.array(
        [
            [6.0, 0.0],  # abeam on the right, 14 km from the centre: inside
            [-6.0, 2.0],  # abeam on the left, inside the left-hand circle
            [2.5, 0.0],  # abeam, 17.5 km from the centre: the turn passes within 2.5 km
            [0.0, 50.0],  # straight ahead
            [3.0, -60.0],  # far behind: a turn back reaches it
            [45.0, 0.0],  # outside the right-hand circle
        ]
    )
    out = go_around(x0, targets, 20 * km, 5 * km, 100 * km)
    np.testing.assert_array_equal(out[:2], [[0.0, 100 * km], [0.0, 100 * km]])
    np.testing.assert_array_equal(out[2:], targets[2:])


def test_go_around_follows_the_heading_and_needs_a_turn_wider_than_the_arrival() -> None:
    """Heading east (90°), a destination 6 km to the south (on the right) goes around to a
    point ahead, to the east; a turn radius within the arrival radius reaches everything."""
    x0 = np.array([[1000.0, 2000.0, 200.0, math.pi / 2]])
    target = np.array([[1000.0, -4000.0]])
    out = go_around(x0, target, 20_000.0, 5000.0, 50_000.0)
    np.testing.assert_allclose(out, [[51_000.0, 2000.0]], atol=1e-9)
    np.testing.assert_array_equal(go_around(x0, target, 4000.0, 5000.0, 50_000.0), target)


def test_the_hessian_has_no_slack_columns_so_a_linearization_gives_the_kkt_residual() -> None:
    # sqp._kkt_residual leaves out P·x: at the reference point (zero steps, the L1 slacks at
    # their values) it is exactly zero when P has no entries in the slacks' columns
    from atcctl.control.ocp import QpBuilder
    from atcctl.model.scenario import Weights

    ocp = dataclasses.replace(
        crossing_pair(closest=True),
        weights=Weights(destination=1.0, turn=0.5, turn_change=2.0, accel=0.1, accel_change=1.0),
    )
    inputs = np.zeros((2, ocp.horizon, 2))
    inputs[0, :3, 1] = 0.004
    inputs[1, 2:5, 0] = 0.2
    inputs = ocp.clip(inputs)
    states = ocp.rollout(inputs)
    costates = ocp.adjoint_costates(inputs, states)
    builder = QpBuilder(ocp)
    qp = builder.build(inputs, states, costates, None)
    point = builder.reference_point(inputs)
    assert np.count_nonzero(point) > 0  # the slacks are at |u| and |Δu|
    assert np.count_nonzero(qp.P @ point) == 0
    lin = builder.linearize(inputs, states, None)
    again = builder.with_hessian(lin, inputs, states, costates)
    assert (again.P != qp.P).nnz == 0 and (again.G != qp.G).nnz == 0
    np.testing.assert_array_equal(again.q, qp.q)
    np.testing.assert_array_equal(again.h, qp.h)
