"""BlueSky scenarios: export-scn's commands, import-scn's reading of them (every example
round-trips to the same aircraft and areas), its diagnostics, and the conventions they share
(projection, atmosphere, time prefix). BlueSky itself loads them in test_scn_bluesky.py."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from atcctl.check import check_file, check_source
from atcctl.io.bluesky import (
    ALTITUDE_M,
    KT_MPS,
    Origin,
    cas_to_tas,
    mach_to_tas,
    parse_time,
    tas_to_cas,
    time_prefix,
)
from atcctl.io.scn_export import ExportError, export_scn, replay_commands
from atcctl.io.scn_import import Imported, import_scn
from atcctl.lang.compile import compile_source
from atcctl.lang.scn_text import imported_text
from atcctl.model.scenario import Aircraft, ForbiddenArea, Scenario

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").glob("*.atc"))


def scenario_of(path: Path) -> Scenario:
    scenario = check_file(path).scenario
    assert scenario is not None
    return scenario


def same_aircraft(a: Aircraft, b: Aircraft) -> None:
    assert a.name == b.name
    assert a.position.distance_to(b.position) < 1e-3  # m
    assert a.destination.distance_to(b.destination) < 1e-3
    turn = (a.heading_rad - b.heading_rad + math.pi) % (2 * math.pi) - math.pi
    assert abs(math.degrees(turn)) < 1e-6
    assert a.speed_mps == pytest.approx(b.speed_mps, abs=1e-4)


def same_area(a: ForbiddenArea, b: ForbiddenArea) -> None:
    assert a.name == b.name
    assert a.center.distance_to(b.center) < 1e-3
    assert a.radius_m == pytest.approx(b.radius_m, abs=1e-3)


def round_trip(scenario: Scenario, origin: Origin) -> Imported:
    text = export_scn(scenario, origin, "x.atc")
    imported = import_scn(text, "x.scn", origin)
    for a, b in zip(imported.aircraft, scenario.aircraft, strict=True):
        same_aircraft(a, b)
    for f, g in zip(imported.forbidden, scenario.forbidden, strict=True):
        same_area(f, g)
    return imported


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_comes_back_as_the_same_aircraft_and_areas(path: Path) -> None:
    scenario = scenario_of(path)
    imported = round_trip(scenario, Origin())
    # the only line it skips is the view's PAN
    assert [(d.code, d.message.split("'")[1].split()[0]) for d in imported.diagnostics] == [
        ("W301", "PAN")
    ]
    # and the .atc it writes compiles to those aircraft, exactly, and lints clean of errors
    text = imported_text("x.scn", "0,0", imported.aircraft, imported.forbidden)
    report = check_source(text, "x.atc")
    assert report.errors == 0, text
    assert report.scenario is not None
    assert report.scenario.aircraft == imported.aircraft
    assert report.scenario.forbidden == imported.forbidden


def test_a_round_trip_about_another_origin() -> None:
    scenario = scenario_of(next(p for p in EXAMPLES if p.stem == "traffic"))
    imported = round_trip(scenario, Origin(52.3, 4.76))
    # exact both ways, but at 52° the sector's ±180 km north span east-west scales off by
    # ~4 %: import-scn says so once (the reason the default origin is the equator)
    far = [d for d in imported.diagnostics if d.code == "W306"]
    assert len(far) == 1 and "% off" in far[0].message


def test_the_exported_commands() -> None:
    scenario = scenario_of(next(p for p in EXAMPLES if p.stem == "head_on"))
    lines = export_scn(scenario, Origin(), "head_on.atc").splitlines()
    commands = [line for line in lines if not line.startswith("#")]
    cas = tas_to_cas(200.0) / KT_MPS
    assert commands == [
        "00:00:00.00>PAN 0,0.629525124",
        f"00:00:00.00>CRE AC1,B744,0,0,90,FL300,{cas:.6f}",
        "00:00:00.00>ADDWPT AC1,0,1.259050248,FL300",
        f"00:00:00.00>CRE AC2,B744,0,1.259050248,270,FL300,{cas:.6f}",
        "00:00:00.00>ADDWPT AC2,0,0,FL300",
    ]
    # 140 km east on the equator: 140 km over the Earth's radius, in degrees
    assert math.radians(1.259050248) * 6371000 == pytest.approx(140000, abs=1e-3)


def test_names_that_are_one_to_bluesky_are_refused() -> None:
    source = """\
aircraft ac1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (50, 0) km }
aircraft AC1 { position (0, 20) km  heading 90 deg  speed 200 m/s  destination (50, 20) km }
controller c { kind none  speed 200 m/s  turn ±0.5 deg/s }
"""
    scenario = compile_source(source, "x.atc").scenario
    assert scenario is not None
    with pytest.raises(ExportError, match="'ac1' and 'AC1' are one name to BlueSky"):
        export_scn(scenario, Origin(), "x.atc")


def test_a_position_off_the_projection_is_refused() -> None:
    source = """\
