"""The corpus of broken files: at least one per diagnostic code, each checked against its
rendered output (golden files). Regenerate with ``ATCCTL_UPDATE_GOLDEN=1 python -m pytest``.
The ``.scn`` files are BlueSky scenarios, rendered as ``atcctl import-scn`` reports them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from atcctl.check import all_codes, check_file, check_source
from atcctl.io.bluesky import Origin
from atcctl.io.scn_import import import_scn
from atcctl.lang.source import MAX_SOURCE_BYTES
from atcctl.report.render import render_all

CORPUS = Path(__file__).parent / "corpus"
CASES = sorted([*CORPUS.glob("*.atc"), *CORPUS.glob("*.scn")])
# Codes whose fixture is made by a test rather than stored (a 1 MiB file does not belong in git).
GENERATED = {"E011"}


def rendered(path: Path) -> tuple[str, set[str]]:
    if path.suffix == ".scn":
        source = path.read_text(encoding="utf-8")
        diagnostics = import_scn(source, str(path), Origin()).diagnostics
    else:
        report = check_file(path)
        source, diagnostics = report.source, report.diagnostics
    name = f"corpus/{path.name}"
    text = render_all(list(diagnostics), {str(path): source}).plain.replace(str(path), name)
    return text, {d.code for d in diagnostics}


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_golden(path: Path) -> None:
    text, codes = rendered(path)
    code = path.stem.split("_")[0]
    assert code in codes, f"{path.name} should produce {code}, got {sorted(codes)}"
    golden = path.with_suffix(".expected")
    if os.environ.get("ATCCTL_UPDATE_GOLDEN"):
        golden.write_text(text, encoding="utf-8")
    assert golden.exists(), f"missing {golden.name}: run with ATCCTL_UPDATE_GOLDEN=1"
    assert text == golden.read_text(encoding="utf-8")


def test_every_code_has_a_fixture() -> None:
    covered = {p.stem.split("_")[0] for p in CASES} | GENERATED
    missing = sorted(set(all_codes()) - covered)
    assert not missing, f"codes without a corpus file: {missing}"


def test_every_code_has_an_explanation() -> None:
    for info in all_codes().values():
        assert info.summary and len(info.explanation) > 40, info.code


def test_file_too_large(tmp_path: Path) -> None:
    big = tmp_path / "big.atc"
    big.write_text("# padding\n" * (MAX_SOURCE_BYTES // 10 + 1))
    report = check_file(big)
    assert [d.code for d in report.diagnostics] == ["E011"]
    assert "1 MiB" in report.diagnostics[0].message


def test_several_errors_in_one_file_are_all_reported() -> None:
    source = """\
aircraft A { position (0, 0) km  hedding 90 deg  speed 200 m/s  destination (9, 0) km }
aircraft B { position 0 km  heading 90 deg  speed 250  destination (9, 9) km }
forbidden F { center (5, 5) km  radius 1 km  radius 2 km }
layer L { period 30 km  horizon 8  speed 200 mps  turn ±0.5 deg/s }
controller c { layer L }
"""
    report = check_source(source, "joined.atc")
    codes = [d.code for d in report.diagnostics]
    assert sorted(codes) == ["E102", "E103", "E104", "E105", "E106", "E107"]
