"""BlueSky's conventions, as ``atcctl export-scn`` and ``import-scn`` use them: the projection
between atcctl's plane and latitude/longitude, the flight level, the standard atmosphere that
turns a true airspeed into the calibrated airspeed BlueSky's commands take, and the time prefix
of a scenario line. Plain Python (no numpy): ``atcctl lint --explain`` reaches this module.

The constants are BlueSky's own (``bluesky.tools.aero``), not the exact SI ones where the two
differ (its knot is 0.514444 m/s), so that BlueSky reads back the speeds written here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6371000.0  # bluesky.tools.aero.Rearth; its flat-earth distances use it too
KT_MPS = 0.514444  # bluesky.tools.aero.kts: how BlueSky reads a speed in knots
FT_M = 0.3048
NM_M = 1852.0
G0 = 9.80665  # BlueSky's turn rate at bank φ is g0·tan φ / TAS
FLIGHT_LEVEL = 300
ALTITUDE_M = FLIGHT_LEVEL * 100 * FT_M
AIRCRAFT_TYPE = "B744"  # the thesis's fuel model is a B747's; BlueSky's OpenAP has the B744
MAX_SCALE_ERROR = 0.01  # east-west scale off by more than this: import-scn warns (W306)

# The International Standard Atmosphere below 22 km, as bluesky.tools.aero.vatmos has it
_P0, _RHO0, _T0 = 101325.0, 1.225, 288.15
_R_AIR, _GAMMA = 287.05287, 1.40
_T_STRATOSPHERE, _LAPSE = 216.65, 0.0065


@dataclass(frozen=True)
class Origin:
    """The point of the globe at atcctl's (0, 0): an equirectangular projection about it maps
    x (m east) and y (m north) to longitude and latitude, true to scale along the origin's
    parallel and every meridian. At the default, the equator, the east-west scale at y north
    is off by 1 − cos(y/R): 0.05 % at 200 km, 1 % at 900 km."""

    lat_deg: float = 0.0
    lon_deg: float = 0.0

    @staticmethod
    def parse(text: str) -> Origin:
        """``LAT,LON`` in decimal degrees; raises ValueError saying what is wrong."""
        parts = text.split(",")
        try:
            if len(parts) != 2:
                raise ValueError
            lat, lon = (float(p) for p in parts)
        except ValueError:
            raise ValueError(
                f"'{text}' is not LAT,LON in decimal degrees (e.g. 52.3,4.76)"
            ) from None
        if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 80 or abs(lon) > 180:
            raise ValueError(
                f"'{text}': the origin's latitude must be within ±80°, longitude ±180°"
            )
        return Origin(lat, lon)

    def __str__(self) -> str:
        return f"{self.lat_deg:g},{self.lon_deg:g}"

    @property
    def _east_m_per_rad(self) -> float:
        return EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))

    def to_latlon(self, x: float, y: float) -> tuple[float, float]:
        lat = self.lat_deg + math.degrees(y / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(x / self._east_m_per_rad)
        if abs(lon) > 180.0:
            lon = (lon + 180.0) % 360.0 - 180.0
        return lat, lon

    def to_xy(self, lat: float, lon: float) -> tuple[float, float]:
        dlon = (lon - self.lon_deg + 180.0) % 360.0 - 180.0
        return (
            math.radians(dlon) * self._east_m_per_rad,
            math.radians(lat - self.lat_deg) * EARTH_RADIUS_M,
        )

    def scale_error(self, lat: float) -> float:
        """How far the projection's east-west scale at ``lat`` is from the globe's (0.01: 1 %)."""
        return abs(math.cos(math.radians(self.lat_deg)) / math.cos(math.radians(lat)) - 1.0)


def _atmosphere(h: float) -> tuple[float, float]:
    """Pressure (Pa) and density (kg/m³) at altitude ``h`` m."""
    t = max(_T0 - _LAPSE * h, _T_STRATOSPHERE)
    rho = _RHO0 * (t / _T0) ** 4.256848030018761 * math.exp(-max(0.0, h - 11000.0) / 6341.552161)
    return rho * _R_AIR * t, rho


def tas_to_cas(tas: float, h: float = ALTITUDE_M) -> float:
    """m/s to m/s, compressible (bluesky.tools.aero.vtas2cas)."""
    p, rho = _atmosphere(h)
    qdyn = p * ((1.0 + rho * tas * tas / (7.0 * p)) ** 3.5 - 1.0)
    return math.sqrt(7.0 * _P0 / _RHO0 * ((qdyn / _P0 + 1.0) ** (2.0 / 7.0) - 1.0))


def cas_to_tas(cas: float, h: float = ALTITUDE_M) -> float:
    """m/s to m/s (bluesky.tools.aero.vcas2tas)."""
    p, rho = _atmosphere(h)
    qdyn = _P0 * ((1.0 + _RHO0 * cas * cas / (7.0 * _P0)) ** 3.5 - 1.0)
    return math.sqrt(7.0 * p / rho * ((1.0 + qdyn / p) ** (2.0 / 7.0) - 1.0))


def mach_to_tas(mach: float, h: float = ALTITUDE_M) -> float:
    p, rho = _atmosphere(h)
    return mach * math.sqrt(_GAMMA * p / rho)


def time_prefix(t_ms: int) -> str:
    """``HH:MM:SS.hh>``, BlueSky's time of a scenario line, to the hundredth (rounded)."""
    hundredths = (t_ms + 5) // 10
    seconds, hh = divmod(hundredths, 100)
    minutes, ss = divmod(seconds, 60)
    hours, mm = divmod(minutes, 60)
    return f"{hours:02d}:{mm:02d}:{ss:02d}.{hh:02d}>"


def parse_time(text: str) -> float:
    """The seconds of a time prefix's ``HH:MM:SS.hh`` as BlueSky reads it (``readscn``): whole
    hours and minutes, seconds with a fraction. Raises ValueError (or IndexError) as it does."""
    fields = text.strip().split(":")
    return int(fields[0]) * 3600.0 + int(fields[1]) * 60.0 + float(fields[2])


def fixed(x: float, decimals: int) -> str:
    """``x`` rounded to ``decimals`` places, without trailing zeros (``-0`` is ``0``)."""
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text
