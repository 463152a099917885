"""atcctl's Python API (atcctl/api.py), and the examples of README.md and docs/python.md run as
they are shown."""

from __future__ import annotations

import doctest
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import atcctl
from atcctl import api
from tests.conftest import EXAMPLES, ROOT
from tests.test_cli import HEAVY

# short enough to run in a second: two aircraft head-on, a bi-level and a single-level controller
SHORT = """
scenario { duration 4 min  step 5 s }
aircraft AC1 { position (0, 0) km    heading 90 deg   speed 200 m/s  destination (100, 0) km }
aircraft AC2 { position (100, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
layer rough { period 30 s  horizon 6  speed 200 m/s  accel 0 m/s2  turn ±0.5 deg/s
              weights { destination 1e-4 }  separation on }
layer detailed extends rough { period 10 s  horizon 6  separation off }
controller blc { global rough  local detailed  setpoints { count 2  radius 2 km } }
controller slow { layer rough }
"""


@pytest.fixture(scope="module")
def short() -> atcctl.Scenario:
    return atcctl.load(SHORT, name="short.atc")


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory, short: atcctl.Scenario) -> atcctl.Result:
    return short.run("blc", out=tmp_path_factory.mktemp("runs") / "sub" / "short.blc.mcap")


def _imported_after(code: str) -> set[str]:
    """The top-level packages loaded by ``code`` in a fresh interpreter."""
    listing = "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))"
    script = f"import sys\n{code}\n{listing}"
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return set(done.stdout.split())


def test_import_and_load_import_neither_numpy_nor_the_solver() -> None:
    assert not _imported_after("import atcctl") & HEAVY
    code = "import atcctl\nassert atcctl.load('examples/head_on.atc').warnings"
    assert not _imported_after(code) & HEAVY


def test_the_api_is_re_exported_from_atcctl() -> None:
    for name in atcctl.__all__:
        assert getattr(atcctl, name) is getattr(api, name, atcctl.__version__)
    assert set(atcctl.__all__) <= set(dir(atcctl))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = atcctl.nothing


def test_load_a_file_or_its_text() -> None:
    from_file = atcctl.load(EXAMPLES / "head_on.atc")
    from_text = atcctl.load((EXAMPLES / "head_on.atc").read_text(), name="head_on.atc")
    assert from_file.model.aircraft == from_text.model.aircraft
    assert from_file.aircraft == ("AC1", "AC2") and "blc" in from_file.controllers
    assert [d.code for d in from_text.warnings] == [d.code for d in from_file.warnings]
    assert {d.span.path for d in from_text.warnings if d.span} == {"head_on.atc"}
    assert "Head-on conflict" in repr(from_file)


def test_errors_carry_the_diagnostics_and_no_traceback_from_inside() -> None:
    with pytest.raises(atcctl.ScenarioError) as caught:
        atcctl.load(SHORT.replace("heading 90 deg", "hedding 90 deg"), name="bad.atc")
    e = caught.value
    assert e.__cause__ is None and e.__context__ is None
    assert [d.code for d in e.diagnostics if d.is_error] == ["E102"]
    assert "\nbad.atc:3:38: error[E102]: unknown setting 'hedding'" in str(e)
    assert " --> bad.atc:3:" in e.render() and "^^^^^^^" in e.render()
    missing = r"cannot read 'missing\.atc': No such file"
    with pytest.raises(atcctl.ScenarioError, match=missing) as c:
        atcctl.load("missing.atc")
    assert c.value.__suppress_context__ and not c.value.diagnostics  # the OSError is not shown
    with pytest.raises(atcctl.ScenarioError, match="not a scenario file"):
        atcctl.load(EXAMPLES)
    assert issubclass(atcctl.OptionError, atcctl.AtcctlError)
    assert issubclass(atcctl.OptionError, ValueError)


def test_bad_options_are_option_errors(short: atcctl.Scenario) -> None:
    with pytest.raises(atcctl.OptionError, match="no controller 'blx'; did you mean 'blc'"):
        short.run("blx")
    with pytest.raises(atcctl.OptionError, match="workers must be at least 1, found 0"):
        short.run(workers=0)


def test_a_run_without_a_log_keeps_none(short: atcctl.Scenario) -> None:
    result = short.run(workers=1)  # the file's blc
    assert result.controller == "blc" and result.log is None
    assert result.to_json()["log"] is None and not result.interrupted and result.complete


