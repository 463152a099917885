"""MVP's detection and resolution (atcctl/control/mvp.py): one conflict against the formulas
worked by hand, the head-on tie, the look-ahead, the end of a resolution, and the vectorized
sums against a pair-by-pair transcription of BlueSky's loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.control import mvp
from atcctl.model.scenario import Resolution
from tests.control.conftest import KM, FloatArray

DELTA = 5 * 1852.0  # 5 nm
ZONE = 1.05 * DELTA  # BlueSky's resolution zone, asas_marh = 1.05


def states(*aircraft: tuple[float, float, float, float]) -> FloatArray:
    """(x km, y km, v m/s, heading deg) each → (n, 4) in SI."""
    return np.array([[x * KM, y * KM, v, math.radians(h)] for x, y, v, h in aircraft])


# AC1 from 60 km west flying east, AC2 from 50 km south flying north, both at 200 m/s: they
# would pass 7.07 km apart, inside 5 nm, in 275 s.
CROSSING = states((-60, 0, 200, 90), (0, -50, 200, 0))


def test_one_crossing_conflict_is_resolved_as_the_formulas_say() -> None:
    """mvp.py's formulas for the pair, worked out here number by number: AC2 seen from AC1."""
    rx, ry = 60_000.0, -50_000.0  # AC2 - AC1
    wx, wy = -200.0, 200.0  # v2 - v1
    tcpa = -(rx * wx + ry * wy) / (wx * wx + wy * wy)
    assert tcpa == pytest.approx(275.0)
    cx, cy = rx + wx * tcpa, ry + wy * tcpa  # AC2 relative to AC1 at the closest point
    assert (cx, cy) == pytest.approx((5000.0, 5000.0))
    dcpa = math.hypot(cx, cy)
    dist = math.hypot(rx, ry)
    t_los = tcpa - math.sqrt(DELTA**2 - dcpa**2) / math.hypot(wx, wy)
    # outside the zone: the displacement to the zone's tangent (BlueSky's "erratum")
    erratum = math.cos(math.asin(ZONE / dist) - math.asin(dcpa / dist))
    amount = ZONE / erratum - dcpa
    dvx, dvy = amount * cx / (tcpa * dcpa), amount * cy / (tcpa * dcpa)
    # AC1 moves by −dv, AC2 by +dv: each takes the pair's whole change
    v1 = (200.0 - dvx, 0.0 - dvy)
    v2 = (0.0 + dvx, 200.0 + dvy)

    velocity = mvp.velocities(CROSSING)
    found = mvp.detect(CROSSING[:, :2], velocity, DELTA, 300.0)
    assert found.own.tolist() == [0, 1] and found.intruder.tolist() == [1, 0]
    assert found.tcpa_s == pytest.approx([tcpa, tcpa], rel=1e-12)
    assert found.dcpa_m == pytest.approx([dcpa, dcpa], rel=1e-9)
    assert found.tlos_s == pytest.approx([t_los, t_los], rel=1e-12)
    change = mvp.resolution_change(2, found, ZONE)
    np.testing.assert_allclose(change, [[-dvx, -dvy], [dvx, dvy]], rtol=1e-12, atol=1e-12)
    heading, speed = mvp.commanded(velocity, CROSSING, change, Resolution.BOTH)
    np.testing.assert_allclose(heading, [math.atan2(*v1), math.atan2(*v2)], rtol=1e-12)
    np.testing.assert_allclose(speed, [math.hypot(*v1), math.hypot(*v2)], rtol=1e-12)
    # AC1 turns right (south of east) and slows, AC2 turns right (east of north) and speeds up
    assert math.degrees(heading[0]) > 90.0 and speed[0] < 200.0
    assert math.degrees(heading[1]) > 0.0 and speed[1] > 200.0


def test_heading_or_speed_alone_keep_the_other() -> None:
    velocity = mvp.velocities(CROSSING)
    found = mvp.detect(CROSSING[:, :2], velocity, DELTA, 300.0)
    change = mvp.resolution_change(2, found, ZONE)
    both = mvp.commanded(velocity, CROSSING, change, Resolution.BOTH)
    heading = mvp.commanded(velocity, CROSSING, change, Resolution.HEADING)
    speed = mvp.commanded(velocity, CROSSING, change, Resolution.SPEED)
    np.testing.assert_array_equal(heading[0], both[0])
    np.testing.assert_array_equal(heading[1], CROSSING[:, 2])
    np.testing.assert_array_equal(speed[0], CROSSING[:, 3])
    np.testing.assert_array_equal(speed[1], both[1])


def test_a_head_on_tie_turns_both_aircraft_left_as_bluesky_does() -> None:
    """dcpa = 0: BlueSky takes it 10 m across the relative position, (y, −x)/|r|·10. From AC1
    (flying east, AC2 east of it) that is 10 m south, so AC1 moves north: a left turn; AC2,
    mirrored, moves south: a left turn too."""
    head_on = states((0, 0, 200, 90), (140, 0, 200, -90))
    velocity = mvp.velocities(head_on)
    found = mvp.detect(head_on[:, :2], velocity, DELTA, 400.0)
    assert found.dcpa_m == pytest.approx([0.0, 0.0], abs=1e-6)
    change = mvp.resolution_change(2, found, ZONE)
    tcpa, dist = 350.0, 140_000.0
    erratum = math.cos(math.asin(ZONE / dist) - math.asin(10.0 / dist))
    north = (ZONE / erratum - 10.0) * 10.0 / (tcpa * 10.0)
    np.testing.assert_allclose(change, [[0.0, north], [0.0, -north]], atol=1e-9)
    heading, _ = mvp.commanded(velocity, head_on, change, Resolution.HEADING)
    assert math.degrees(heading[0]) < 90.0 and math.degrees(heading[1]) < -90.0


