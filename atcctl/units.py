"""Physical units of the scenario language and their SI factors.

Inside the program every quantity is SI: metres, seconds, radians, m/s, m/s², rad/s.
Unit words are a fixed vocabulary; the grammar reserves them (they are not valid names).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class Dimension(StrEnum):
    LENGTH = "length"
    TIME = "time"
    ANGLE = "angle"
    SPEED = "speed"
    ACCELERATION = "acceleration"
    TURN_RATE = "turn rate"
    NONE = "dimensionless"


@dataclass(frozen=True)
class Unit:
    name: str
    dimension: Dimension
    factor: float  # multiply a value in this unit by factor to get SI

    def to_si(self, value: float) -> float:
        return value * self.factor


NAUTICAL_MILE_M = 1852.0
KNOT_MPS = NAUTICAL_MILE_M / 3600.0
DEG = math.pi / 180.0

UNITS: dict[str, Unit] = {
    u.name: u
    for u in (
        Unit("m", Dimension.LENGTH, 1.0),
        Unit("km", Dimension.LENGTH, 1000.0),
        Unit("nm", Dimension.LENGTH, NAUTICAL_MILE_M),
        Unit("ft", Dimension.LENGTH, 0.3048),
        Unit("ms", Dimension.TIME, 0.001),
        Unit("s", Dimension.TIME, 1.0),
        Unit("min", Dimension.TIME, 60.0),
        Unit("h", Dimension.TIME, 3600.0),
        Unit("deg", Dimension.ANGLE, DEG),
        Unit("rad", Dimension.ANGLE, 1.0),
        Unit("m/s", Dimension.SPEED, 1.0),
        Unit("kt", Dimension.SPEED, KNOT_MPS),
        Unit("km/h", Dimension.SPEED, 1000.0 / 3600.0),
        Unit("m/s2", Dimension.ACCELERATION, 1.0),
        Unit("m/s^2", Dimension.ACCELERATION, 1.0),
        Unit("m/s²", Dimension.ACCELERATION, 1.0),
        Unit("deg/s", Dimension.TURN_RATE, DEG),
        Unit("rad/s", Dimension.TURN_RATE, 1.0),
    )
}

# What a hint suggests for each dimension ("e.g. m/s or kt").
EXAMPLES: dict[Dimension, str] = {
    Dimension.LENGTH: "m, km, nm or ft",
    Dimension.TIME: "s, min or h",
    Dimension.ANGLE: "deg or rad",
    Dimension.SPEED: "m/s, kt or km/h",
    Dimension.ACCELERATION: "m/s2",
    Dimension.TURN_RATE: "deg/s or rad/s",
    Dimension.NONE: "no unit",
}


# How a bare number is read where a quantity is expected (a sweep's --set): in SI, written so.
SI_UNIT = {
    Dimension.LENGTH: "m",
    Dimension.TIME: "s",
    Dimension.ANGLE: "rad",
    Dimension.SPEED: "m/s",
    Dimension.ACCELERATION: "m/s2",
    Dimension.TURN_RATE: "rad/s",
}
