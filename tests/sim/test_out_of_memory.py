"""A solve that runs out of memory ends the run cleanly (issue 11, item 3): the log is closed with
the metrics of what ran, and `atcctl run` says so and exits 1 instead of dying."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from atcctl.check import check_source
from atcctl.cli import app
from atcctl.control import controllers
from atcctl.io.mcap_log import read_log
from atcctl.model.records import EventKind
from atcctl.sim.run import SolveOutOfMemory, run
from tests.test_cli_run import SHORT_BLC_ONLY

FAIL_AT_MS = 60_000  # the third global solve (every 30 s)


@pytest.fixture
def out_of_memory_later(monkeypatch: pytest.MonkeyPatch) -> None:
    """The global layer's solves run out of memory from t = 60 s, as numpy does when an
    allocation fails (numpy's _ArrayMemoryError is a MemoryError)."""
    real = controllers.LayerSolver.solve

    def solve(self: controllers.LayerSolver, t_ms: int, group: Any, ocp: Any) -> Any:
        if t_ms >= FAIL_AT_MS and self.layer.name == "rough":
            raise MemoryError("Unable to allocate 7.70 GiB for an array")
        return real(self, t_ms, group, ocp)

    monkeypatch.setattr(controllers.LayerSolver, "solve", solve)


@pytest.mark.usefixtures("out_of_memory_later")
def test_the_run_ends_with_the_log_closed(tmp_path: Path) -> None:
    scenario = check_source(SHORT_BLC_ONLY, "short.atc").scenario
    assert scenario is not None
    log = tmp_path / "oom.mcap"
    with pytest.raises(SolveOutOfMemory) as caught:
        run(scenario, scenario.controllers[0], log)
    e = caught.value
    assert (e.layer, e.t_ms, e.log) == ("rough", FAIL_AT_MS, log)
    assert str(e).startswith("out of memory solving layer rough at t = 60 s (estimated ")
    assert str(e).endswith("; the log keeps what ran")
    logged = read_log(log)
    assert logged.complete and logged.metrics is not None
    assert logged.metrics.interrupted
    stopped = [ev for ev in logged.events if ev.kind == EventKind.INTERRUPTED]
    assert [ev.data["reason"] for ev in stopped] == ["out of memory"]
    assert stopped[0].t_ms == FAIL_AT_MS
    globals_ = [s.t_ms for s in logged.solves if s.layer == "rough"]
    assert globals_ == [0, 30_000]  # what ran before it
    assert not [s for s in logged.solves if s.t_ms > FAIL_AT_MS]  # nothing after it


@pytest.mark.usefixtures("out_of_memory_later")
def test_atcctl_run_says_so_and_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "short.atc"
    path.write_text(SHORT_BLC_ONLY)
    log = tmp_path / "oom.mcap"
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(log)])
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    assert "error: out of memory solving layer rough at t = 60 s (estimated" in text
    assert "the log keeps what ran" in text
    assert read_log(log).complete