def test_the_look_ahead_is_on_the_loss_of_separation_not_the_closest_point() -> None:
    velocity = mvp.velocities(CROSSING)
    t_los = float(mvp.detect(CROSSING[:, :2], velocity, DELTA, 300.0).tlos_s[0])
    assert 250.0 < t_los < 275.0
    assert not mvp.detect(CROSSING[:, :2], velocity, DELTA, t_los - 0.01).any
    assert mvp.detect(CROSSING[:, :2], velocity, DELTA, t_los + 0.01).any
    # past the closest point the conflict is over, inside the zone it is not
    later = CROSSING.copy()
    later[:, :2] += velocity * 300.0
    assert not mvp.detect(later[:, :2], velocity, DELTA, 300.0).any
    at_cpa = CROSSING.copy()
    at_cpa[:, :2] += velocity * 275.0
    assert mvp.detect(at_cpa[:, :2], velocity, DELTA, 300.0).any
    # an aircraft that is not present takes no part
    gone = np.array([True, False])
    assert not mvp.detect(CROSSING[:, :2], velocity, DELTA, 300.0, gone).any


def test_a_resolution_ends_past_the_closest_point_and_clear_of_the_zone() -> None:
    pairs = np.array([[False, True], [True, False]])
    present = np.array([True, True])
    velocity = mvp.velocities(CROSSING)

    def flags(at_s: float) -> tuple[list[bool], list[bool]]:
        positions = CROSSING[:, :2] + velocity * at_s
        keep, had, keeps = mvp.still_resolving(pairs, positions, velocity, present, DELTA, 1.05)
        assert had.tolist() == [True, True]
        return keeps.tolist(), keep[0].tolist()

    assert flags(100.0) == ([True, True], [False, True])  # before the closest point
    assert flags(280.0) == ([True, True], [False, True])  # past it, but within δ
    assert flags(400.0) == ([False, False], [False, False])  # past it and clear
    # an intruder that has arrived ends its pairs, an own aircraft that has left sets nothing
    keep, had, keeps = mvp.still_resolving(
        pairs, CROSSING[:, :2], velocity, np.array([True, False]), DELTA, 1.05
    )
    assert not keep.any() and had.tolist() == [True, False] and not keeps.any()


def test_bouncing_pairs_keep_resolving_past_their_closest_point() -> None:
    """Nearly parallel tracks (within 30°) within δ·margin: resolution.py's bouncing."""
    side = states((0, 0, 200, 90), (0, 9.5, 200, 80))  # 9.5 km apart, diverging: past CPA
    velocity = mvp.velocities(side)
    pairs = np.array([[False, True], [True, False]])
    _, _, keeps = mvp.still_resolving(pairs, side[:, :2], velocity, np.ones(2, bool), DELTA, 1.05)
    assert keeps.tolist() == [True, True]
    wide = states((0, 0, 200, 90), (0, 9.5, 200, 40))
    velocity = mvp.velocities(wide)
    _, _, keeps = mvp.still_resolving(pairs, wide[:, :2], velocity, np.ones(2, bool), DELTA, 1.05)
    assert keeps.tolist() == [False, False]


def bluesky_loop(positions: FloatArray, velocity: FloatArray, lookahead_s: float) -> FloatArray:
    """statebased.py and mvp.py transcribed pair by pair, as BlueSky loops over confpairs."""
    n = len(positions)
    dv = np.zeros((n, 2))
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            drel = positions[j] - positions[i]
            vrel = velocity[j] - velocity[i]
            dist = math.hypot(*drel)
            v2 = max(float(vrel @ vrel), 1e-6)
            tcpa = -float(vrel @ drel) / v2
            dcpa2 = abs(dist * dist - tcpa * tcpa * v2)
            if dcpa2 >= DELTA**2:
                continue
            half = math.sqrt(DELTA**2 - dcpa2) / math.sqrt(v2)
            if tcpa + half <= 0.0 or tcpa - half >= lookahead_s:
                continue
            dcpa = drel + vrel * tcpa
            dabs = math.hypot(*dcpa)
            intrusion = ZONE - dabs
            if dabs <= 10.0:
                dabs = 10.0
                dcpa = np.array([drel[1] / dist * dabs, -drel[0] / dist * dabs])
            if dist > ZONE and dabs < dist:
                erratum = math.cos(math.asin(ZONE / dist) - math.asin(dabs / dist))
                change = (ZONE / erratum - dabs) * dcpa / (abs(tcpa) * dabs)
            else:
                change = intrusion * dcpa / (abs(tcpa) * dabs)
            dv[i] -= change
    return dv


def test_the_vectorized_sums_are_bluesky_s_loop_over_pairs() -> None:
    """Forty aircraft in a 150 km square, some pairs in conflict, some already within δ."""
    rng = np.random.default_rng(7)
    n = 40
    s = np.column_stack(
        [
            rng.uniform(-75e3, 75e3, n),
            rng.uniform(-75e3, 75e3, n),
            rng.uniform(180.0, 250.0, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )
    velocity = mvp.velocities(s)
    found = mvp.detect(s[:, :2], velocity, DELTA, 300.0)
    assert found.own.size > 10 and (found.distance_m < DELTA).any()
    ours = mvp.resolution_change(n, found, ZONE)
    np.testing.assert_allclose(ours, bluesky_loop(s[:, :2], velocity, 300.0), rtol=1e-9, atol=1e-9)


def test_wrap_takes_a_half_turn_to_the_left() -> None:
    np.testing.assert_allclose(
        mvp.wrap(np.array([math.pi, -math.pi, 3 * math.pi / 2, 0.1])),
        [-math.pi, -math.pi, -math.pi / 2, 0.1],
    )
