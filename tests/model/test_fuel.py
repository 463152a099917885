"""Tests for atcctl.model.fuel: the B747 fuel-flow model of thesis eqs. 2.9–2.13."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcctl.model.fuel import AircraftFuelParams, fuel_burned_kg, fuel_flow_kg_s, thrust_ratio

B747 = AircraftFuelParams()


def test_defaults_are_table_c1_decentralized_values() -> None:
    p = B747
    assert (p.wing_area_m2, p.air_density_kg_m3, p.mass_kg) == (525.6, 0.4582095, 289600.0)
    assert (p.induced_drag_factor, p.zero_lift_drag_coefficient) == (0.052, 0.028)
    assert (p.n_engines, p.static_thrust_n, p.g0) == (4, 249100.0, 9.80665)
    assert (p.fuel_coeff_a, p.fuel_coeff_b, p.fuel_coeff_c) == (
        0.2929572527069425,
        2.0063275516141754,
        0.0303064648693873,
    )


def test_one_state_by_hand() -> None:
    v, a = 230.0, 0.2
    q_s = 0.5 * 0.4582095 * v**2 * 525.6  # ½ρV²S = 6 370 083.5 N
    c_l = 289600.0 * 9.80665 / q_s  # 0.445835
    drag = q_s * (0.028 + 0.052 * c_l**2)  # 244 203 N
    thrust = drag + 289600.0 * a  # 302 123 N
    t_ratio = thrust / (4 * 249100.0)  # 0.303215
    flow = 4 * (0.2929572527069425 * t_ratio**2 + 2.0063275516141754 * t_ratio + 0.0303064648693873)
    assert flow == pytest.approx(2.662357, rel=1e-6)  # kg/s for the aircraft, ≈ 9.6 t/h
    assert float(fuel_flow_kg_s(v, a)) == pytest.approx(flow, rel=1e-14)
    assert float(thrust_ratio(v, a)) == pytest.approx(t_ratio, rel=1e-14)


def test_flow_increases_with_speed_in_cruise_range() -> None:
    speeds = np.linspace(180.0, 250.0, 71)
    assert np.all(np.diff(fuel_flow_kg_s(speeds, 0.0)) > 0.0)
    # Below the minimum-drag speed √(2mg/(ρS)·√(k/C_D0)) ≈ 179 m/s induced drag wins again.
    p = B747
    v_md = math.sqrt(
        2
        * p.mass_kg
        * p.g0
        / (p.air_density_kg_m3 * p.wing_area_m2)
        * math.sqrt(p.induced_drag_factor / p.zero_lift_drag_coefficient)
    )
    assert 175.0 < v_md < 180.0
    assert fuel_flow_kg_s(v_md - 20.0, 0.0) > fuel_flow_kg_s(v_md, 0.0)


def test_acceleration_costs_fuel_and_braking_is_idle() -> None:
    flows = fuel_flow_kg_s(220.0, np.array([-0.5, 0.0, 0.3, 0.6]))
    assert np.all(np.diff(flows[1:]) > 0.0)
    assert flows[0] < flows[1]
    # Hard braking demands negative thrust; the engines idle at N_eng·C_f instead.
    assert float(fuel_flow_kg_s(220.0, -3.0)) == pytest.approx(4 * 0.0303064648693873)


def test_constant_flow_integrates_to_flow_times_duration() -> None:
    times = np.array([0.0, 10.0, 25.0, 60.0, 300.0])
    flow = float(fuel_flow_kg_s(230.0, 0.0))
    burned = fuel_burned_kg(times, np.full(5, 230.0), np.zeros(5))
    assert float(burned) == pytest.approx(flow * 300.0, rel=1e-14)


def test_burn_is_vectorized_over_aircraft() -> None:
    times = np.linspace(0.0, 100.0, 11)
    speeds = np.stack([np.full(11, 200.0), np.linspace(200.0, 250.0, 11)])
    accels = np.stack([np.zeros(11), np.full(11, 0.5)])
    burned = fuel_burned_kg(times, speeds, accels)
    assert burned.shape == (2,)
    assert float(burned[0]) == pytest.approx(float(fuel_flow_kg_s(200.0, 0.0)) * 100.0)
    assert burned[1] > burned[0]


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="speed must be > 0"):
        fuel_flow_kg_s(np.array([200.0, 0.0]), 0.0)
    with pytest.raises(ValueError, match="non-decreasing"):
        fuel_burned_kg(np.array([0.0, 2.0, 1.0]), np.full(3, 200.0), np.zeros(3))
