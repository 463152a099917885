"""Each metric against a hand-made plant path with a known answer, and against an independent
brute-force recomputation (tests/sim/exact.py) on hand-made and flown paths: distances to a
millimetre, interval edges and arrival times to a microsecond."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pytest
from numpy.typing import NDArray

from atcctl.model import dynamics
from atcctl.model.fuel import fuel_burned_kg
from atcctl.model.resolve import derive_controller
from atcctl.model.results import Intrusion, SeparationLoss
from atcctl.model.scenario import Scenario
from atcctl.sim.metrics import (
    BOUNDARY_M,
    PlantPath,
    aircraft_metrics,
    conflicts,
    intrusions,
    run_metrics,
    separation_losses,
)
from atcctl.sim.run import RunResult, run
from tests.conftest import EXAMPLES
from tests.sim import exact
from tests.sim.conftest import compile_scenario

Array = NDArray[np.float64]
DEG = math.pi / 180.0
EAST, NORTH = 90 * DEG, 0.0


def scenario_with(aircraft: str, forbidden: str = "") -> Scenario:
    return compile_scenario(
        f"""
scenario "metrics" {{ step 5 s  separation 5 nm }}
{aircraft}
{forbidden}
layer l {{ period 10 s; horizon 4; speed 200 m/s; turn ±0.5 deg/s }}
controller sl {{ layer l }}
"""
    )


def straight(
    x0: float, y0: float, heading: float, speed: float, times_s: Array
) -> tuple[Array, Array]:
    """States (T, 4) and held inputs (T, 2) of straight flight at constant speed."""
    t = times_s - times_s[0]
    states = np.stack(
        [
            x0 + speed * t * math.sin(heading),
            y0 + speed * t * math.cos(heading),
            np.full_like(t, speed),
            np.full_like(t, heading),
        ],
        axis=-1,
    )
    return states, np.zeros((t.size, 2))


def path_of(
    times_ms: NDArray[np.int64], names: list[str], *tracks: tuple[Array, Array]
) -> PlantPath:
    return PlantPath(
        times_ms=times_ms,
        names=names,
        states=np.stack([s for s, _ in tracks], axis=1),
        inputs=np.stack([u for _, u in tracks], axis=1),
    )


# --- intrusion on the continuous path -------------------------------------------------------

R = 50_000.0
DEPTH = 1.0
# The chord from x = −500 m to x = 500 m (one 5 s plant step at 200 m/s along y = 0) passes
# DEPTH inside a circle of radius R whose centre is above x = CX; CX is half an interval off a
# 32-point grid of the step (where sampling the arc alone errs most), both samples are outside.
SUBSAMPLE_M = 1000.0 / 32
CX = -500.0 + 19.5 * SUBSAMPLE_M
MM = 1e-3  # m: distances agree to a millimetre
US = 1e-6  # s: interval edges and arrivals to a microsecond


def grazing_path() -> tuple[PlantPath, Scenario]:
    scenario = scenario_with(
        "aircraft AC1 { position (-1500, 0) m  heading 90 deg  speed 200 m/s"
        "  destination (100, 0) km }",
        f"forbidden graze {{ center ({CX}, {R - DEPTH}) m  radius {R / 1000} km }}",
    )
    times_ms = np.arange(0, 20_001, 5000, dtype=np.int64)
    path = path_of(times_ms, ["AC1"], straight(-1500.0, 0.0, EAST, 200.0, times_ms / 1000.0))
    return path, scenario


def test_a_chord_between_two_outside_samples_intrudes_by_the_known_depth() -> None:
    path, scenario = grazing_path()
    area = scenario.forbidden[0]
    at_samples = np.hypot(path.states[:, 0, 0] - CX, path.states[:, 0, 1] - (R - DEPTH))
    assert (at_samples > area.radius_m).all()  # no sample is inside

    (interval,) = intrusions(path, scenario)
    assert interval.subject == ("AC1", "graze")
    assert interval.extreme_m == pytest.approx(DEPTH, abs=MM)
    # inside while |x − CX| < √(R² − (R − DEPTH)²); x = −1500 m + 200 m/s · t
    half = math.sqrt(R**2 - (R - DEPTH) ** 2)
    assert interval.start_s == pytest.approx((CX - half + 1500.0) / 200.0, abs=US)
    assert interval.end_s == pytest.approx((CX + half + 1500.0) / 200.0, abs=US)
    assert 5.0 < interval.start_s < interval.end_s < 10.0

    metrics = run_metrics(path, scenario, [None], [], [], False)
    assert metrics.max_intrusion_m == interval.extreme_m
    assert [i.to_json() for i in metrics.intrusions] == [
        {
            "subject": ["AC1", "graze"],
            "start_s": interval.start_s,
            "end_s": interval.end_s,
            "max_m": interval.extreme_m,
        }
    ]


def test_a_turning_arc_between_two_outside_samples_intrudes_by_the_known_depth() -> None:
    """A constant turn bulges into a circle that the chord and both samples miss. The arc is a
    circle of radius ρ = v/β about C; its closest approach to the area's centre F is |CF| − ρ."""
    v, beta, depth, radius = 200.0, 0.5 * DEG, 300.0, 20_000.0
    rho = v / beta
    c = np.array([0.0, -rho])  # from (0, 0) heading east, turning right
    toward = np.array([math.sin(135 * DEG), -math.cos(135 * DEG)])  # p − C at heading 135°
    f = c + (rho + radius - depth) * toward
    scenario = scenario_with(
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (0, -100) km }",
        f"forbidden bulge {{ center ({f[0]}, {f[1]}) m  radius {radius} m }}",
    )
    times_ms = np.array([0, 60_000, 120_000, 180_000], dtype=np.int64)
    inputs = np.tile([0.0, beta], (len(times_ms) - 1, 1))
    states = dynamics.rollout(np.array([0.0, 0.0, v, EAST]), inputs, 60.0)
    held = np.vstack([inputs, [[0.0, beta]]])
    path = path_of(times_ms, ["AC1"], (states, held))
    # heading 135° is reached at 90 s, between the samples at 60 s and 120 s
    assert (np.hypot(states[:, 0] - f[0], states[:, 1] - f[1]) > radius).all()

    (interval,) = intrusions(path, scenario)
    assert interval.extreme_m == pytest.approx(depth, abs=MM)
    # |p − F|² = |CF|² + ρ² − 2ρ|CF| cos ψ, ψ = β·|t − 90 s| the angle between p − C and F − C
    cf = rho + radius - depth
    psi = math.acos((cf**2 + rho**2 - radius**2) / (2 * rho * cf))
    assert interval.start_s == pytest.approx(90.0 - psi / beta, abs=US)
    assert interval.end_s == pytest.approx(90.0 + psi / beta, abs=US)
    assert 60.0 < interval.start_s < 90.0 < interval.end_s < 120.0


