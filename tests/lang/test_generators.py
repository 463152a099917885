"""The generator blocks (encounter, circle, traffic): they compile to ordinary aircraft and areas
with the geometry they promise, the same ones every time for the same file and --set, and their
impossible requests are diagnostics at the setting to change."""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Sequence

import numpy as np
import pytest

from atcctl.check import check_source
from atcctl.diagnostics import Diagnostic
from atcctl.lang.compile import compile_source
from atcctl.lang.schema import GENERATOR_KINDS
from atcctl.lint.structure import MAX_AIRCRAFT
from atcctl.model.generators import MAX_GENERATED, Traffic, aircraft_names, area_names
from atcctl.model.grid import SweepError, check_names, parse_axes
from atcctl.model.overrides import Override
from atcctl.model.scenario import Aircraft, Scenario, Vec2
from atcctl.model.traffic import EXIT_SPREAD, fits_on_boundary
from tests.conftest import ROOT

DEG = math.pi / 180
NM = 1852.0

LAYERS = """
layer rough { period 30 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }
controller c { layer rough }
"""


def compiled(text: str, overrides: Sequence[Override] = ()) -> Scenario:
    result = compile_source(text + LAYERS, "gen.atc", overrides)
    assert result.scenario is not None, [(d.code, d.message) for d in result.diagnostics]
    return result.scenario


def errors(text: str, overrides: Sequence[Override] = ()) -> list[Diagnostic]:
    result = compile_source(text + LAYERS, "gen.atc", overrides)
    assert result.scenario is None
    return [d for d in result.diagnostics if d.is_error]


def velocity(a: Aircraft) -> np.ndarray:
    v: np.ndarray = a.speed_mps * np.array([math.sin(a.heading_rad), math.cos(a.heading_rad)])
    return v


def position(a: Aircraft, t: float) -> np.ndarray:
    """Where the unresolved straight flight is at ``t`` s."""
    p: np.ndarray = np.array([a.position.x, a.position.y]) + velocity(a) * t
    return p


def closest_approach(a: Aircraft, b: Aircraft) -> tuple[float, float]:
    """(time, distance) of the closest approach of two straight flights."""
    r0, dv = position(b, 0.0) - position(a, 0.0), velocity(b) - velocity(a)
    t = -float(r0 @ dv) / float(dv @ dv)
    return t, float(np.hypot(*(r0 + dv * t)))


def point(v: Vec2) -> np.ndarray:
    return np.array([v.x, v.y])


# --- encounters ---


@pytest.mark.parametrize("angle", range(15, 181, 15))
@pytest.mark.parametrize("offset_m", [0.0, 2 * NM, -3000.0])
def test_an_encounter_meets_at_its_time_angle_and_offset(angle: int, offset_m: float) -> None:
    s = compiled(
        f"encounter pair {{ angle {angle} deg  speed 200 m/s  time_to_conflict 10 min"
        f"  offset {offset_m} m  center (30, -20) km }}"
    )
    first, second = s.aircraft
    assert (first.name, second.name) == ("pair1", "pair2")
    t, d = closest_approach(first, second)
    assert t == pytest.approx(600.0, abs=1e-6)
    assert d == pytest.approx(abs(offset_m), abs=1e-6)
    turn = (second.heading_rad - first.heading_rad) / DEG % 360
    assert turn == pytest.approx(angle % 360, abs=1e-9)
    assert first.heading_rad == pytest.approx(90 * DEG)  # the default heading, east
    # halfway between start and destination at the conflict: straight through it and on
    for a in s.aircraft:
        middle = (point(a.position) + point(a.destination)) / 2
        np.testing.assert_allclose(middle, position(a, 600.0), atol=1e-6)
        # the destination is ahead on the same straight line
        np.testing.assert_allclose(point(a.destination), position(a, 1200.0), atol=1e-6)
    if offset_m == 0:
        for a in s.aircraft:
            np.testing.assert_allclose(position(a, 600.0), [30_000.0, -20_000.0], atol=1e-6)


