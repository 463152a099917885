"""atcctl's MVP against BlueSky's own, on the same encounters (the optional ``bluesky`` extra:
``pip install atcctl[bluesky]``; skipped without it).

BlueSky runs headless in this process, in a working directory of its own, on its pure-Python
state-based detection (``prefer_compiled = False``): its compiled detector lets only one
aircraft of a pair manoeuvre. Its aircraft fly on latitude and longitude near the equator at
10,000 ft, where its flat-earth geometry (``kwikqdrdist``, the Earth's radius 6371 km) is
atcctl's plane to a few parts in a million.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from atcctl.control.controllers import PlanRecord
from atcctl.control.reactive import ReactiveController
from atcctl.model.resolve import choose_controller
from atcctl.model.scenario import Reactive
from atcctl.sim.run import run
from tests.sim.conftest import compile_scenario

pytest.importorskip("bluesky")

Array = NDArray[np.float64]
EARTH_M = 6371000.0  # bluesky.tools.aero.Rearth and kwikqdrdist's
FT, KT = 0.3048, 0.514444
ALTITUDE_M = 10_000 * FT
SPEED = 150.0  # m/s true airspeed, inside the B744's speed envelope in BlueSky's OpenAP model
G0 = 9.80665
# BlueSky turns at its default 25° bank: g·tan 25° / v
TURN_DEG_S = math.degrees(G0 * math.tan(math.radians(25.0)) / SPEED)


def degrees_of(metres: float) -> float:
    return math.degrees(metres / EARTH_M)


@pytest.fixture(scope="module")
def bs(bluesky_sim: Any) -> Any:
    return bluesky_sim  # tests/conftest.py


def start(bs: Any, aircraft: list[tuple[float, float, float]], method: str = "BOTH") -> None:
    """A fresh BlueSky run with MVP and the aircraft (x m, y m, heading deg) at SPEED."""
    from bluesky import stack
    from bluesky.tools.aero import vtas2cas

    stack.stack("RESET")
    bs.sim.step()
    stack.stack("ASAS ON")
    stack.stack("RESO MVP")
    stack.stack(f"RMETHH {method}")
    cas_kt = float(vtas2cas(SPEED, ALTITUDE_M)) / KT
    for k, (x, y, heading) in enumerate(aircraft):
        lat, lon = degrees_of(y), degrees_of(x)
        stack.stack(f"CRE AC{k + 1} B744 {lat} {lon} {heading} {ALTITUDE_M / FT} {cas_kt}")
    bs.sim.step()


def plane(lat: Array, lon: Array) -> Array:
    """BlueSky's flat-earth x, y (m) about the aircraft's mean latitude: for a pair, exactly
    the relative position kwikqdrdist gives."""
    scale = math.cos(math.radians(float(np.mean(lat))))
    x, y = EARTH_M * np.radians(lon) * scale, EARTH_M * np.radians(lat)
    return np.column_stack([x, y]).astype(np.float64)


@dataclass
class Seen:
    """What a controller is shown: the plant's states, inputs and who is flying."""

    states: Array
    inputs: Array

    def active_indices(self) -> NDArray[np.int64]:
        return np.arange(self.states.shape[0], dtype=np.int64)


ENCOUNTERS = {
    "crossing at 90°": [(-60e3, 0.0, 90.0), (0.0, -60e3, 0.0)],
    "crossing at 45°": [
        (-60e3, 2e3, 90.0),
        (-60e3 * math.cos(math.pi / 4), -60e3 * math.sin(math.pi / 4), 45.0),
    ],
    "head-on, 3 km apart": [(0.0, 0.0, 90.0), (120e3, 3e3, 270.0)],
    "head-on": [(0.0, 0.0, 90.0), (120e3, 0.0, 270.0)],
}