def test_a_path_outside_every_area_has_no_intrusion() -> None:
    scenario = scenario_with(
        "aircraft AC1 { position (-1500, 0) m  heading 90 deg  speed 200 m/s"
        "  destination (100, 0) km }",
        f"forbidden clear {{ center ({CX}, {R + 1.0}) m  radius {R / 1000} km }}",
    )
    times_ms = np.arange(0, 20_001, 5000, dtype=np.int64)
    path = path_of(times_ms, ["AC1"], straight(-1500.0, 0.0, EAST, 200.0, times_ms / 1000.0))
    assert intrusions(path, scenario) == []
    assert run_metrics(path, scenario, [None], [], [], False).max_intrusion_m == 0.0


# --- separation: closest approach between samples, loss-of-separation intervals ------------

DELTA = 5 * 1852.0
# A flies east along y = 0, B north along x = 0, both at 200 m/s, sampled every 5 s:
# r(t) = p_A − p_B = (A0 + 200 t, B0 − 200 t), closest at t* = (B0 − A0)/400 with
# |r| = |A0 + B0|/√2. A0, B0 put t* half an interval off a 32-point grid of the step.
A0, B0 = -44_505.0, 56_526.0
T_STAR = (B0 - A0) / 400.0
D_MIN = abs(A0 + B0) / math.sqrt(2.0)
W = 200.0 * math.sqrt(2.0)  # relative speed


