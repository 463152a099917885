"""The plant against closed-form arcs, and arrivals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.sim.plant import Plant
from atcctl.sim.run import run
from tests.sim.conftest import KM, compile_scenario, single_level_source

DEG = math.pi / 180.0


def plant_with(aircraft: str, **settings: str) -> Plant:
    return Plant(compile_scenario(single_level_source(aircraft, **settings)))


def fly(plant: Plant, steps: int, dt_s: float) -> np.ndarray:
    """States (steps + 1, n, 4) at every step, starting with the initial state."""
    out = [plant.states.copy()]
    for _ in range(steps):
        plant.step(dt_s)
        out.append(plant.states.copy())
    return np.array(out)


def test_initial_state_is_the_scenario_s() -> None:
    plant = plant_with(
        "aircraft AC1 { position (3, -4) km  heading 30 deg  speed 220 m/s"
        "  destination (300, 0) km }"
    )
    np.testing.assert_array_equal(plant.states, [[3000.0, -4000.0, 220.0, 30 * DEG]])
    np.testing.assert_array_equal(plant.inputs, [[0.0, 0.0]])
    assert plant.names == ["AC1"] and plant.arrival_ms == [None]
    assert list(plant.active_indices()) == [0]


@pytest.mark.parametrize("turn_deg_s", [0.5, -0.5, 3.0])
def test_a_constant_turn_flies_a_circle_of_radius_v_over_beta(turn_deg_s: float) -> None:
    v, phi0, beta = 200.0, 90 * DEG, turn_deg_s * DEG
    x0, y0 = 10 * KM, -20 * KM
    plant = plant_with(
        "aircraft AC1 { position (10, -20) km  heading 90 deg  speed 200 m/s"
        "  destination (500, 0) km }"
    )
    plant.hold(0, np.array([0.0, beta]))
    dt = 1.0
    steps = round(2 * math.pi / abs(beta) / dt) + 7  # a little more than a full circle
    states = fly(plant, steps, dt)[:, 0]
    t = dt * np.arange(steps + 1)
    phi = phi0 + beta * t
    radius = v / beta
    # ẋ = v sin φ, ẏ = v cos φ with φ = φ0 + βt
    x = x0 + radius * (math.cos(phi0) - np.cos(phi))
    y = y0 + radius * (np.sin(phi) - math.sin(phi0))
    np.testing.assert_allclose(states[:, 0], x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(states[:, 1], y, rtol=0, atol=1e-6)
    np.testing.assert_allclose(states[:, 3], phi, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(states[:, 2], v)
    center = np.array([x0 + radius * math.cos(phi0), y0 - radius * math.sin(phi0)])
    np.testing.assert_allclose(
        np.hypot(states[:, 0] - center[0], states[:, 1] - center[1]), abs(radius), atol=1e-6
    )
    # clockwise for β > 0: from heading east the aircraft turns south first
    assert (states[1, 1] < y0) == (beta > 0)


def test_straight_flight_is_a_line_at_constant_speed() -> None:
    plant = plant_with(
        "aircraft AC1 { position (1, 2) km  heading 30 deg  speed 250 m/s"
        "  destination (500, 800) km }"
    )
    states = fly(plant, 400, 5.0)[:, 0]
    t = 5.0 * np.arange(401)
    np.testing.assert_allclose(states[:, 0], 1000 + 250 * t * math.sin(30 * DEG), atol=1e-6)
    np.testing.assert_allclose(states[:, 1], 2000 + 250 * t * math.cos(30 * DEG), atol=1e-6)
    np.testing.assert_array_equal(states[:, 2], 250.0)
    np.testing.assert_array_equal(states[:, 3], 30 * DEG)


def test_constant_acceleration_gives_v_t_plus_half_a_t_squared() -> None:
    plant = plant_with(
        "aircraft AC1 { position (0, 0) km  heading 0 deg  speed 180 m/s  destination (0, 900) km }"
    )
    plant.hold(0, np.array([0.25, 0.0]))
    states = fly(plant, 160, 1.0)[:, 0]
    t = np.arange(161.0)
    np.testing.assert_allclose(states[:, 1], 180 * t + 0.5 * 0.25 * t**2, atol=1e-6)
    np.testing.assert_allclose(states[:, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(states[:, 2], 180 + 0.25 * t, atol=1e-9)


def test_the_integration_is_exact_whatever_the_step() -> None:
    """Held inputs: one 60 s step equals sixty 1 s steps (the arc is exact, not Euler)."""
    source = (
        "aircraft AC1 { position (0, 0) km  heading 45 deg  speed 200 m/s"
        "  destination (500, 0) km }"
    )
    fine, coarse = plant_with(source), plant_with(source)
    for plant in (fine, coarse):
        plant.hold(0, np.array([0.1, 1.5 * DEG]))
    fly(fine, 60, 1.0)
    coarse.step(60.0)
    np.testing.assert_allclose(fine.states, coarse.states, rtol=1e-12, atol=1e-7)


def test_each_aircraft_flies_its_own_held_inputs() -> None:
    plant = plant_with(
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (500, 0) km }\n"
        "aircraft AC2 { position (0, 50) km  heading 90 deg  speed 200 m/s"
        "  destination (500, 50) km }"
    )
    plant.hold(1, np.array([0.0, 0.5 * DEG]))
    plant.step(10.0)
    np.testing.assert_allclose(plant.states[0], [2000.0, 0.0, 200.0, 90 * DEG], atol=1e-9)
    assert plant.states[1, 3] == pytest.approx(95 * DEG)
    assert plant.states[1, 1] < 50 * KM


def test_an_arrived_aircraft_leaves_and_its_arrival_time_is_recorded() -> None:
    plant = plant_with(
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (11.5, 0) km }\n"
        "aircraft AC2 { position (0, 50) km  heading 90 deg  speed 200 m/s"
        "  destination (500, 50) km }",
        extra_settings="arrival 5 km",
    )
    arrived: list[tuple[int, list[int]]] = []
    for t_ms in range(0, 60_001, 5000):
        gone = plant.check_arrivals(t_ms)
        if gone:
            arrived.append((t_ms, gone))
        plant.step(5.0)
    # 11.5 km − 5 km = 6.5 km at 200 m/s: 32.5 s, so the sample at 35 s is the first inside
    assert arrived == [(35_000, [0])]
    assert plant.arrival_ms == [35_000, None]
    assert list(plant.active) == [False, True]
    assert list(plant.active_indices()) == [1]
    # it no longer moves: it stays where it was at its arrival sample (7 km east)
    frozen = plant.states[0].copy()
    plant.step(5.0)
    np.testing.assert_array_equal(plant.states[0], frozen)
    assert frozen[0] == pytest.approx(35 * 200.0)
    assert plant.states[1, 0] == pytest.approx(70 * 200.0)  # 14 steps of 5 s


def test_a_run_removes_arrived_aircraft_and_ends_when_all_have_arrived() -> None:
    scenario = compile_scenario(
        single_level_source(
            "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
            "  destination (11.5, 0) km }\n"
            "aircraft AC2 { position (0, 30) km  heading 90 deg  speed 200 m/s"
            "  destination (21.5, 30) km }",
            duration="10 min",
        )
    )
    result = run(scenario, scenario.controllers[0])
    assert result.arrival_ms == [35_000, 85_000]  # 16.5 km at 200 m/s: 82.5 s → 85 s
    path = result.path
    assert int(path.times_ms[-1]) == 85_000  # the run ended with the last arrival
    k35 = int(np.flatnonzero(path.times_ms == 35_000)[0])
    assert path.present[: k35 + 1, 0].all() and not path.present[k35 + 1 :, 0].any()
    assert path.present[:, 1].all()
    # the plant stops them at those samples; the metrics report when they crossed the radius
    arrivals = [a.arrival_time_s for a in result.metrics.aircraft]
    assert arrivals == [pytest.approx(32.5, abs=1e-6), pytest.approx(82.5, abs=1e-6)]
    assert result.metrics.simulated_s == 85.0
    assert all(a.final_distance_m <= 5 * KM for a in result.metrics.aircraft)
