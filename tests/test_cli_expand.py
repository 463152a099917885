"""``atcctl expand``: prints or writes the expanded file, freezes a point with --set, and refuses
files with errors (exit 1) and a --set it cannot write out (exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from atcctl.check import check_file
from atcctl.cli import app

runner = CliRunner()

SOURCE = """\
scenario { duration 12 min  step 5 s }
circle ring { aircraft 4  radius 60 km  speed 200 m/s }
layer rough { period 30 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }
controller c { layer rough }
"""


@pytest.fixture
def ring(tmp_path: Path) -> Path:
    path = tmp_path / "ring.atc"
    path.write_text(SOURCE, encoding="utf-8")
    return path


def test_expand_prints_the_file_with_the_generator_written_out(ring: Path) -> None:
    result = runner.invoke(app, ["expand", str(ring)])
    assert result.exit_code == 0, result.output
    lines = result.output.split("\n")
    assert lines[0] == "scenario { duration 12 min  step 5 s }"
    assert lines[1] == "# circle ring made 4 aircraft (atcctl expand):"
    assert [line.split()[1] for line in lines if line.startswith("aircraft ")] == [
        "ring1",
        "ring2",
        "ring3",
        "ring4",
    ]
    assert result.output.endswith("controller c { layer rough }\n")


def test_expand_writes_a_file_that_checks_as_the_original(ring: Path, tmp_path: Path) -> None:
    out = tmp_path / "frozen" / "ring.atc"
    result = runner.invoke(app, ["expand", str(ring), "-o", str(out), "--set", "ring.aircraft=6"])
    assert result.exit_code == 0, result.output
    assert f"wrote {out}: 1 generator block expanded" in result.output
    frozen = check_file(out)
    assert frozen.scenario is not None and len(frozen.scenario.aircraft) == 6
    assert "--set ring.aircraft=6" in out.read_text(encoding="utf-8")
    lint = runner.invoke(app, ["lint", str(out)])
    assert lint.exit_code == 0, lint.output


@pytest.mark.parametrize(
    ("setting", "says"),
    [
        ("rough.period=60", "'rough' is not a generator block"),
        ("ring.aircraft=4,6", "expand takes one value, found 2"),
        ("rng.aircraft=4", "did you mean 'ring'?"),
        ("ring", "expected NAME.KEY=V1,V2"),
    ],
)
def test_a_set_expand_cannot_write_out_is_a_usage_error(
    ring: Path, setting: str, says: str
) -> None:
    result = runner.invoke(app, ["expand", str(ring), "--set", setting])
    assert result.exit_code == 2
    assert says in result.output


def test_a_file_with_errors_is_not_expanded(ring: Path) -> None:
    ring.write_text(SOURCE.replace("radius 60 km", "radius 60 s"), encoding="utf-8")
    result = runner.invoke(app, ["expand", str(ring)])
    assert result.exit_code == 1
    assert "error[E103]: 'radius' in circle ring expects a length" in result.output
    assert "1 error, 0 warnings; fix the errors first" in result.output


def test_a_bad_set_value_points_into_the_set_text(ring: Path) -> None:
    result = runner.invoke(app, ["expand", str(ring), "--set", "ring.radius=5 s"])
    assert result.exit_code == 1
    assert "--> --set ring.radius=5 s:1:" in result.output
