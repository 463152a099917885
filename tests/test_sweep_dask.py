"""``atcctl sweep --executor dask``: on a LocalCluster, the same table and logs as the local
executor's (compute aside); its errors as the CLI's, without a traceback."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import atcctl.sweep_dask as sweep_dask
from atcctl.cli import app
from atcctl.io.mcap_log import read_log
from atcctl.model.grid import Point, PointResult
from atcctl.sweep import ExecutorError, Task, parse_executor
from tests.test_sweep import SMALL

runner = CliRunner()

# what a run measures of its own compute: wall and CPU times, and eq. 29 computed from them
TIMES = {"total_s", "mean_s", "max_s", "realtime_margin", "reduction_vs_sl_ac_wall"}


def _compute_aside(value: Any) -> Any:
    """A --json document without the figures that measure compute, and each log by its name."""
    if isinstance(value, dict):
        return {
            k: Path(v).name if k == "log" and v else _compute_aside(v)
            for k, v in value.items()
            if k not in TIMES and not k.startswith("cpu_") and not k.startswith("reduction")
        }
    if isinstance(value, list):
        return [_compute_aside(v) for v in value]
    return value


def _sweep(f: Path, out: Path, *executor: str) -> dict[str, Any]:
    args = ["sweep", str(f), "-c", "blc", "--set", "rough.period=60,120", "--repeat", "2"]
    done = runner.invoke(app, [*args, "--out", str(out), "--json", *executor])
    assert done.exit_code == 0, done.output
    return json.loads(done.stdout)  # type: ignore[no-any-return]


@pytest.mark.skipif(not sweep_dask.dask_installed(), reason="needs the dask extra")
def test_a_sweep_on_a_local_cluster_gives_the_local_executors_table_and_logs(
    tmp_path: Path,
) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    local = _sweep(f, tmp_path / "local")
    dask = _sweep(f, tmp_path / "dask", "--executor", "dask")
    assert _compute_aside(dask) == _compute_aside(local)
    for doc in (local, dask):  # the repeats' medians are there, and eq. 29 on them
        for p in doc["points"]:
            assert p["result"]["repeats"] == 2 and p["result"]["reduction_vs_sl_ac"] is not None
    names = sorted(p.name for p in (tmp_path / "local").iterdir())
    assert len(names) == 6  # SL-AC and the two points, twice
    assert sorted(p.name for p in (tmp_path / "dask").iterdir()) == names
    for name in names:
        a, b = read_log(tmp_path / "local" / name), read_log(tmp_path / "dask" / name)
        assert b.complete and (a.source, a.overrides, a.controller) == (
            b.source,
            b.overrides,
            b.controller,
        )
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.inputs, b.inputs)
        assert (a.plans, a.setpoints, a.events) == (b.plans, b.setpoints, b.events)
        assert [(s.t_ms, s.iterations, s.status) for s in a.solves] == [
            (s.t_ms, s.iterations, s.status) for s in b.solves
        ]


def test_the_executor_is_local_dask_or_a_dask_address() -> None:
    assert parse_executor("local") is None
    assert parse_executor("dask") == ""
    assert parse_executor("dask://10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    for bad in ("Dask", "dask://host", "dask://:8786", "tcp://h:8786", "dask://h:port"):
        with pytest.raises(ExecutorError, match="--executor must be one of local, dask, dask://"):
            parse_executor(bad)
    f = Path(__file__).parent.parent / "examples" / "head_on.atc"
    done = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "x.y=1", "--executor", "k"])
    assert done.exit_code == 2 and "--executor must be one of" in done.output


def test_without_dask_the_sweep_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(sweep_dask, "dask_installed", lambda: False)
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    args = ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", "--executor", "dask"]
    done = runner.invoke(app, [*args, "--out", str(tmp_path)])
    assert done.exit_code == 2, done.output
    assert "pip install 'atcctl[dask]'" in done.output
    assert not list(tmp_path.glob("*.mcap"))


@pytest.mark.skipif(not sweep_dask.dask_installed(), reason="needs the dask extra")
def test_an_unreachable_scheduler_is_an_error_without_a_traceback(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(sweep_dask, "CONNECT_TIMEOUT_S", 1)
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    args = ["sweep", str(f), "-c", "blc", "--set", "rough.period=60"]
    done = runner.invoke(app, [*args, "--out", str(tmp_path), "--executor", "dask://127.0.0.1:9"])
    assert done.exit_code == 2, done.output
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in done.output
    assert "Traceback" not in done.output and isinstance(done.exception, SystemExit)
    assert not list(tmp_path.glob("*.mcap"))


def test_a_point_that_raises_on_a_worker_fails_alone_as_a_local_one_does(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """What a worker runs, here in this process: the local executor's message for a crash, and a
    good run's log bytes with the result naming the log where the sweep writes it."""
    point = Point(0, (("rough.period", "60"),), ())
    target = tmp_path / "small.sweep.blc.000.mcap"
    args = (SMALL, "small.atc", "blc", point, target)
    result, data = sweep_dask._remote_point(args, 1)
    assert result.result is not None and result.result.log == str(target)
    assert data is not None and data.startswith(b"\x89MCAP")
    assert not target.exists()  # written by the sweep's process, from the bytes

    def exploding(*args: object) -> PointResult:
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(sweep_dask, "run_point", exploding)
    failed, _ = sweep_dask._remote_point(args, 1)
    assert failed == PointResult(point, None, ["RuntimeError: solver exploded"])

    @dataclasses.dataclass
    class LostFuture:
        status: str = "error"

        def exception(self) -> BaseException:
            return RuntimeError("worker lost")

    lost = sweep_dask._collected(LostFuture(), Task("point", (0, 1), args))
    assert lost.errors == ["the point's task ended without a result (RuntimeError: worker lost)"]