def crossing_path() -> PlantPath:
    times_ms = np.arange(0, 500_001, 5000, dtype=np.int64)
    t = times_ms / 1000.0
    return path_of(
        times_ms,
        ["A", "B"],
        straight(A0, 0.0, EAST, 200.0, t),
        straight(0.0, -B0, NORTH, 200.0, t),
    )


def test_crossing_aircraft_closest_approach_between_samples() -> None:
    path = crossing_path()
    assert 250.0 < T_STAR < 255.0 and D_MIN < DELTA
    sampled = np.hypot(*(path.states[:, 0, :2] - path.states[:, 1, :2]).T)
    assert sampled.min() > D_MIN + 20.0  # the samples alone miss the closest approach

    smallest, losses = separation_losses(path, DELTA)
    assert smallest == pytest.approx(D_MIN, abs=MM)
    (loss,) = losses
    assert loss.subject == ("A", "B")
    assert loss.extreme_m == smallest
    # |r(t)|² = D_MIN² + W² (t − t*)² = δ² at t* ± √(δ² − D_MIN²)/W
    half = math.sqrt(DELTA**2 - D_MIN**2) / W
    assert loss.start_s == pytest.approx(T_STAR - half, abs=US)
    assert loss.end_s == pytest.approx(T_STAR + half, abs=US)


def test_a_loss_of_separation_that_no_sample_sees() -> None:
    """Head-on with a 5 km lateral offset, sampled every 60 s: at the samples the pair is always
    more than δ apart, yet they pass 5 km apart halfway between two samples."""
    times_ms = np.arange(0, 900_001, 60_000, dtype=np.int64)
    t = times_ms / 1000.0
    path = path_of(
        times_ms,
        ["A", "B"],
        straight(-150_000.0, 0.0, EAST, 200.0, t),
        straight(102_000.0, 5000.0, -EAST, 200.0, t),
    )
    # abreast at t* = 252 km / 400 m/s = 630 s, halfway between the samples at 600 s and 660 s
    sampled = np.hypot(*(path.states[:, 0, :2] - path.states[:, 1, :2]).T)
    assert sampled.min() > DELTA
    smallest, losses = separation_losses(path, DELTA)
    assert smallest == pytest.approx(5000.0, abs=MM)
    (loss,) = losses
    half = math.sqrt(DELTA**2 - 5000.0**2) / 400.0
    assert loss.start_s == pytest.approx(630.0 - half, abs=US)
    assert loss.end_s == pytest.approx(630.0 + half, abs=US)
    assert loss.to_json() == {
        "pair": ["A", "B"],
        "start_s": loss.start_s,
        "end_s": loss.end_s,
        "min_m": loss.extreme_m,
    }


def test_separation_counts_only_while_both_are_present() -> None:
    path = crossing_path()
    states = path.states.copy()
    states[path.times_ms > 200_000, 1] = np.nan  # B arrived at 200 s, before the conflict
    gone = PlantPath(path.times_ms, path.names, states, path.inputs)
    smallest, losses = separation_losses(gone, DELTA)
    assert losses == []
    expected = math.hypot(A0 + 200 * 200.0, B0 - 200 * 200.0)
    assert smallest == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize(("below_mm", "counts"), [(0.5, False), (2.0, True)])
def test_a_loss_of_separation_counts_from_a_millimetre_below_the_minimum(
    below_mm: float, counts: bool
) -> None:
    """Head-on with a lateral offset just below δ, abreast between two samples: the smallest
    separation is exact either way, the loss counts only when it is deeper than BOUNDARY_M."""
    offset = DELTA - below_mm * 1e-3
    times_ms = np.arange(0, 900_001, 5000, dtype=np.int64)
    t = times_ms / 1000.0
    path = path_of(
        times_ms,
        ["A", "B"],
        straight(-150_000.0, 0.0, EAST, 200.0, t),
        straight(101_000.0, offset, -EAST, 200.0, t),
    )
    smallest, losses = separation_losses(path, DELTA)
    assert smallest == pytest.approx(offset, abs=1e-6)
    assert [loss.extreme_m for loss in losses] == ([smallest] if counts else [])
    assert BOUNDARY_M == 1e-3


