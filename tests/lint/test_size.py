"""Problem size (W260, E261): issue 11's reproducers of scenarios that passed lint and could not
run, and the examples, which must not change."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from atcctl.check import check_file, check_source
from atcctl.lint import lint_scenario
from atcctl.lint.size import MAX_MEMORY_BYTES
from atcctl.model.scenario import ForbiddenArea, Scenario, Vec2
from atcctl.model.size import layer_size
from tests.conftest import EXAMPLES

KM = 1000.0


def converging(aircraft: int, horizon: int, separation: bool, period: str = "30 s") -> str:
    """``aircraft`` on a circle (2 km of it per aircraft, at least 40 km) flying through its
    centre, planned by one layer."""
    radius = max(40.0, 2.0 * aircraft)
    lines = ['scenario "size" { step 1 s  separation 5 nm }']
    for i in range(aircraft):
        b = 2 * math.pi * i / aircraft
        x, y = radius * math.sin(b), radius * math.cos(b)
        lines.append(
            f"aircraft A{i} {{ position ({x:.3f}, {y:.3f}) km  heading "
            f"{(math.degrees(b) + 180) % 360:.3f} deg  speed 200 m/s  "
            f"destination ({-2 * x:.3f}, {-2 * y:.3f}) km }}"
        )
    lines.append(
        f"layer main {{ period {period}  horizon {horizon}  speed 180..200 m/s  accel ±0.25 m/s2 "
        f"turn ±0.5 deg/s  weights {{ destination 1e-4 }}  "
        f"separation {'on' if separation else 'off'} }}"
    )
    lines.append("controller main { layer main }")
    return "\n".join(lines) + "\n"


def compiled(text: str) -> Scenario:
    report = check_source(text, "size.atc")
    assert report.scenario is not None, [d.message for d in report.diagnostics]
    return report.scenario


def codes(text: str) -> list[str]:
    return [d.code for d in check_source(text, "size.atc").diagnostics]


def test_hundred_aircraft_horizon_500_with_separation_is_an_error() -> None:
    # issue 11: only W230, then `memory allocation of 8272460128 bytes failed`, exit 134
    report = check_source(converging(100, 500, True), "size.atc")
    found = [d for d in report.diagnostics if d.code == "E261"]
    assert len(found) == 1 and report.scenario is None  # run refuses it
    message = found[0].message
    assert "100 aircraft × 500 steps" in message and "GiB" in message
    assert "2,375,500 for separation" in message  # 4,950 pairs × ~480 steps in reach of 11.37 km
    assert "W260" not in [d.code for d in report.diagnostics]  # one finding per layer


def test_ten_thousand_circles_get_a_diagnostic() -> None:
    # issue 11: no diagnostic, and no solve finishes in a minute. The circles (1 km, a 3 km
    # grid east of the path) are added to the model: a 10,000-block file takes seconds to parse.
    base = compiled(converging(1, 15, False))  # along x = 0, clear of every circle
    areas = tuple(
        ForbiddenArea(f"F{i}", Vec2((5 + 3 * (i % 100)) * KM, (3 * (i // 100) - 150) * KM), KM)
        for i in range(10_000)
    )
    scenario = replace(base, forbidden=areas)
    found = {d.code: d for d in lint_scenario(scenario)}
    assert {"W260", "E261"} & set(found)
    size = layer_size(scenario, scenario.controllers[0], scenario.controllers[0].layers[0])
    assert size is not None and size.circle_rows > 1000
    assert size.seconds > 60 or size.memory_bytes > MAX_MEMORY_BYTES


def test_a_period_of_1_ms_warns() -> None:
    # issue 11: no diagnostic, and every solve took 28 times its period
    report = check_source(converging(1, 15, False, period="1 ms"), "size.atc")
    found = [d for d in report.diagnostics if d.code == "W260"]
    assert len(found) == 1
    assert "more than its period of 0.001 s" in found[0].message
    assert "ms per solve" in found[0].message
    assert found[0].hint is not None and "lengthen the period" in found[0].hint


@pytest.mark.parametrize(
    ("aircraft", "horizon", "separation"), [(1, 60, False), (10, 15, True), (4, 24, True)]
)
def test_what_solves_in_time_gets_nothing(aircraft: int, horizon: int, separation: bool) -> None:
    assert not {"W260", "E261"} & set(codes(converging(aircraft, horizon, separation)))


def test_fifty_aircraft_with_separation_in_30_s_warn() -> None:
    # benchmarks/sqp.py: 50 aircraft, N = 15 take seconds per solve, not yet over 30 s
    assert "W260" not in codes(converging(50, 15, True))
    assert "W260" in codes(converging(50, 60, True))


def test_the_examples_get_no_size_diagnostic() -> None:
    for path in sorted(EXAMPLES.glob("*.atc")):
        found = [d.code for d in check_file(path).diagnostics]
        assert not {"W260", "E261"} & set(found), path.name