def test_a_positive_offset_passes_as_if_both_had_turned_right() -> None:
    head_on = compiled(
        "encounter pair { angle 180 deg  speed 200 m/s  time_to_conflict 5 min  offset 1 km }"
    )
    a, b = head_on.aircraft
    r = position(b, 300.0) - position(a, 300.0)
    left_of_a = np.array([-math.cos(a.heading_rad), math.sin(a.heading_rad)])
    assert r @ left_of_a == pytest.approx(1000.0)  # left side to left side
    crossing = compiled(
        "encounter pair { angle 90 deg  speed 200 m/s  time_to_conflict 5 min  offset 1 km }"
    )
    a, b = crossing.aircraft
    r = position(b, 300.0) - position(a, 300.0)
    assert r @ velocity(a) < 0  # the second passes behind the first


def test_an_overtake_is_an_encounter_at_angle_zero_with_a_speed_range() -> None:
    s = compiled(
        "encounter pair { angle 0 deg  speed 180 .. 220 m/s  time_to_conflict 10 min  offset 3 nm }"
    )
    slow, fast = s.aircraft
    assert (slow.speed_mps, fast.speed_mps) == (180.0, 220.0)
    assert slow.heading_rad == fast.heading_rad
    t, d = closest_approach(slow, fast)
    assert t == pytest.approx(600.0) and d == pytest.approx(3 * NM)
    # the faster starts behind: 40 m/s × 600 s along the track
    behind = float((position(slow, 0.0) - position(fast, 0.0)) @ velocity(slow)) / 180.0
    assert behind == pytest.approx(40.0 * 600.0)
    # and overtakes on the right of the one it overtakes
    right_of_slow = np.array([math.cos(slow.heading_rad), -math.sin(slow.heading_rad)])
    assert (position(fast, 600.0) - position(slow, 600.0)) @ right_of_slow > 0


def test_more_aircraft_in_an_encounter_all_meet_at_the_centre() -> None:
    s = compiled(
        "encounter trio { aircraft 3  angle 120 deg  speed 180 .. 220 m/s"
        "  time_to_conflict 4 min  heading 0 deg }"
    )
    assert [a.speed_mps for a in s.aircraft] == [180.0, 200.0, 220.0]
    assert [round(a.heading_rad / DEG, 9) for a in s.aircraft] == [0.0, 120.0, -120.0]
    for a in s.aircraft:
        np.testing.assert_allclose(position(a, 240.0), [0.0, 0.0], atol=1e-6)


# --- circles ---


@pytest.mark.parametrize("n", [2, 3, 4, 6, 8, 12, 16])
def test_the_circle_problem_all_through_the_centre_at_once(n: int) -> None:
    s = compiled(f"circle ring {{ aircraft {n}  radius 100 km  speed 250 m/s  center (5, 5) km }}")
    assert [a.name for a in s.aircraft] == [f"ring{k}" for k in range(1, n + 1)]
    centre = np.array([5000.0, 5000.0])
    for k, a in enumerate(s.aircraft):
        assert np.hypot(*(point(a.position) - centre)) == pytest.approx(100_000.0)
        np.testing.assert_allclose(position(a, 400.0), centre, atol=1e-6)  # 100 km / 250 m/s
        np.testing.assert_allclose(point(a.destination), 2 * centre - point(a.position), atol=1e-6)
        step = (a.heading_rad - s.aircraft[0].heading_rad) / DEG % 360
        assert step == pytest.approx(360.0 * k / n, abs=1e-9)
    assert s.aircraft[0].heading_rad == pytest.approx(90 * DEG)


def test_names_of_what_generators_make() -> None:
    assert aircraft_names("ring", 3) == ("ring1", "ring2", "ring3")
    assert aircraft_names("c1", 12)[-1] == "c1-12"  # not c112, which c11 would make too
    assert area_names("sector", 2) == ("sector_area1", "sector_area2")
    assert MAX_GENERATED == MAX_AIRCRAFT


