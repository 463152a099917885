"""``atcctl export-scn``: a scenario as a BlueSky ``.scn`` file, and with a run's log the
commands that replay the run, so that BlueSky shows it.

At 00:00:00 the file pans BlueSky's view to the scenario, defines each forbidden area as a
``CIRCLE`` and creates each aircraft (``CRE``) with a single waypoint, its destination
(``ADDWPT`` at the aircraft's flight level: BlueSky's ``DEST`` would have it descend to the
ground on the way). The conventions (projection, FL300, CAS) are those of
:mod:`atcctl.io.bluesky`; docs/bluesky.md has them in full.

A replay follows the plant's inputs as the log has them: wherever an aircraft's inputs change,
it commands the heading and speed the aircraft has when they next change (``HDG``, ``SPD``)
and, while it turns, the bank angle at which BlueSky turns at the logged rate (``BANK``): so
BlueSky's aircraft turns as fast as atcctl's and reaches each heading when atcctl's did. It is
deleted (``DEL``) where it arrived and left atcctl's simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atcctl.io.bluesky import (
    AIRCRAFT_TYPE,
    ALTITUDE_M,
    EARTH_RADIUS_M,
    FLIGHT_LEVEL,
    G0,
    KT_MPS,
    NM_M,
    Origin,
    fixed,
    tas_to_cas,
    time_prefix,
)
from atcctl.model.scenario import Scenario, Vec2

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MAX_LATITUDE = 85.0  # beyond it the projection's east-west scale is off by more than 11 times
# a held turn longer than this is cut in two: BlueSky turns toward a heading the shortest way
MAX_TURN_RAD = math.pi / 2


class ExportError(Exception):
    """The scenario cannot be written as BlueSky reads it; the message says why and what to do."""


@dataclass(frozen=True)
class Command:
    t_ms: int
    text: str  # the command, without its time prefix


def latlon(origin: Origin, p: Vec2, what: str) -> str:
    lat, lon = origin.to_latlon(p.x, p.y)
    if abs(lat) > MAX_LATITUDE:
        raise ExportError(
            f"{what} at ({p.x / 1000:g}, {p.y / 1000:g}) km lies at latitude {lat:.1f}° about "
            f"the origin {origin}: beyond ±{MAX_LATITUDE:g}°, where the projection is useless; "
            "choose an --origin nearer the scenario"
        )
    return f"{fixed(lat, 9)},{fixed(lon, 9)}"


def heading_deg(heading_rad: float) -> str:
    """True heading, clockwise from north, in [0, 360)."""
    return fixed(math.degrees(heading_rad) % 360.0, 6)


def cas_kt(tas_mps: float) -> str:
    return fixed(tas_to_cas(tas_mps, ALTITUDE_M) / KT_MPS, 6)


def _check_names(names: Sequence[str], kind: str) -> None:
    seen: dict[str, str] = {}
    for name in names:
        other = seen.setdefault(name.upper(), name)
        if other != name:
            raise ExportError(
                f"{kind} '{other}' and '{name}' are one name to BlueSky, which reads names in "
                "upper case: rename one"
            )


def _centre(scenario: Scenario) -> Vec2:
    points = [a.position for a in scenario.aircraft] + [a.destination for a in scenario.aircraft]
    points += [f.center for f in scenario.forbidden]
    xs, ys = [p.x for p in points], [p.y for p in points]
    return Vec2((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)


def scenario_commands(scenario: Scenario, origin: Origin) -> list[str]:
    """The commands at 00:00:00 that set the scenario up, in order."""
    _check_names([a.name for a in scenario.aircraft], "aircraft")
    _check_names([f.name for f in scenario.forbidden], "forbidden areas")
    level = f"FL{FLIGHT_LEVEL}"
    lines = [f"PAN {latlon(origin, _centre(scenario), 'the scenario centre')}"]
    for f in scenario.forbidden:
        where = latlon(origin, f.center, f"forbidden area {f.name}")
        lines.append(f"CIRCLE {f.name},{where},{fixed(f.radius_m / NM_M, 7)}")
    for a in scenario.aircraft:
        start = latlon(origin, a.position, f"aircraft {a.name}")
        dest = latlon(origin, a.destination, f"the destination of aircraft {a.name}")
        lines.append(
            f"CRE {a.name},{AIRCRAFT_TYPE},{start},{heading_deg(a.heading_rad)},{level},"
            f"{cas_kt(a.speed_mps)}"
        )
        lines.append(f"ADDWPT {a.name},{dest},{level}")
    return lines


def replay_commands(
    times_ms: IntArray,
    names: Sequence[str],
    states: FloatArray,
    inputs: FloatArray,
    arrivals: Mapping[str, int],
) -> list[Command]:
    """The commands that fly a logged run: ``states`` (T, n, 4) and ``inputs`` (T, n, 2) as
    ``atcctl.io.reader.LoggedRun`` has them, NaN where an aircraft was absent, and when each
    aircraft that arrived did (ms). Sorted by time, the aircraft in the order of ``names`` at
    each instant."""
    out: list[tuple[int, int, int, str]] = []  # time, aircraft, sequence, command
    for i, name in enumerate(names):
        rows = np.flatnonzero(~np.isnan(states[:, i, 0]))
        if rows.size == 0:
            continue
        seq = 0

        def emit(t_ms: int, text: str, i: int = i) -> None:
            nonlocal seq
            out.append((t_ms, i, seq, text))
            seq += 1

        starts = _segment_starts(rows, states[:, i], inputs[:, i])
        bank, heading, speed = "", "", cas_kt(float(states[rows[0], i, 2]))
        for start, end in zip(starts, [*starts[1:], int(rows[-1])], strict=True):
            if end == start:
                continue
            v0, v1 = float(states[start, i, 2]), float(states[end, i, 2])
            rate = abs(float(inputs[start, i, 1]))
            phi = fixed(math.degrees(math.atan(rate * (v0 + v1) / 2 / G0)), 4)
            if rate > 0 and phi not in ("0", bank):
                bank = phi
                emit(int(times_ms[start]), f"BANK {name},{phi}")
            target = heading_deg(float(states[end, i, 3]))
            if target != heading:
                heading = target
                emit(int(times_ms[start]), f"HDG {name},{target}")
            target = cas_kt(v1)
            if target != speed:
                speed = target
                emit(int(times_ms[start]), f"SPD {name},{target}")
        if name in arrivals:  # atcctl's simulation let it go there
            emit(arrivals[name], f"DEL {name}")
    return [Command(t, text) for t, _, _, text in sorted(out)]


def _segment_starts(rows: IntArray, states: FloatArray, inputs: FloatArray) -> list[int]:
    """The samples at which a held input begins: where the inputs change, and where a turn
    has gone on for MAX_TURN_RAD since the last."""
    starts = [int(rows[0])]
    for k in rows[1:]:
        k = int(k)
        held = starts[-1]
        if not np.array_equal(inputs[k], inputs[k - 1]) or (
            abs(states[k, 3] - states[held, 3]) > MAX_TURN_RAD
        ):
            starts.append(k)
    return starts


def export_scn(
    scenario: Scenario,
    origin: Origin,
    source: str,
    replay: Sequence[Command] = (),
    log: str | None = None,
) -> str:
    """The ``.scn`` text of ``scenario`` (read from ``source``), with the ``replay`` commands of
    the run logged in ``log``. Raises :class:`ExportError`."""
    title = f' ("{scenario.settings.title}")' if scenario.settings.title else ""
    lat0, lon0 = origin.lat_deg, origin.lon_deg
    header = [f"# BlueSky scenario of {source}{title}, written by atcctl export-scn"]
    if log:
        header.append(
            f"# with the commands flown in {log}: HDG, SPD and BANK where its inputs change, "
            "DEL at arrival"
        )
    header += [
        f"# Positions: atcctl's (x east, y north) in m about the origin {origin}, equirectangular:",
        f"#   lat = {lat0:g} + y/R, lon = {lon0:g} + x/(R cos {lat0:g}°) in degrees, "
        f"R = {EARTH_RADIUS_M:.0f} m",
        f"#   (atcctl import-scn --origin {origin} reads it back).",
        f"# Aircraft: {AIRCRAFT_TYPE}s at FL{FLIGHT_LEVEL} (atcctl's model is flat), at the CAS in "
        "kt (ISA) whose TAS is",
        "#   atcctl's speed; headings true, clockwise from north.",
        "# Forbidden areas: CIRCLEs (radius in nm); BlueSky draws them, its aircraft do not avoid "
        "them.",
    ]
    setup = [f"{time_prefix(0)}{line}" for line in scenario_commands(scenario, origin)]
    timed = [f"{time_prefix(c.t_ms)}{c.text}" for c in replay]
    return "\n".join([*header, *setup, *timed]) + "\n"