def test_min_separation_is_none_for_one_aircraft() -> None:
    path, scenario = grazing_path()
    assert separation_losses(path, DELTA) == (None, [])
    metrics = run_metrics(path, scenario, [None], [], [], False)
    assert metrics.min_separation_m is None and metrics.los_events == ()


# --- per aircraft: path length, final distance, arrival, fuel -------------------------------


def test_path_length_of_an_accelerating_turning_aircraft() -> None:
    scenario = scenario_with(
        "aircraft AC1 { position (0, 0) km  heading 0 deg  speed 180 m/s"
        "  destination (0, 300) km }\n"
        "aircraft AC2 { position (50, 0) km  heading 0 deg  speed 240 m/s"
        "  destination (50, 300) km }"
    )
    h, steps = 10.0, 20
    times_ms = np.arange(0, steps * 10_000 + 1, 10_000, dtype=np.int64)
    u1 = np.tile([0.5, 0.2 * DEG], (steps, 1))  # speeding up while turning
    u2 = np.tile([-0.3, 0.0], (steps, 1))  # slowing down, straight
    s1 = dynamics.rollout(np.array([0.0, 0.0, 180.0, 0.0]), u1, h)
    s2 = dynamics.rollout(np.array([50_000.0, 0.0, 240.0, 0.0]), u2, h)
    path = path_of(
        times_ms, ["AC1", "AC2"], (s1, np.vstack([u1, u1[-1:]])), (s2, np.vstack([u2, u2[-1:]]))
    )
    m1, m2 = aircraft_metrics(path, scenario, [None, None])
    total = steps * h
    assert m1.path_length_m == pytest.approx(180 * total + 0.5 * 0.5 * total**2, rel=1e-12)
    assert m2.path_length_m == pytest.approx(240 * total - 0.5 * 0.3 * total**2, rel=1e-12)
    # straight: the length is also the distance flown
    assert m2.path_length_m == pytest.approx(s2[-1, 1] - s2[0, 1], rel=1e-12)
    assert m2.final_distance_m == pytest.approx(300_000.0 - s2[-1, 1], rel=1e-12)


def test_arrival_time_final_distance_and_fuel_of_an_aircraft_that_left() -> None:
    scenario = scenario_with(
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (11.5, 0) km }\n"
        "aircraft AC2 { position (0, 30) km  heading 90 deg  speed 200 m/s"
        "  destination (300, 30) km }"
    )
    times_ms = np.arange(0, 60_001, 5000, dtype=np.int64)
    t = times_ms / 1000.0
    a1, a2 = straight(0.0, 0.0, EAST, 200.0, t), straight(0.0, 30_000.0, EAST, 200.0, t)
    a1[0][times_ms > 35_000] = np.nan  # arrived at 35 s, then absent
    a1[1][times_ms > 35_000] = np.nan
    path = path_of(times_ms, ["AC1", "AC2"], a1, a2)
    m1, m2 = aircraft_metrics(path, scenario, [35_000, None])
    assert m1.name == "AC1" and m2.name == "AC2"
    # the plant's arrival sample is at 35 s; 11.5 km − 5 km = 6.5 km at 200 m/s: inside at 32.5 s
    assert m1.arrival_time_s == pytest.approx(32.5, abs=1e-6) and m2.arrival_time_s is None
    assert m1.path_length_m == pytest.approx(7000.0, rel=1e-12)  # only while present
    assert m2.path_length_m == pytest.approx(12_000.0, rel=1e-12)
    assert m1.final_distance_m == pytest.approx(4500.0, rel=1e-12)
    assert m2.final_distance_m == pytest.approx(288_000.0, rel=1e-12)
    present = t <= 35.0
    expected_fuel = fuel_burned_kg(t[present], np.full(present.sum(), 200.0), np.zeros(8))
    assert m1.fuel_kg == pytest.approx(float(expected_fuel), rel=1e-12)
    assert 0.0 < m1.fuel_kg < m2.fuel_kg
    # AC1 flew its direct flight: no extra path, no delay; AC2 has not arrived: neither
    assert m1.extra_path_m == pytest.approx(0.0, abs=MM)
    assert m1.delay_s == pytest.approx(0.0, abs=US)
    assert m2.direct_m == pytest.approx(295_000.0, rel=1e-12)
    assert m2.extra_path_m is None and m2.delay_s is None