def test_the_same_file_gives_the_same_run(short: atcctl.Scenario, logged: atcctl.Result) -> None:
    again = atcctl.load(SHORT, name="short.atc").run("blc", workers=1)
    for name in logged.aircraft:
        assert np.array_equal(logged.trajectory(name).states, again.trajectory(name).states)
        assert np.array_equal(logged.trajectory(name).inputs, again.trajectory(name).inputs)
    assert logged.plans == again.plans and logged.setpoints == again.setpoints
    first, second = logged.to_json(), again.to_json()
    for doc in (first, second):
        doc.pop("compute"), doc.pop("log")
    assert first == second


def test_a_result_holds_the_json_the_trajectories_and_the_records(logged: atcctl.Result) -> None:
    doc = logged.to_json()
    assert doc["controller"] == "blc" and doc["log"] == str(logged.log)
    assert logged.log is not None and logged.log.parent.name == "sub"  # the directory was made
    assert doc["compute"] == logged.compute.to_json()
    assert logged.compute.solves == len(logged.solves) > 0
    ac1 = logged.trajectory("AC1")
    assert ac1.t[0] == 0.0 and ac1.x[0] == 0.0 and ac1.v[0] == 200.0
    assert ac1.heading[0] == pytest.approx(np.pi / 2)
    assert np.array_equal(ac1.t, np.arange(0, 241, 5.0))  # 4 min at 5 s, none arrived
    assert (ac1.accel == 0).all() and (np.abs(ac1.turn_rate) <= np.radians(0.5) + 1e-12).all()
    assert {p.role for p in logged.plans} == {"global", "local"}
    # count 2 positions per aircraft, and the next (which `target next` aims at)
    assert logged.setpoints and logged.setpoints[0].positions.shape == (2, 3, 2)
    with pytest.raises(atcctl.OptionError, match="no aircraft 'AC3'"):
        logged.trajectory("AC3")


def test_read_log_gives_the_same_result(logged: atcctl.Result) -> None:
    assert logged.log is not None
    again = atcctl.read_log(logged.log)
    assert again.to_json() == logged.to_json()
    assert again.scenario.model == logged.scenario.model
    for name in logged.aircraft:
        assert np.array_equal(again.trajectory(name).states, logged.trajectory(name).states)
    assert again.plans == logged.plans and again.solves == logged.solves


def test_read_log_errors(tmp_path: Path) -> None:
    with pytest.raises(atcctl.LogReadError, match="is not an MCAP file"):
        atcctl.read_log(EXAMPLES / "head_on.atc")
    with pytest.raises(atcctl.LogReadError, match="cannot read"):
        atcctl.read_log(tmp_path / "none.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(atcctl.LogReadError, match="holds no run record"):
        atcctl.read_log(tmp_path / "empty.mcap")


def test_a_log_that_cannot_be_written_is_a_run_error(
    short: atcctl.Scenario, tmp_path: Path
) -> None:
    with pytest.raises(atcctl.RunError, match="cannot write the log"):
        short.run("slow", out=tmp_path, workers=1)  # a directory


def test_plots_are_figures(logged: atcctl.Result, tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    assert isinstance(logged.plot(), Figure)
    written = tmp_path / "sep.svg"
    fig = atcctl.plot([logged, logged], "separation", out=written, labels=["a", "b"])
    assert isinstance(fig, Figure) and written.read_text().startswith("<?xml")
    with pytest.raises(atcctl.OptionError, match="unknown plot kind 'paths'"):
        logged.plot("paths")
    with pytest.raises(atcctl.OptionError, match=r"must end in \.png or \.svg"):
        logged.plot("compute", out=tmp_path / "x.pdf")


# --- the documentation's examples, run as shown ------------------------------------------------

_FENCE = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)


def _run_examples(doc: Path) -> tuple[int, int, str]:
    """Every ``>>>`` example of ``doc``'s python blocks, in order, sharing their names as a
    notebook would: (examples, failures, the failures' report)."""
    text = doc.read_text(encoding="utf-8")
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    report: list[str] = []
    names: dict[str, object] = {}
    for match in _FENCE.finditer(text):
        if ">>>" not in match.group(1):
            continue
        line = text.count("\n", 0, match.start(1))
        test = parser.get_doctest(match.group(1), names, f"{doc.name}:{line + 1}", str(doc), line)
        runner.run(test, out=report.append, clear_globs=False)
        names = test.globs
    return runner.tries, runner.failures, "".join(report)


@pytest.mark.parametrize("doc", [ROOT / "README.md", ROOT / "docs" / "python.md"], ids=str)
def test_the_documented_examples_run_as_shown(
    doc: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # from the repository's top directory, as the documents say, but writing elsewhere
    (tmp_path / "examples").symlink_to(EXAMPLES)
    monkeypatch.chdir(tmp_path)
    attempted, failed, report = _run_examples(doc)
    assert attempted > 5
    assert failed == 0, report
