"""``atcctl lint``: exit codes, text and JSON output, --explain."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from atcctl.cli import app
from atcctl.diagnostics import Diagnostic
from atcctl.model.scenario import Scenario
from tests.conftest import EXAMPLES

runner = CliRunner()
CORPUS = Path(__file__).parent / "corpus"


def test_examples_lint_clean() -> None:
    result = runner.invoke(app, ["lint", *map(str, sorted(EXAMPLES.glob("*.atc")))])
    assert result.exit_code == 0, result.output
    assert "10 files checked: 0 errors" in result.output


def test_errors_exit_1_and_render_like_rustc() -> None:
    result = runner.invoke(app, ["lint", str(CORPUS / "E102_unknown_setting.atc")])
    assert result.exit_code == 1
    assert "error[E102]: unknown setting 'hedding' in aircraft AC1" in result.output
    assert f"--> {CORPUS / 'E102_unknown_setting.atc'}:3:5" in result.output
    assert "    hedding     90 deg\n" in result.output and "^^^^^^^" in result.output
    assert "help: replace 'hedding' with 'heading'" in result.output


def test_warnings_alone_exit_0() -> None:
    result = runner.invoke(app, ["lint", str(CORPUS / "W221_coarse_layer.atc")])
    assert result.exit_code == 0 and "warning[W221]" in result.output


def test_missing_file_is_a_usage_error() -> None:
    result = runner.invoke(app, ["lint", "no/such/file.atc", str(EXAMPLES / "head_on.atc")])
    assert result.exit_code == 2
    assert "cannot read 'no/such/file.atc'" in result.output


def test_no_files_is_a_usage_error() -> None:
    assert runner.invoke(app, ["lint"]).exit_code == 2


def test_lint_reads_standard_input_for_a_dash() -> None:
    bad = (CORPUS / "E102_unknown_setting.atc").read_bytes()
    result = runner.invoke(app, ["lint", "--format", "json", "-"], input=bad)
    assert result.exit_code == 1
    (report,) = json.loads(result.output)["files"]
    assert report["path"] == "<stdin>"
    assert [d["code"] for d in report["diagnostics"]] == ["E102"]
    assert report["diagnostics"][0]["span"]["path"] == "<stdin>"
    good = runner.invoke(app, ["lint", "-"], input=(EXAMPLES / "head_on.atc").read_bytes())
    assert good.exit_code == 0 and "0 errors" in good.output


def test_json_format() -> None:
    files = [str(CORPUS / "E104_missing_unit.atc"), str(EXAMPLES / "head_on.atc")]
    result = runner.invoke(app, ["lint", "--format", "json", *files])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert [f["path"] for f in data["files"]] == files
    (d,) = data["files"][0]["diagnostics"]
    assert d["code"] == "E104" and d["severity"] == "error"
    assert d["message"] == "expected a unit after 250, e.g. m/s, kt or km/h"
    assert d["span"] == {"path": files[0], "line": 4, "column": 17, "end_line": 4, "end_column": 20}
    assert data["errors"] == 1 and data["warnings"] == data["files"][1]["warnings"] > 0


def test_explain() -> None:
    result = runner.invoke(app, ["lint", "--explain", "w221"])
    assert result.exit_code == 0
    assert "W221" in result.output and "eq. 28" in result.output
    unknown = runner.invoke(app, ["lint", "--explain", "E999"])
    assert unknown.exit_code == 2 and "unknown diagnostic code" in unknown.output


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.startswith("atcctl ")


def test_not_a_regular_file_is_a_usage_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["lint", "/dev/zero", str(tmp_path)])
    assert result.exit_code == 2
    assert "not a regular file" in result.output and "a directory" in result.output


def test_line_endings_and_unicode_separators(tmp_path: Path) -> None:
    lines = [
        "# a comment with\u2028 a line separator and a \f form feed",
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (9, 0) km }",
        "layer L { period 30 s  horizon 4  speed 200 m/s  turn ±0.5 deg/s  hedding 3 }",
        "controller c { layer L }",
    ]
    for sep in ("\n", "\r\n", "\r"):
        f = tmp_path / "le.atc"
        f.write_bytes(sep.join(lines).encode())
        result = runner.invoke(app, ["lint", str(f)])
        assert result.exit_code == 1
        assert f"{f}:3:67" in result.output
        assert "3 | layer L {" in result.output


# Issue 11's reproducers: values finite as written, too large once in SI units, that overflowed
# the design rules' arithmetic (a traceback and exit 1, like a finding).
HUGE = [
    ("scenario1_static.atc", "radius 50 km }", "radius 1e160 m }", "'radius' in forbidden area"),
    ("head_on.atc", "separation  5 nm", "separation  1e299 nm", "'separation' in scenario"),
    ("head_on.atc", "speed 200 m/s;", "speed 1e299 m/s;", "'speed' in layer rough"),
]


@pytest.mark.parametrize(("example", "old", "new", "owner"), HUGE)
def test_values_too_large_for_the_rules_are_e112_not_a_crash(
    example: str, old: str, new: str, owner: str, tmp_path: Path
) -> None:
    f = tmp_path / example
    text = (EXAMPLES / example).read_text(encoding="utf-8")
    assert old in text
    f.write_text(text.replace(old, new, 1))
    result = runner.invoke(app, ["lint", str(f)])
    assert result.exit_code == 1, result.output
    assert isinstance(result.exception, SystemExit)  # an exit, not an exception caught
    assert f"error[E112]: {owner}" in result.output
    assert "is beyond the largest" in result.output


def _crash_on(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Make the design rules raise on files called ``name``, as a bug in a rule would."""
    from atcctl.lint import lint_scenario as real

    def lint_scenario(scenario: Scenario) -> list[Diagnostic]:
        if Path(scenario.path).name == name:
            raise OverflowError(34, "Numerical result out of range")
        return real(scenario)

    monkeypatch.setattr("atcctl.check.lint_scenario", lint_scenario)


