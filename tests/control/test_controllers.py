"""The controllers in closed loop, on what only the loop shows: an aircraft whose destination
lies inside its tightest turn goes around (geometry.go_around) instead of orbiting it."""

from __future__ import annotations

import math

import pytest

import atcctl

# 8 km east and 2 km north of an aircraft heading north at 200 m/s, which turns at most
# 0.5 deg/s: a turn circle of 22.9 km radius, centred 22.9 km east, that passes 12.8 km from
# the destination. Turning toward it, the aircraft orbits it out of its 5 km arrival radius.
ORBIT = """
scenario "Destination inside the turn" {
    duration    20 min
    step        5 s
}

aircraft AC1 { position (0, 0) km  heading 0 deg  speed 200 m/s  destination (8, 2) km }

layer near {
    period 10 s;  horizon 12
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
}
layer wide extends near { period 30 s;  horizon 8 }

controller sl  { layer near }
controller blc { global wide  local near  setpoints { count 2  radius 2 km } }
"""


@pytest.mark.parametrize("controller", ["sl", "blc"])
def test_a_destination_inside_the_tightest_turn_is_reached_by_going_around(
    controller: str,
) -> None:
    result = atcctl.load(ORBIT).run(controller)
    (aircraft,) = result.to_json()["aircraft"]
    assert aircraft["arrival_time_s"] is not None
    # straight on until the turn circle is off the destination, then one turn to it: about a
    # lap of the 22.9 km circle (144 km), not 20 minutes of orbiting (240 km)
    assert aircraft["path_length_m"] < 2 * math.pi * 22_900 + 20_000