# --- against an exact recomputation: closed forms and brute force ----------------------------


def assert_intervals_agree(
    got: Sequence[Intrusion] | Sequence[SeparationLoss],
    expected: list[tuple[float, float, float]],
    extreme: Callable[[float], float] = lambda d: d,
) -> None:
    """Each interval's edges to a microsecond, its extreme to a millimetre."""
    assert len(got) == len(expected), (got, expected)
    for interval, (start, end, closest) in zip(got, expected, strict=True):
        assert interval.start_s == pytest.approx(start, abs=US)
        assert interval.end_s == pytest.approx(end, abs=US)
        assert interval.extreme_m == pytest.approx(extreme(closest), abs=MM)


def circling(
    x0: float, y0: float, heading: float, speed: float, turn: float, times_s: Array
) -> tuple[Array, Array]:
    """States and held inputs of a constant turn, sampled from its closed form."""
    positions = exact.circle(x0, y0, heading, speed, turn)(times_s)
    states = np.column_stack([positions, np.full(times_s.size, speed), heading + turn * times_s])
    return states, np.tile([0.0, turn], (times_s.size, 1))


def test_a_collision_midway_between_two_samples_is_a_distance_of_zero() -> None:
    """Head-on along y = 0 at 200 m/s each, meeting at 252.578125 s: between the samples at 250
    and 255 s, and half an interval off a 32-point grid of that step (sampling alone said 31 m)."""
    t_meet = 252.578125
    times_ms = np.arange(0, 500_001, 5000, dtype=np.int64)
    t = times_ms / 1000.0
    path = path_of(
        times_ms,
        ["A", "B"],
        straight(-200.0 * t_meet, 0.0, EAST, 200.0, t),
        straight(200.0 * t_meet, 0.0, -EAST, 200.0, t),
    )
    sampled = np.hypot(*(path.states[:, 0, :2] - path.states[:, 1, :2]).T)
    assert sampled.min() > 400.0
    smallest, losses = separation_losses(path, DELTA)
    assert smallest is not None and smallest < MM
    # |r| = 400 m/s · |t − t_meet|
    assert_intervals_agree(losses, [(t_meet - DELTA / 400.0, t_meet + DELTA / 400.0, 0.0)])


def test_a_turning_aircraft_hit_between_samples_by_a_straight_one() -> None:
    """A turns right at 0.5 deg/s; B flies straight through the point A reaches at 97.3 s, and is
    there at the same instant, every 10 s sampled."""
    t_hit, beta = 97.3, 0.5 * DEG
    a = exact.circle(0.0, 0.0, EAST, 200.0, beta)
    hit = a(np.array([t_hit]))[0]
    heading_b = 20 * DEG
    b0 = hit - 230.0 * t_hit * np.array([math.sin(heading_b), math.cos(heading_b)])
    times_ms = np.arange(0, 200_001, 10_000, dtype=np.int64)
    t = times_ms / 1000.0
    path = path_of(
        times_ms,
        ["A", "B"],
        circling(0.0, 0.0, EAST, 200.0, beta, t),
        straight(float(b0[0]), float(b0[1]), heading_b, 230.0, t),
    )
    smallest, losses = separation_losses(path, DELTA)
    assert smallest is not None and smallest < MM
    b = exact.straight_line(float(b0[0]), float(b0[1]), heading_b, 230.0)
    reference, expected = exact.separation(lambda s: a(s) - b(s), t, DELTA, 430.0)
    assert reference < MM
    assert_intervals_agree(losses, expected)
    assert expected[0][0] < t_hit < expected[0][1]