def test_an_internal_error_has_its_own_exit_code_and_the_other_files_are_checked(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _crash_on(monkeypatch, "crash.atc")
    crash = tmp_path / "crash.atc"
    crash.write_text((EXAMPLES / "head_on.atc").read_text(encoding="utf-8"))
    broken = CORPUS / "E102_unknown_setting.atc"
    result = runner.invoke(app, ["lint", str(crash), str(broken), str(EXAMPLES / "head_on.atc")])
    assert result.exit_code == 3
    assert result.stderr == (
        f"error: internal error, please report: {crash}: OverflowError: "
        "(34, 'Numerical result out of range')\n"
    )
    assert "error[E102]" in result.stdout  # the files after it were checked
    assert "2 files checked: 1 error" in result.stdout
    as_json = runner.invoke(app, ["lint", "--format", "json", str(crash), str(broken)])
    assert as_json.exit_code == 3
    data = json.loads(as_json.stdout)
    assert [f["path"] for f in data["files"]] == [str(broken)]
    assert data["internal_errors"] == [
        {
            "path": str(crash),
            "error": f"internal error, please report: {crash}: OverflowError: "
            "(34, 'Numerical result out of range')",
        }
    ]


def test_run_compare_and_sweep_report_an_internal_error_with_exit_3(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _crash_on(monkeypatch, "crash.atc")
    crash = tmp_path / "crash.atc"
    crash.write_text((EXAMPLES / "head_on.atc").read_text(encoding="utf-8"))
    for args in (
        ["run", str(crash)],
        ["compare", str(crash), "--controllers", "blc"],
        ["sweep", str(crash), "-c", "blc", "--set", "rough.period=60"],
    ):
        result = runner.invoke(app, [*args, "--out", str(tmp_path / "out")])
        assert result.exit_code == 3, (args, result.output)
        assert result.stderr.startswith(
            f"error: internal error, please report: {crash}: OverflowError:"
        ), args
        assert not (tmp_path / "out").exists()


def test_output_of_a_garbage_file_is_capped(tmp_path: Path) -> None:
    # 50 diagnostics of one code are listed; the 51st stands for the rest, and the counts stay.
    f = tmp_path / "braces.atc"
    f.write_text("}" * 5000)
    result = runner.invoke(app, ["lint", str(f)])
    assert result.exit_code == 1
    assert result.output.count("error[E003]") == 51
    assert "note: and 4,949 more E003 like it in this file, not listed" in result.output
    assert "1 file checked: 5000 errors, 0 warnings" in result.output
    assert len(result.output) < 200_000


def test_at_most_100_diagnostics_are_drawn_per_file(tmp_path: Path) -> None:
    f = tmp_path / "garbage.atc"
    f.write_text("aircraft A { 5 }\n" * 60 + "}" * 60)  # 51 E001 listed, 51 E003
    result = runner.invoke(app, ["lint", str(f)])
    assert result.exit_code == 1
    assert "2 more diagnostics not shown" in result.output


def test_json_of_a_garbage_file_is_capped(tmp_path: Path) -> None:
    f = tmp_path / "braces.atc"
    f.write_text("}" * 200_000)
    result = runner.invoke(app, ["lint", "--format", "json", str(f)])
    assert result.exit_code == 1
    data = json.loads(result.output)
    [file] = data["files"]
    assert (file["errors"], data["errors"], len(file["diagnostics"])) == (200_000, 200_000, 51)
    assert file["diagnostics"][-1]["more"] == 199_949
    assert "more" not in file["diagnostics"][0]
    assert len(result.output) < 100_000


def modules_after(*args: str) -> set[str]:
    """The top-level packages loaded by ``atcctl ARGS`` in a fresh interpreter."""
    code = (
        "import sys\n"
        f"sys.argv = ['atcctl', *{list(args)!r}]\n"
        "from atcctl.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(done.stdout.split("\n")[-2].split())


HEAVY = {
    "numpy",
    "scipy",
    "qpsolvers",
    "piqp",
    "clarabel",
    "matplotlib",
    "mcap",
    "dask",
    "distributed",
}


@pytest.mark.parametrize(
    "args",
    [
        ("--help",),
        ("lint", str(EXAMPLES / "head_on.atc")),
        ("lint", "--explain", "W230"),
        # encounters and circles are closed-form geometry; only random traffic needs numpy
        ("lint", str(EXAMPLES / "encounter.atc"), str(EXAMPLES / "circle.atc")),
    ],
)
def test_help_and_lint_load_neither_numpy_nor_the_solver(args: tuple[str, ...]) -> None:
    loaded = modules_after(*args)
    assert "atcctl" in loaded and "typer" in loaded
    assert not loaded & HEAVY, loaded & HEAVY
