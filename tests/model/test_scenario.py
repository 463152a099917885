"""Layer.sample_minimum_m: the minimum a layer that flies the aircraft keeps at its samples so
that `separation on` holds δ on the flown path, arcs included."""

from __future__ import annotations

import math

import numpy as np

from atcctl.model import dynamics
from atcctl.model.scenario import Layer, SingleLevel
from tests.sim.conftest import compile_scenario

DELTA = 9260.0
SOURCE = """
scenario "margin" {{ separation 5 nm }}
aircraft A {{ position (0, 0) km  heading 90 deg  speed 200 m/s  destination (100, 0) km }}
aircraft B {{ position (100, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }}
layer l {{
    period 10 s;  horizon 6;  speed 200 m/s;  accel {accel};  turn ±0.5 deg/s;  separation {sep}
}}
controller c {{ layer l }}
"""


def layer(accel: str = "0 m/s2", sep: str = "on") -> Layer:
    (controller,) = compile_scenario(SOURCE.format(accel=accel, sep=sep)).controllers
    assert isinstance(controller, SingleLevel)
    return controller.layer


def closest_on_the_arcs(sample_distance: float) -> float:
    """Two aircraft at 200 m/s whose arcs at 0.5 deg/s bow toward each other through one 10 s
    interval, mirror images through the origin, ``sample_distance`` apart at both samples and
    head-on (anti-parallel) halfway: their closest distance on the flown arcs."""
    v, beta, c = 200.0, math.radians(0.5), 10.0
    radius, half = v / beta, beta * c / 2
    end_x = math.sqrt((sample_distance / 2) ** 2 - (radius * math.sin(half)) ** 2)
    # aircraft i heading a little west of north and turning right through north: the centre
    # of its turn is east of it, and its arc bows west, toward j
    start = np.array([end_x, -radius * math.sin(half), v, -half])
    t = np.linspace(0.0, c, 2001)
    p = dynamics.position_at(start, np.array([0.0, beta]), t)  # (M, 2); j is at -p
    assert np.allclose(p[-1], [end_x, radius * math.sin(half)], atol=1e-6)  # symmetric arc
    return float(np.min(2 * np.linalg.norm(p, axis=-1)))


def test_the_margin_holds_delta_on_two_arcs_where_eq_34_alone_dips_below() -> None:
    kept = layer().sample_minimum_m(DELTA)
    bow = 200.0 * math.radians(0.5) * 10.0**2 / 4  # two sagittas of a 0.5 deg/s arc over 10 s
    assert kept == math.hypot(DELTA + bow, 200.0 * 10.0)  # 9.516 km
    assert DELTA <= closest_on_the_arcs(kept) < DELTA + 1.0  # δ held, and no more than needed
    assert closest_on_the_arcs(math.hypot(DELTA, 200.0 * 10.0)) < DELTA - 40.0  # eq. 34 alone


def test_a_free_acceleration_widens_the_bow_and_an_own_minimum_or_samples_keep_theirs() -> None:
    turning = 200.0 * math.radians(0.5)
    widened = math.hypot(DELTA + math.hypot(1.0, turning) * 100.0 / 4, 2000.0)
    assert math.isclose(layer(accel="±1 m/s2").sample_minimum_m(DELTA), widened)
    assert layer(sep="9.6 km").sample_minimum_m(DELTA) == 9600.0
    assert layer(sep="samples").sample_minimum_m(DELTA) == DELTA
