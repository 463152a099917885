"""``atcctl export-scn`` and ``import-scn``: print or write, a run's replay with --log, the
diagnostics of what import skips (never a traceback), and the exit statuses."""

from __future__ import annotations

import math
from pathlib import Path

from typer.testing import CliRunner

from atcctl.check import check_file
from atcctl.cli import app

runner = CliRunner()
EXAMPLES = Path(__file__).parent.parent / "examples"
HEAD_ON = EXAMPLES / "head_on.atc"


def test_export_prints_and_import_reads_it_back(tmp_path: Path) -> None:
    result = runner.invoke(app, ["export-scn", str(HEAD_ON)])
    assert result.exit_code == 0, result.output
    assert "00:00:00.00>CRE AC1,B744,0,0,90,FL300," in result.output
    scn = tmp_path / "head_on.scn"
    scn.write_text(result.output, encoding="utf-8")
    out = tmp_path / "back.atc"
    result = runner.invoke(app, ["import-scn", str(scn), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "warning[W301]: skipped 'PAN 0,0.629525124'" in result.output
    assert f"wrote {out}: 2 aircraft, 0 areas" in result.output
    report = check_file(out)
    assert report.errors == 0 and report.scenario is not None
    original = check_file(HEAD_ON).scenario
    assert original is not None
    for a, b in zip(report.scenario.aircraft, original.aircraft, strict=True):
        # whole km and degrees come back exactly; headings in [0°, 360°)
        assert (a.name, a.position, a.speed_mps, a.destination) == (
            b.name,
            b.position,
            b.speed_mps,
            b.destination,
        )
        assert a.heading_rad == b.heading_rad % (2 * math.pi)


def test_export_with_a_log_adds_the_flown_commands(tmp_path: Path) -> None:
    log = tmp_path / "head_on.none.mcap"
    result = runner.invoke(
        app, ["run", str(HEAD_ON), "-c", "none", "--out", str(log), "--workers", "1"]
    )
    assert result.exit_code == 0, result.output
    out = tmp_path / "replay.scn"
    result = runner.invoke(
        app, ["export-scn", str(HEAD_ON), "--log", str(log), "-o", str(out), "--origin", "1,2"]
    )
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert "00:00:00.00>HDG AC1,90" in text
    assert "00:11:15.00>DEL AC1" in text  # 'none' flies straight through: both arrive
    assert "(atcctl import-scn --origin 1,2 reads it back)" in text


def test_export_refuses_the_log_of_another_scenario(tmp_path: Path) -> None:
    log = tmp_path / "head_on.none.mcap"
    runner.invoke(app, ["run", str(HEAD_ON), "-c", "none", "--out", str(log), "--workers", "1"])
    other = EXAMPLES / "encounter.atc"
    result = runner.invoke(app, ["export-scn", str(other), "--log", str(log)])
    assert result.exit_code == 2
    assert "is a run of another scenario" in result.output


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["export-scn", str(HEAD_ON), "--origin", "52"])
    assert result.exit_code == 2 and "--origin '52' is not LAT,LON" in result.output
    result = runner.invoke(app, ["import-scn", str(tmp_path / "missing.scn")])
    assert result.exit_code == 2 and "cannot read" in result.output
    result = runner.invoke(app, ["export-scn", str(HEAD_ON), "--log", str(tmp_path / "x.mcap")])
    assert result.exit_code == 2 and "no log" in result.output


def test_import_with_errors_writes_nothing_and_exits_1(tmp_path: Path) -> None:
    scn = tmp_path / "bad.scn"
    scn.write_text(
        "00:00:00.00>CRE A,B744,0,0,90,FL300,250\n00:00:00.00>DEST A,EHAM\n", encoding="utf-8"
    )
    out = tmp_path / "bad.atc"
    result = runner.invoke(app, ["import-scn", str(scn), "-o", str(out)])
    assert result.exit_code == 1
    assert f"{scn}:2:20" in result.output and "error[E305]" in result.output
    assert "nothing written" in result.output and not out.exists()
    assert "Traceback" not in result.output


def test_import_of_no_aircraft_exits_1(tmp_path: Path) -> None:
    scn = tmp_path / "empty.scn"
    scn.write_text("00:00:00.00>ASAS ON\n", encoding="utf-8")
    result = runner.invoke(app, ["import-scn", str(scn)])
    assert result.exit_code == 1 and "no aircraft to import" in result.output


def test_import_of_a_binary_file_exits_1(tmp_path: Path) -> None:
    scn = tmp_path / "binary.scn"
    scn.write_bytes(b"\xff\xfe\x00garbage")
    result = runner.invoke(app, ["import-scn", str(scn)])
    assert result.exit_code == 1 and "is not UTF-8 text" in result.output


def test_explain_knows_the_import_codes() -> None:
    result = runner.invoke(app, ["lint", "--explain", "W301"])
    assert result.exit_code == 0 and "scn-skipped-command" in result.output