def test_two_turning_aircraft_agree_with_brute_force() -> None:
    """Two constant turns, one left, one right, sampled every 20 s, pass 2.6 km apart."""
    times_ms = np.arange(0, 400_001, 20_000, dtype=np.int64)
    t = times_ms / 1000.0
    a = (0.0, 0.0, EAST, 200.0, 0.4 * DEG)
    b = (60_000.0, -2_600.0, -EAST, 220.0, -0.3 * DEG)
    path = path_of(times_ms, ["A", "B"], circling(*a, t), circling(*b, t))
    ca, cb = exact.circle(*a), exact.circle(*b)
    reference, expected = exact.separation(lambda s: ca(s) - cb(s), t, DELTA, 420.0)
    smallest, losses = separation_losses(path, DELTA)
    assert smallest == pytest.approx(reference, abs=MM)
    assert 100.0 < reference < DELTA
    assert_intervals_agree(losses, expected)


def test_an_intrusion_by_a_turning_arc_agrees_with_brute_force() -> None:
    """A constant turn through a circle, sampled every 30 s, both in and out between samples."""
    v, beta = 200.0, 0.8 * DEG
    centre = exact.circle(0.0, 0.0, NORTH, v, beta)(np.array([100.0]))[0] + [3000.0, 0.0]
    scenario = scenario_with(
        "aircraft AC1 { position (0, 0) km  heading 0 deg  speed 200 m/s"
        "  destination (0, -100) km }",
        f"forbidden F {{ center ({centre[0]}, {centre[1]}) m  radius 8 km }}",
    )
    times_ms = np.arange(0, 300_001, 30_000, dtype=np.int64)
    t = times_ms / 1000.0
    path = path_of(times_ms, ["AC1"], circling(0.0, 0.0, NORTH, v, beta, t))
    arc = exact.circle(0.0, 0.0, NORTH, v, beta)
    _, expected = exact.separation(lambda s: arc(s) - centre, t, 8000.0, v)
    got = intrusions(path, scenario)
    assert len(expected) == 1 and expected[0][2] < 8000.0 - 4000.0
    assert_intervals_agree(got, expected, lambda d: 8000.0 - d)


def shortened_run(example: str, duration: str, minutes: int, name: str) -> RunResult:
    source = (EXAMPLES / example).read_text()
    assert duration in source
    scenario = compile_scenario(
        source.replace(duration, f"{duration.split()[0]}    {minutes} min", 1), example
    )
    spec = derive_controller(scenario, name)
    assert spec is not None
    return run(scenario, spec)


@pytest.mark.parametrize(
    ("example", "duration", "minutes", "name"),
    [
        # the collision (AC3-AC4 at 0 m) and two more losses, intrusions at 326-390 s
        ("scenario6_four_aircraft.atc", "duration    45 min", 9, "sl-dc"),
        # a loss of separation at 329-371 s and both arrivals (between 675 and 680 s)
        ("head_on.atc", "duration    15 min", 12, "blc"),
    ],
)
def test_flown_paths_agree_with_brute_force(
    example: str, duration: str, minutes: int, name: str
) -> None:
    result = shortened_run(example, duration, minutes, name)
    metrics = result.metrics
    reference = exact.metrics(result.path, result.scenario, result.arrival_ms, BOUNDARY_M)

    assert metrics.min_separation_m is not None and reference.smallest is not None
    assert metrics.min_separation_m == pytest.approx(reference.smallest, abs=MM)
    assert [x.subject for x in metrics.los_events] == [x[0] for x in reference.losses]
    assert_intervals_agree(metrics.los_events, [x[1:] for x in reference.losses])
    # four aircraft enter the centre within a nanosecond of one another: their order is
    # the rounding's, so both lists are compared in the order of (start to a µs, subject)
    entered = sorted(metrics.intrusions, key=lambda x: (round(x.start_s, 6), x.subject))
    want = sorted(reference.intrusions, key=lambda x: (round(x[1], 6), x[0]))
    assert [x.subject for x in entered] == [x[0] for x in want]
    assert_intervals_agree(entered, [x[1:] for x in want])
    step_s = result.scenario.settings.step_s
    for m, expected, sample_ms in zip(
        metrics.aircraft, reference.arrivals, result.arrival_ms, strict=True
    ):
        got = m.arrival_time_s
        if got is None or expected is None or sample_ms is None:
            assert got is None and expected is None and sample_ms is None
            continue
        assert got == pytest.approx(expected, abs=US)
        # before the plant's arrival sample, within its last step
        assert sample_ms / 1000.0 - step_s < got <= sample_ms / 1000.0
    if example == "scenario6_four_aircraft.atc":
        assert metrics.min_separation_m < MM  # AC3 and AC4 collide
        assert len(metrics.los_events) == 3 and len(metrics.intrusions) == 8
    else:
        assert all(m.arrival_time_s is not None for m in metrics.aircraft)


