"""How lint messages write numbers, so that every rule shows the same quantity the same way.

Computed values (distances, bounds) get three significant figures and at least one decimal
("9.26 km", "10.0 km", "0.566 km", "23.1 s"); values the user wrote (periods, speeds, bounds) are
shown exactly, without trailing zeros ("240 s", "0.5 deg/s").
"""

from __future__ import annotations

import math

from atcctl.diagnostics import Span
from atcctl.model.scenario import Range, Vec2
from atcctl.units import DEG


def number(x: float) -> str:
    """Three significant figures, at least one decimal."""
    if x == 0 or not math.isfinite(x):
        return f"{x:.1f}"
    magnitude = math.floor(math.log10(abs(x)))
    decimals = max(1, 2 - magnitude)
    text = f"{x:.{decimals}f}"
    # Rounding can carry into the next power of ten (9.996 → "10.00"); drop the extra digit.
    if decimals > 1 and abs(float(text)) >= 10.0 ** (magnitude + 1):
        text = f"{x:.{decimals - 1}f}"
    return text


def plain(x: float) -> str:
    """A value as written: up to three decimals, no trailing zeros, never exponent notation."""
    text = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def count(n: int) -> str:
    return f"{n:,}"


def km(metres: float) -> str:
    return f"{number(metres / 1000.0)} km"


def km_apart(a: float, b: float) -> tuple[str, str]:
    """Two distances with enough digits that unequal values never print the same
    (6.2614 km against 6.26 km: "6.261 km", "6.260 km")."""
    first, second = km(a), km(b)
    if first != second or a == b:
        return first, second
    for digits in range(4, 10):
        fa, fb = (f"{x / 1000.0:.{digits}g}" for x in (a, b))
        if fa != fb:
            break
    decimals = max(_decimals(fa), _decimals(fb))
    return f"{a / 1000.0:.{decimals}f} km", f"{b / 1000.0:.{decimals}f} km"


def _decimals(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def km_ceil(metres: float) -> str:
    """A computed lower bound (a radius to use), rounded up so that following the hint is
    enough."""
    km_value = metres / 1000.0
    decimals = max(1, 2 - math.floor(math.log10(abs(km_value)))) if km_value else 1
    scale = 10.0**decimals
    return f"{math.ceil(km_value * scale - 1e-9) / scale:.{decimals}f} km"


def point_km(p: Vec2) -> str:
    return f"({number(p.x / 1000.0)}, {number(p.y / 1000.0)}) km"


def seconds(s: float) -> str:
    return f"{number(s)} s"


def seconds_floor(s: float) -> str:
    """A computed upper bound on a period, rounded down so that following the hint is enough."""
    return f"{plain(math.floor(s * 10.0) / 10.0)} s"


def period(ms: int) -> str:
    """An exact time in seconds: "240 s", "1.5 s"."""
    whole, frac = divmod(ms, 1000)
    if frac == 0:
        return f"{whole} s"
    return f"{whole}.{frac:03d}".rstrip("0") + " s"


def duration(ms: int) -> str:
    """A simulation length in the largest unit that divides it: "3 h", "12 min", "90 s"."""
    if ms % 3_600_000 == 0:
        return f"{ms // 3_600_000} h"
    if ms % 60_000 == 0:
        return f"{ms // 60_000} min"
    return period(ms)


def speed(mps: float) -> str:
    return f"{plain(mps)} m/s"


def _range(r: Range, scale: float, unit: str) -> str:
    low, high = r.low / scale, r.high / scale
    if plain(low) == plain(high):
        return f"{plain(low)} {unit}"
    if plain(-low) == plain(high):
        return f"±{plain(high)} {unit}"
    return f"{plain(low)} .. {plain(high)} {unit}"


def speed_range(r: Range) -> str:
    return _range(r, 1.0, "m/s")


def accel_range(r: Range) -> str:
    return _range(r, 1.0, "m/s²")


def turn_range(r: Range) -> str:
    return _range(r, DEG, "deg/s")


def where(span: Span | None) -> str:
    return "an unknown place" if span is None else f"{span.path}:{span.line}:{span.column}"
