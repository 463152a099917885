"""``atcctl expand``: a file with its generator blocks written out as plain aircraft and forbidden
blocks compiles to the same aircraft and areas, bit for bit, and checks the same."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from atcctl.check import check_source
from atcctl.lang.expand import exact, expand_source, number
from atcctl.model.overrides import Override
from atcctl.model.scenario import Scenario
from tests.conftest import EXAMPLES

LAYERS = """
layer rough { period 30 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }
controller c { layer rough }
"""

GENERATED = [
    "encounter pair { angle 75 deg  speed 180 .. 220 m/s  time_to_conflict 7 min  offset -1 nm }",
    "circle ring { aircraft 7  radius 77.7 km  speed 203 m/s\n"
    "    center (1.5, -2) km  heading 13 deg }",
    "traffic sector {\n    aircraft 12  radius 120 km  speed 190 .. 210 m/s  seed 9\n"
    "    entry 0 .. 15 min  areas { count 3  radius 5 .. 15 km }\n}",
    "traffic stream { aircraft 6  radius 90 km  speed 200 m/s  interval 90 s  center (-50, 0) km }",
]


def checked(text: str, path: str = "gen.atc") -> tuple[Scenario, list[str]]:
    report = check_source(text, path)
    assert report.scenario is not None, [d.message for d in report.diagnostics if d.is_error]
    return report.scenario, [d.code for d in report.diagnostics]


def assert_same_scenario(source: str, expanded: str) -> None:
    original, codes = checked(source)
    again, codes_again = checked(expanded)
    assert again.aircraft == original.aircraft  # exactly: every float as it was
    assert again.forbidden == original.forbidden
    assert codes_again == codes
    assert not again.generators


@pytest.mark.parametrize("block", GENERATED)
def test_the_expansion_compiles_to_the_same_aircraft_and_areas(block: str) -> None:
    source = "# a comment kept\n" + block + "  # after the block\n" + LAYERS
    expansion = expand_source(source, "gen.atc")
    assert expansion.text is not None and expansion.generators == 1
    assert_same_scenario(source, expansion.text)
    # the rest of the file as it was, the generator quoted in a comment
    assert expansion.text.startswith("# a comment kept\n# ")
    assert "  # after the block\n" in expansion.text and expansion.text.endswith(LAYERS)
    for line in block.split("\n"):
        assert f"#     {line}".rstrip() in expansion.text


def test_every_example_expands_to_the_scenario_it_is() -> None:
    for path in sorted(EXAMPLES.glob("*.atc")):
        source = path.read_text(encoding="utf-8")
        expansion = expand_source(source, str(path))
        assert expansion.text is not None, path.name
        if expansion.generators == 0:
            assert expansion.text == source, path.name  # nothing to expand: unchanged
        assert_same_scenario(source, expansion.text)


def test_an_expansion_with_set_is_that_point_frozen() -> None:
    source = GENERATED[2] + LAYERS
    point = [Override("sector", ("seed",), "4"), Override("sector", ("aircraft",), "5")]
    expansion = expand_source(source, "gen.atc", point)
    assert expansion.text is not None
    assert "(atcctl expand --set sector.seed=4 --set sector.aircraft=5):" in expansion.text
    report = check_source(source, "gen.atc", point)
    assert report.scenario is not None
    again, _ = checked(expansion.text)
    assert again.aircraft == report.scenario.aircraft and len(again.aircraft) == 5


def test_a_file_with_errors_is_not_expanded() -> None:
    expansion = expand_source("circle ring { aircraft 4  speed 200 m/s }" + LAYERS, "gen.atc")
    assert expansion.text is None
    assert [d.code for d in expansion.diagnostics] == ["E108"]


def test_numbers_in_the_units_that_convert_back_exactly() -> None:
    assert number(100.0) == "100" and number(-0.5) == "-0.5" and number(1e-17) == "1e-17"
    assert exact(100_000.0, "km") == "100"
    assert exact(math.pi / 2, "deg") == "90"
    for value in (0.1, 1 / 3, 12345.678901234567, -6.123233995736766e-12, 2.0**-30, 7e300):
        for unit, factor in (("km", 1000.0), ("deg", math.pi / 180), ("nm", 1852.0)):
            text = exact(value, unit)
            if text is not None:
                assert float(text) * factor == value
        assert float(number(value)) == value


def test_the_expanded_text_has_one_plain_block_per_aircraft(tmp_path: Path) -> None:
    source = "circle ring { aircraft 4  radius 60 km  speed 200 m/s }" + LAYERS
    expansion = expand_source(source, "gen.atc")
    assert expansion.text is not None
    lines = expansion.text.split("\n")
    assert lines[0] == "# circle ring made 4 aircraft (atcctl expand):"
    assert lines[2] == (
        "aircraft ring1 { position (-60, -3.67394039744206e-15) km  heading 90 deg  "
        "speed 200 m/s  destination (60, 3.67394039744206e-15) km }"
    )
    assert lines[5].startswith("aircraft ring4 { position (0, -60) km  heading 0 deg")