# --- ATC metrics: extra path, delay, conflicts ----------------------------------------------


def dogleg(times_s: Array) -> tuple[Array, Array]:
    """From (0, 0): 50 s at 60°, 50 s at 120° (back on y = 0 at x = 20·sin 60° km), then east,
    all at 200 m/s; each leg straight, the heading changing at a sample."""
    legs = [(0.0, 60 * DEG), (50.0, 120 * DEG), (100.0, EAST)]  # (from s, heading)
    states = np.zeros((times_s.size, 4))
    x = y = 0.0
    for k, t in enumerate(times_s):
        heading = next(h for s, h in reversed(legs) if t >= s)
        if k:
            dt = t - times_s[k - 1]
            prev = states[k - 1, 3]
            x, y = x + 200.0 * dt * math.sin(prev), y + 200.0 * dt * math.cos(prev)
        states[k] = (x, y, 200.0, heading)
    return states, np.zeros((times_s.size, 2))


def test_extra_path_and_delay_of_a_dogleg_against_the_direct_flight() -> None:
    scenario = scenario_with(
        "aircraft AC1 { position (0, 0) km  heading 60 deg  speed 200 m/s  destination (30, 0) km }"
    )
    times_ms = np.arange(0, 145_001, 5000, dtype=np.int64)
    states, inputs = dogleg(times_ms / 1000.0)
    inside = np.hypot(states[:, 0] - 30_000.0, states[:, 1]) <= 5000.0
    first = int(np.argmax(inside))  # the plant's arrival sample, after which it is absent
    states[first + 1 :], inputs[first + 1 :] = np.nan, np.nan
    path = path_of(times_ms, ["AC1"], (states, inputs))
    (m,) = aircraft_metrics(path, scenario, [int(times_ms[first])])
    legs_x = 20_000.0 * math.sin(60 * DEG)  # 17.32 km east after the dogleg
    arrival = 100.0 + (25_000.0 - legs_x) / 200.0  # crossing x = 25 km on the last leg
    assert m.arrival_time_s == pytest.approx(arrival, abs=US)
    assert m.direct_m == pytest.approx(25_000.0, rel=1e-12)
    assert m.direct_s == pytest.approx(125.0, rel=1e-12)
    assert m.arrival_path_m == pytest.approx(20_000.0 + 25_000.0 - legs_x, abs=MM)
    assert m.extra_path_m == pytest.approx(20_000.0 - legs_x, abs=MM)  # 2.68 km
    assert m.delay_s == pytest.approx(arrival - 125.0, abs=US)
    # the plant flew on to its arrival sample: the path length counts that, the extra path not
    assert m.arrival_path_m is not None and m.path_length_m > m.arrival_path_m + 100.0


def test_conflicts_are_the_pairs_whose_direct_flights_lose_separation() -> None:
    scenario = scenario_with(
        # AC1 and AC2 cross at (50, 0) km at 250 s. AC3 flies parallel to AC1 20 km north: AC2
        # passes it at 14.1 km. AC4 flies north 10 km east of AC2, abreast of it: 10 km; had it
        # flown on it would have passed AC1 at 7.07 km, but it arrives at 175 s, before AC1
        # comes near
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (100, 0) km }\n"
        "aircraft AC2 { position (50, -50) km  heading 0 deg  speed 200 m/s"
        "  destination (50, 50) km }\n"
        "aircraft AC3 { position (0, 20) km  heading 90 deg  speed 200 m/s"
        "  destination (100, 20) km }\n"
        "aircraft AC4 { position (60, -50) km  heading 0 deg  speed 200 m/s"
        "  destination (60, -10) km }"
    )
    assert conflicts(scenario) == (("AC1", "AC2"),)