aircraft A { position (0, 0) km  heading 0 deg  speed 200 m/s  destination (0, 9600) km }
controller c { kind none  speed 200 m/s  turn ±0.5 deg/s }
"""
    scenario = compile_source(source, "x.atc").scenario
    assert scenario is not None
    with pytest.raises(ExportError, match=r"latitude 86\.3°"):
        export_scn(scenario, Origin(), "x.atc")


def test_the_replay_follows_the_held_inputs() -> None:
    # one aircraft: straight for 10 s, then turning right at 0.5 deg/s for 20 s, then arrives
    beta = math.radians(0.5)
    times = np.arange(0, 31_000, 1000, dtype=np.int64)
    heading = np.where(times <= 10_000, 0.0, beta * (times - 10_000) / 1000)
    states = np.zeros((len(times), 1, 4))
    states[:, 0, 2], states[:, 0, 3] = 200.0, heading
    inputs = np.zeros((len(times), 1, 2))
    inputs[10:, 0, 1] = beta
    states[30:], inputs[30:] = np.nan, np.nan  # gone after 29 s
    commands = replay_commands(times, ["A"], states, inputs, {"A": 30_000})
    bank = math.degrees(math.atan(beta * 200.0 / 9.80665))
    assert [(c.t_ms, c.text) for c in commands] == [
        (0, "HDG A,0"),
        (10_000, f"BANK A,{bank:.4f}"),
        (10_000, f"HDG A,{math.degrees(heading[29]):.6f}".rstrip("0")),
        (30_000, "DEL A"),
    ]


def test_import_reads_bluesky_notations() -> None:
    source = """\
# a comment, then a continued line, two commands on one line, DMS, Mach and feet
00:00:00.00>CRE KL204 B744 N00'30'00" E000'30'00" 90T \\
  30000 M0.8
00:00:00.00>ADDWPT KL204,0,1,FL300; DEST KL204 0.5 1.5
00:00:00.00>CIRCLE "F1",0.25,0.75,5.0,FL400,FL200
"""
    imported = import_scn(source, "x.scn", Origin())
    assert imported.errors == 0
    assert [d.code for d in imported.diagnostics] == ["W304"]  # the first waypoint
    (plane,) = imported.aircraft
    x, y = Origin().to_xy(0.5, 0.5)
    assert (plane.position.x, plane.position.y) == (round(x, 3), round(y, 3))
    assert plane.speed_mps == round(mach_to_tas(0.8, 30_000 * 0.3048), 4)
    assert plane.destination.y == pytest.approx(Origin().to_xy(0.5, 1.5)[1], abs=1e-3)
    (area,) = imported.forbidden
    assert area.name == "F1" and area.radius_m == 5 * 1852.0


def test_import_keeps_going_after_a_bad_command() -> None:
    source = """\
00:00:00.00>CRE A,B744,0,0,90,FL300,250
00:00:00.00>DEST A,0,1
00:00:00.00>CRE B,B744,0,0.5,90,FL300,zero
00:00:00.00>CRE a,B744,0,0.5,90,FL300,250
"""
    imported = import_scn(source, "x.scn", Origin())
    assert [(d.code, d.span.line if d.span else 0) for d in imported.diagnostics] == [
        ("E305", 3),
        ("E305", 4),
    ]
    assert "already exists (line 1)" in imported.diagnostics[1].message
    assert imported.errors == 2


def test_projection_and_atmosphere() -> None:
    origin = Origin(52.3, 4.76)
    lat, lon = origin.to_latlon(12345.678, -98765.432)
    assert origin.to_xy(lat, lon) == pytest.approx((12345.678, -98765.432), abs=1e-6)
    assert Origin().scale_error(8.1) > 0.01 > Origin().scale_error(8.0)
    # BlueSky's ISA (bluesky.tools.aero's values; test_scn_bluesky.py compares them all)
    assert cas_to_tas(250 * KT_MPS, ALTITUDE_M) / KT_MPS == pytest.approx(393.7706192)
    assert mach_to_tas(0.8) == pytest.approx(242.5388568)
    assert cas_to_tas(tas_to_cas(231.0)) == pytest.approx(231.0, abs=1e-9)
    with pytest.raises(ValueError, match="LAT,LON"):
        Origin.parse("52.3")
    assert Origin.parse("52.3,4.76") == origin


def test_time_prefix() -> None:
    assert time_prefix(0) == "00:00:00.00>"
    assert time_prefix(3_723_456) == "01:02:03.46>"
    assert parse_time("01:02:03.46") == pytest.approx(3723.46)
