"""The ``.atc`` text of a BlueSky scenario's aircraft and areas (``atcctl import-scn``): the
blocks ``atcctl expand`` writes (lengths in km where that is exact, else in m), and a
controller so that the file lints and runs. BlueSky's scenario has none, so it gets BlueSky's
own conflict resolution, MVP, within the thesis's turn bound at the aircraft's speeds."""

from __future__ import annotations

from collections.abc import Sequence

from atcctl.lang.expand import angle, number
from atcctl.model.scenario import Aircraft, ForbiddenArea, Vec2

TURN_BOUND = "±0.5 deg/s"  # the thesis's examples' turn bound


def imported_text(
    source: str, origin: str, aircraft: Sequence[Aircraft], forbidden: Sequence[ForbiddenArea]
) -> str:
    """The scenario of ``aircraft`` and ``forbidden`` imported from the file ``source`` about
    the projection's ``origin`` (LAT,LON). ``aircraft`` is not empty."""
    speeds = sorted({a.speed_mps for a in aircraft})
    low, high = number(speeds[0]), number(speeds[-1])
    speed = f"{low} m/s" if low == high else f"{low} .. {high} m/s"
    title = source.replace("\\", "\\\\").replace('"', '\\"')
    lines = [
        f"# Imported from {source} by atcctl import-scn --origin {origin}: its aircraft (CRE at",
        "# 00:00:00, flying to their DEST or last ADDWPT) and its CIRCLE areas, in metres east",
        "# and north of the origin (docs/bluesky.md has the projection).",
        f'scenario "{title}" {{ }}',
        "",
        *(
            f"aircraft {a.name} {{ position {_vector(a.position)}  heading {angle(a.heading_rad)}  "
            f"speed {number(a.speed_mps)} m/s  destination {_vector(a.destination)} }}"
            for a in aircraft
        ),
        *(
            f"forbidden {f.name} {{ center {_vector(f.center)}  radius {_length(f.radius_m)} }}"
            for f in forbidden
        ),
        "",
        "# BlueSky's scenario has no controller: this one is BlueSky's conflict resolution (MVP)",
        f"# within {TURN_BOUND} at the aircraft's speeds. Add layers and a bi-level controller",
        "# to fly BLC (docs/language.md).",
        f"controller mvp {{ kind mvp  speed {speed}  turn {TURN_BOUND} }}",
    ]
    return "\n".join(lines) + "\n"


def _km(metres: float) -> str | None:
    """``metres`` (to the millimetre, as imported) in km, if that reads back exactly."""
    text = number(round(metres / 1000, 6))
    return text if float(text) * 1000 == metres else None


def _vector(v: Vec2) -> str:
    x, y = _km(v.x), _km(v.y)
    if x is not None and y is not None:
        return f"({x}, {y}) km"
    return f"({number(v.x)}, {number(v.y)}) m"


def _length(metres: float) -> str:
    km = _km(metres)
    return f"{km} km" if km is not None else f"{number(metres)} m"