def test_aircraft_keep_the_order_of_the_blocks_that_make_them() -> None:
    s = compiled(
        "aircraft A { position (0, 0) km  heading 0 deg  speed 200 m/s  destination (0, 90) km }\n"
        "circle ring { aircraft 2  radius 300 km  speed 200 m/s }\n"
        "aircraft B { position (9, 0) km  heading 0 deg  speed 200 m/s  destination (9, 90) km }\n"
    )
    assert [a.name for a in s.aircraft] == ["A", "ring1", "ring2", "B"]
    assert [g.spec.name for g in s.generators] == ["ring"]


# --- traffic ---

TRAFFIC = (
    "traffic sector {{ aircraft {n}  radius 100 km  speed 190 .. 210 m/s  seed {seed}"
    "  spacing 10 nm  {extra} }}"
)


def traffic(
    n: int = 10, seed: int = 1, extra: str = "entry 0 .. 20 min", separation: str = ""
) -> Scenario:
    head = f"scenario {{ separation {separation} }}\n" if separation else ""
    return compiled(head + TRAFFIC.format(n=n, seed=seed, extra=extra))


def boundary_times(a: Aircraft, radius: float) -> tuple[float, float]:
    """When the straight flight enters the sector round the origin, and when it reaches its
    destination on the far side."""
    p, u = position(a, 0.0), velocity(a)
    # |p + u t| = R: the first root
    qa, qb, qc = float(u @ u), 2 * float(p @ u), float(p @ p) - radius**2
    enters = (-qb - math.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
    leaves = float(np.hypot(*(point(a.destination) - p))) / a.speed_mps
    return max(enters, 0.0), leaves


@pytest.mark.parametrize(
    ("n", "seed", "extra"),
    [
        (5, 0, "entry 0 .. 20 min"),
        (20, 3, "entry 0 .. 20 min"),
        (40, 7, "entry 0 .. 20 min"),
        (12, 2, ""),  # all enter at once
        (15, 4, "interval 1 min"),
    ],
)
def test_traffic_keeps_its_spacing_at_every_entry_and_exit(n: int, seed: int, extra: str) -> None:
    s = traffic(n, seed, extra)
    assert len(s.aircraft) == n
    spacing, radius = 10 * NM, 100_000.0
    times = [boundary_times(a, radius) for a in s.aircraft]
    for a, (t_in, t_out) in zip(s.aircraft, times, strict=True):
        # entry and exit on the boundary, the exit within 60 deg of the point opposite
        entry, exit_ = position(a, t_in), point(a.destination)
        assert np.hypot(*entry) == pytest.approx(radius)
        assert np.hypot(*exit_) == pytest.approx(radius)
        bearing = math.atan2(*entry) - math.atan2(*exit_)
        assert abs(math.remainder(bearing - math.pi, 2 * math.pi)) <= EXIT_SPREAD + 1e-9
        assert 190.0 <= a.speed_mps <= 210.0
        if extra.startswith("entry"):
            assert 0.0 <= t_in <= 1200.0 + 1e-6
        # every other aircraft flying then is at least the spacing away
        for b, (_, b_out) in zip(s.aircraft, times, strict=True):
            if b is a:
                continue
            for t in (0.0, t_in, t_out):
                if t <= b_out + 1e-9:
                    gap = float(np.hypot(*(position(a, t) - position(b, t))))
                    assert gap >= spacing * (1 - 1e-9), (a.name, b.name, t)
    entries = sorted(t_in for t_in, _ in times)
    if not extra:
        assert entries[-1] == pytest.approx(0.0, abs=1e-6)
    if extra.startswith("interval"):
        assert entries[0] == pytest.approx(0.0, abs=1e-6) and len(set(entries)) == n


def test_the_same_seed_gives_the_same_traffic_and_another_seed_other_traffic() -> None:
    first, again, other = traffic(seed=5), traffic(seed=5), traffic(seed=6)
    assert first.aircraft == again.aircraft
    assert all(
        a.position != b.position for a, b in zip(first.aircraft, other.aircraft, strict=True)
    )


def test_the_first_aircraft_do_not_depend_on_how_many_follow() -> None:
    assert traffic(n=20).aircraft[:10] == traffic(n=10).aircraft


def test_areas_do_not_move_the_aircraft_and_keep_clear_of_entries_and_exits() -> None:
    plain = traffic()
    s = traffic(extra="entry 0 .. 20 min  areas { count 4  radius 5 .. 12 km }")
    assert s.aircraft == plain.aircraft and not plain.forbidden
    assert [f.name for f in s.forbidden] == [f"sector_area{k}" for k in range(1, 5)]
    ends = [position(a, boundary_times(a, 100_000.0)[0]) for a in s.aircraft]
    ends += [point(a.destination) for a in s.aircraft]
    for f in s.forbidden:
        assert 5_000.0 <= f.radius_m <= 12_000.0
        assert np.hypot(*point(f.center)) + f.radius_m <= 100_000.0  # inside the sector
        for p in ends:
            assert np.hypot(*(p - point(f.center))) >= f.radius_m + 10 * NM


def test_the_spacing_defaults_to_the_scenario_separation() -> None:
    text = "traffic t { aircraft 8  radius 100 km  speed 200 m/s }"
    [g] = compiled("scenario { separation 7 nm }\n" + text).generators
    assert isinstance(g.spec, Traffic) and g.spec.spacing_m == pytest.approx(7 * NM)


def test_fits_on_boundary() -> None:
    # n points evenly: chord 2 R sin(pi / n)
    assert fits_on_boundary(100_000.0, 2 * 100_000.0 * math.sin(math.pi / 33)) == 33
    assert fits_on_boundary(1000.0, 5000.0) == 1
    assert fits_on_boundary(1000.0, 2000.0) == 2
    # a spacing whose arcsine underflows to 0 (5e-324 nm: found by tests/test_fuzz.py) limits
    # nothing, and raises nothing
    assert fits_on_boundary(80_000.0, 5e-324 * 1852.0) == sys.maxsize


# --- --set ---


def test_set_addresses_generator_settings_as_written_in_the_file() -> None:
    base = "traffic sector { aircraft 6  radius 100 km  speed 200 m/s  seed 1 }"
    set_seed = compiled(base, [Override("sector", ("seed",), "2")])
    assert set_seed.aircraft == compiled(base.replace("seed 1", "seed 2")).aircraft
    set_areas = compiled(
        base,
        [
            Override("sector", ("areas", "count"), "2"),
            Override("sector", ("areas", "radius"), "5km"),
        ],
    )
    assert len(set_areas.forbidden) == 2
    pair = "encounter pair { angle 90 deg  speed 200 m/s  time_to_conflict 10 min }"
    set_angle = compiled(pair, [Override("pair", ("angle",), "45deg")])
    assert set_angle.aircraft == compiled(pair.replace("90 deg", "45 deg")).aircraft
    # a bare number is SI: radians
    set_rad = compiled(pair, [Override("pair", ("angle",), str(math.pi / 4))])
    assert set_rad.aircraft[1].heading_rad == pytest.approx(135 * DEG)


def test_a_sweep_names_the_generator_not_what_it_made() -> None:
    s = compiled("circle ring { aircraft 4  radius 100 km  speed 200 m/s }")
    check_names(parse_axes(["ring.aircraft=2,4,8", "rough.period=60"]), s)
    with pytest.raises(SweepError, match="ring2 is made by circle ring"):
        check_names(parse_axes(["ring2.speed=190"]), s)
    with pytest.raises(SweepError, match="did you mean 'ring'"):
        check_names(parse_axes(["rings.aircraft=2"]), s)


# --- diagnostics ---


def where(d: Diagnostic) -> tuple[str, int, int]:
    assert d.span is not None
    return d.code, d.span.line, d.span.column


def test_more_aircraft_than_fit_on_the_boundary_is_e119_at_the_count() -> None:
    [d] = errors("traffic t {\n  aircraft 40\n  radius 50 km  speed 200 m/s  spacing 10 nm\n}")
    assert where(d) == ("E119", 2, 3)
    assert "at most 16 do" in d.message
    assert d.hint is not None and "lower aircraft to 16" in d.hint and "radius to 119 km" in d.hint


def test_draws_that_find_no_place_are_e120() -> None:
    [d] = errors("traffic t { aircraft 14  radius 50 km  speed 200 m/s  spacing 10 nm }")
    assert where(d) == ("E120", 1, 13)
    assert "seed 0 placed 11" in d.message and d.hint is not None and "another seed" in d.hint


@pytest.mark.parametrize(
    ("text", "code", "at", "says"),
    [
        (
            "encounter p { angle 0 deg  speed 200 m/s  time_to_conflict 5 min }",
            "E119",
            "angle",
            "fly the same heading",
        ),
        (
            "encounter p { aircraft 4  angle 90 deg  speed 200 m/s  time_to_conflict 5 min"
            "  offset 1 nm }",
            "E119",
            "offset",
            "closest approach of two aircraft",
        ),
        (
            "traffic t { aircraft 4  radius 90 km  speed 200 m/s  entry 0 .. 5 min"
            "  interval 1 min }",
            "E119",
            "interval",
            "both 'entry' and 'interval'",
        ),
        (
            "traffic t { aircraft 4  radius 9 km  speed 200 m/s  areas { count 1  radius 9 km } }",
            "E119",
            "areas",
            "do not fit inside",
        ),
        ("circle r { aircraft 1e9  radius 90 km  speed 200 m/s }", "E203", "1e9", "the limit is"),
        (
            "encounter p { aircraft 1  angle 9 deg  speed 200 m/s  time_to_conflict 5 min }",
            "E112",
            "1 ",
            "at least 2",
        ),
        ("traffic t { aircraft 4  radius 90 km  speed 200 m/s  seed 1.5 }", "E112", "1.5", "seed"),
        (
            "encounter p { angel 9 deg  speed 200 m/s  time_to_conflict 5 min }",
            "E102",
            "angel",
            "did you mean 'angle'",
        ),
        (
            "encounter p { angle 9 deg  speed 200 m/s  time_to_conflict 5 km }",
            "E103",
            "km",
            "expects a time",
        ),
        ("circle r { aircraft 3  speed 200 m/s }", "E108", "r {", "no 'radius'"),
        (
            "traffic t { aircraft 3  radius 9 km  speed 200 m/s  areas { count 1 } }",
            "E108",
            "areas",
            "no 'radius'",
        ),
        (
            "circle r { aircraft 3  radius 900000 km  speed 200 m/s  center (9e5, 0) km }",
            "E112",
            "r {",
            "beyond the largest length",
        ),
    ],
)
def test_generator_errors_point_at_the_setting(text: str, code: str, at: str, says: str) -> None:
    found = errors(text)
    assert [where(d) for d in found] == [(code, 1, text.index(at) + 1)], [d.message for d in found]
    assert says in found[0].message


def test_a_generated_name_already_taken_is_e109_at_the_generator() -> None:
    [d] = errors(
        "circle ring { aircraft 2  radius 90 km  speed 200 m/s }\n"
        "aircraft ring2 { position (0, 0) km  heading 0 deg  speed 200 m/s"
        "  destination (0, 9) km }\n"
    )
    assert where(d) == ("E109", 1, 8)
    assert "makes aircraft 'ring2', a name already taken (at line 2)" in d.message


def test_generated_aircraft_meet_the_design_rules_like_written_ones() -> None:
    # four aircraft on a 6 km circle start 8.5 km apart, within 5 nm: W206, at the circle
    report = check_source(
        "circle ring { aircraft 4  radius 6 km  speed 200 m/s }" + LAYERS, "gen.atc"
    )
    close = [d for d in report.diagnostics if d.code == "W206"]
    assert close and all(where(d)[1:] == (1, 8) for d in close)


@pytest.mark.parametrize("doc", ["README.md", "docs/language.md"])
def test_the_generator_examples_of_the_docs_compile(doc: str) -> None:
    text = (ROOT / doc).read_text(encoding="utf-8")
    blocks = [
        b for b in re.findall(r"```\n(.*?)```", text, re.S) if b.split()[0] in GENERATOR_KINDS
    ]
    assert blocks, doc
    for block in blocks:
        assert compiled(block).generators
