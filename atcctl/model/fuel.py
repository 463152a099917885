"""B747 fuel model of the thesis's preliminary report (eqs. 2.9–2.13), taken there from BlueSky.

    C_L = m g₀ / (½ ρ V² S)                              (2.9)
    D   = ½ ρ V² S (C_D0 + k C_L²)                        (2.10)
    T   = D + m a                                         (2.11)
    T_r = T / (N_eng T_static)                            (2.12)
    ΣF_k^{k+1} = N_eng (A_f T_r² + B_f T_r + C_f) Δk      (2.13)

Unit of the fuel flow. Eq. 2.13 is the fuel burned over one interval of Δk seconds, so the bracket
``A_f T_r² + B_f T_r + C_f`` is a mass flow *per engine* and the table's "-" for A_f, B_f, C_f can
only mean kg/s. This matches the coefficients' origin: BlueSky / OpenAP fit a quadratic in the
thrust ratio to the ICAO engine emissions databank, whose fuel flows are kg/s per engine. With
Table C.1 the bracket is 2.33 kg/s at take-off thrust (T_r = 1) and 0.03 kg/s at zero thrust, the
range of the databank's large turbofans. So :func:`fuel_flow_kg_s` returns kg/s for the whole
aircraft (all N_eng engines) and eq. 2.13 is its integral over time, :func:`fuel_burned_kg`.

The model is level flight: lift equals weight (2.9) and there is no climb term in (2.11).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["AircraftFuelParams", "fuel_burned_kg", "fuel_flow_kg_s", "thrust_ratio"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class AircraftFuelParams:
    """Fuel-model parameters; defaults are the B747 *decentralized* values of thesis Table C.1."""

    wing_area_m2: float = 525.6  # S [m²]
    air_density_kg_m3: float = 0.4582095  # ρ [kg/m³]
    mass_kg: float = 289600.0  # m [kg]
    induced_drag_factor: float = 0.052  # k [-]
    zero_lift_drag_coefficient: float = 0.028  # C_D0 [-]
    n_engines: int = 4  # N_eng [-]
    static_thrust_n: float = 249100.0  # T_static, per engine [N]
    fuel_coeff_a: float = 0.2929572527069425  # A_f [kg/s per engine, per T_r²]
    fuel_coeff_b: float = 2.0063275516141754  # B_f [kg/s per engine, per T_r]
    fuel_coeff_c: float = 0.0303064648693873  # C_f [kg/s per engine]
    g0: float = 9.80665  # standard gravity [m/s²]


_B747 = AircraftFuelParams()


def thrust_ratio(
    speed: npt.ArrayLike, accel: npt.ArrayLike, params: AircraftFuelParams = _B747
) -> FloatArray:
    """Required thrust as a fraction of total static thrust (eqs. 2.9–2.12), clipped at 0.

    A negative ratio means the aircraft decelerates faster than drag alone would slow it. Engines
    cannot push backwards: they sit at idle and the rest comes from drag devices. Clipping to 0
    charges the idle flow N_eng·C_f there, instead of letting the quadratic extrapolate to a
    negative fuel flow (or, for hard braking, to a growing one through the T_r² term).
    """
    v = np.asarray(speed, dtype=np.float64)
    a = np.asarray(accel, dtype=np.float64)
    if np.any(~(v > 0.0)):
        raise ValueError(
            f"speed must be > 0 m/s everywhere (lift needs airspeed); found min {np.min(v)!r}"
        )
    p = params
    dynamic_force = 0.5 * p.air_density_kg_m3 * v**2 * p.wing_area_m2  # ½ρV²S [N]
    lift_coefficient = p.mass_kg * p.g0 / dynamic_force
    drag = dynamic_force * (
        p.zero_lift_drag_coefficient + p.induced_drag_factor * lift_coefficient**2
    )
    thrust = drag + p.mass_kg * a
    ratio: FloatArray = np.maximum(thrust / (p.n_engines * p.static_thrust_n), 0.0)
    return ratio


def fuel_flow_kg_s(
    speed: npt.ArrayLike, accel: npt.ArrayLike, params: AircraftFuelParams = _B747
) -> FloatArray:
    """Fuel flow of the whole aircraft [kg/s] at true airspeed ``speed`` [m/s] and ``accel`` [m/s²].

    Vectorized: ``speed`` and ``accel`` broadcast together.
    """
    ratio = thrust_ratio(speed, accel, params)
    per_engine = (params.fuel_coeff_a * ratio + params.fuel_coeff_b) * ratio + params.fuel_coeff_c
    flow: FloatArray = params.n_engines * per_engine
    return flow


def fuel_burned_kg(
    times: npt.ArrayLike,
    speeds: npt.ArrayLike,
    accels: npt.ArrayLike,
    params: AircraftFuelParams = _B747,
) -> FloatArray:
    """Fuel [kg] burned along a sampled trajectory: trapezoid rule over the last axis.

    ``times`` [s] (..., M), non-decreasing, broadcasts with ``speeds`` and ``accels`` (..., M);
    the result has the leading shape (...). Fewer than two samples burn nothing. The simulator's
    clock is exact integer milliseconds; convert to seconds (ms / 1000) only here, at the metric.
    """
    t = np.asarray(times, dtype=np.float64)
    if t.ndim == 0:
        raise ValueError("times must have at least one axis (the samples); found a scalar")
    if np.any(np.diff(t, axis=-1) < 0.0):
        raise ValueError("times must be non-decreasing along the last axis")
    flow = fuel_flow_kg_s(speeds, accels, params)
    t, flow = np.broadcast_arrays(t, flow)
    burned: FloatArray = np.sum(
        0.5 * (flow[..., 1:] + flow[..., :-1]) * np.diff(t, axis=-1), axis=-1
    )
    return burned