@pytest.mark.parametrize("encounter", list(ENCOUNTERS))
def test_the_first_resolution_is_bluesky_s(bs: Any, encounter: str) -> None:
    """BlueSky flown until its first conflict resolution; atcctl's controller shown the state
    that BlueSky detected it in commands the same heading and speed for both aircraft."""
    start(bs, ENCOUNTERS[encounter])
    for _ in range(20_000):
        seen = [bs.traf.lat, bs.traf.lon, bs.traf.gs, bs.traf.trk]
        before = np.column_stack(seen).astype(np.float64)
        bs.sim.step()
        if bs.traf.cd.confpairs:
            break
    assert sorted(bs.traf.cd.confpairs) == [("AC1", "AC2"), ("AC2", "AC1")]
    assert list(bs.traf.cr.active) == [True, True]
    xy = plane(before[:, 0], before[:, 1])
    states = np.column_stack([xy, before[:, 2], np.radians(before[:, 3])])
    vmin, vmax = (float(bs.traf.perf.vmin[0]), float(bs.traf.perf.vmax[0]))
    scenario = compile_scenario(
        f"""
scenario "{encounter}" {{ separation 5 nm }}
aircraft AC1 {{ position (0, 0) km  heading 90 deg  speed {SPEED} m/s  destination (500, 0) km }}
aircraft AC2 {{ position (0, 50) km  heading 0 deg  speed {SPEED} m/s  destination (0, 500) km }}
controller mvp {{ kind mvp  speed {vmin} .. {vmax} m/s  accel ±1 m/s2  turn ±3 deg/s }}
"""
    )
    spec = choose_controller(scenario, "mvp")
    assert isinstance(spec, Reactive)
    records = ReactiveController(spec, scenario).on_step(0, Seen(states, np.zeros((2, 2))))
    plan = next(r for r in records if isinstance(r, PlanRecord))
    assert plan.commands is not None
    heading = np.degrees(plan.commands[:, 0]) % 360.0
    np.testing.assert_allclose(heading, bs.traf.cr.trk, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(plan.commands[:, 1], bs.traf.cr.tas, rtol=1e-12)


def test_a_crossing_flown_by_both_passes_as_close(bs: Any) -> None:
    """Heading-only MVP (RMETHH HDG) on a 90° crossing, flown to the end in both, each
    aircraft to a waypoint 140 km past the crossing, atcctl's turn rate BlueSky's: the
    closest approach agrees to a per mille, and the headings held while resolving and after
    resuming to a hundredth of a degree (mid-turn, BlueSky's 0.05 s steps against atcctl's
    1 s ones put them up to a tenth apart)."""
    from bluesky import stack

    start(bs, ENCOUNTERS["crossing at 90°"], method="HDG")
    stack.stack(f"ADDWPT AC1 0 {degrees_of(140e3)}")
    stack.stack(f"ADDWPT AC2 {degrees_of(140e3)} 0")
    closest, headings = math.inf, {}
    while bs.sim.simt < 600.0:
        xy = plane(np.asarray(bs.traf.lat), np.asarray(bs.traf.lon))
        closest = min(closest, float(np.hypot(*(xy[1] - xy[0]))))
        second = round(bs.sim.simt, 6)
        if second in (150.0, 300.0, 500.0):
            headings[second] = np.asarray(bs.traf.hdg, dtype=float).copy()
        bs.sim.step()

    scenario = compile_scenario(
        f"""
scenario "crossing" {{ duration 10 min  step 1 s  separation 5 nm }}
aircraft AC1 {{ position (-60, 0) km  heading 90 deg  speed {SPEED} m/s  destination (140, 0) km }}
aircraft AC2 {{ position (0, -60) km  heading 0 deg  speed {SPEED} m/s  destination (0, 140) km }}
controller mvp {{ kind mvp  resolve heading  speed {SPEED} m/s  turn ±{TURN_DEG_S} deg/s }}
"""
    )
    result = run(scenario, choose_controller(scenario, "mvp"))
    ours = result.metrics.min_separation_m
    assert ours is not None and ours > 5 * 1852.0
    assert ours == pytest.approx(closest, rel=1e-3)
    for second, theirs in headings.items():
        k = int(np.searchsorted(result.path.times_ms, second * 1000))
        flown = np.degrees(result.path.states[k, :, 3]) % 360.0
        np.testing.assert_allclose(flown, theirs % 360.0, atol=0.02)
