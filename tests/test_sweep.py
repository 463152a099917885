"""`--set` overrides and the sweep: the grid, the Table VI horizons, eq. 29 against SL-AC."""

from __future__ import annotations

import json
import multiprocessing
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from atcctl.cli import app
from atcctl.io.mcap_log import read_log
from atcctl.lang.compile import Override, compile_source
from atcctl.model.grid import Point, PointResult, SweepError, grid, parse_axis, split_values
from atcctl.model.scenario import BiLevel
from atcctl.sweep import sweep
from tests.conftest import EXAMPLES, made_up_result

SCENARIO4 = (EXAMPLES / "scenario4_compute.atc").read_text()

SMALL = """
scenario "small" { duration 20 min  step 10 s }
aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (200, 0) km }
forbidden F { center (100, 8) km  radius 10 km }
layer rough { period 120 s  lookahead 10 min  speed 200 m/s  turn ±0.5 deg/s
              weights { destination 1e-4 } }
layer detailed { period 30 s  speed 200 m/s  turn ±0.5 deg/s  weights { destination 1e-4 } }
controller blc { global rough  local detailed  setpoints { count 2  radius 3 km } }
"""


def test_split_values_keeps_vectors_whole() -> None:
    assert split_values("60,90, 120") == ["60", "90", "120"]
    assert split_values("(1, 2) km,(3,4)km") == ["(1, 2) km", "(3,4)km"]


def test_parse_axis_and_grid() -> None:
    a = parse_axis("rough.period=60,120")
    b = parse_axis("blc.setpoints.radius=2km,5km,8km")
    assert (a.name, a.keys, a.values) == ("rough", ("period",), ("60", "120"))
    assert b.keys == ("setpoints", "radius")
    points = grid([a, b])
    assert len(points) == 6
    assert points[4].settings == (("rough.period", "120"), ("blc.setpoints.radius", "5km"))
    for bad in ("rough.period", "period=60", "rough.=60", "rough.period="):
        with pytest.raises(SweepError, match=r"expected NAME\.KEY=V1,V2"):
            parse_axis(bad)


def test_overrides_replace_settings_with_si_for_bare_numbers() -> None:
    s = compile_source(SCENARIO4, "s4.atc", [Override("rough", ("period",), "60")]).scenario
    assert s is not None
    blc = s.controller("blc")
    assert isinstance(blc, BiLevel)
    # Table VI from the lookahead and the automatic local horizon
    assert (blc.global_layer.period_ms, blc.global_layer.horizon) == (60_000, 30)
    assert blc.local_layer.horizon == 4 and blc.setpoints.every_ms == 60_000
    nested = compile_source(
        SCENARIO4,
        "s4.atc",
        [
            Override("blc", ("setpoints", "radius"), "8 km"),
            Override("rough", ("weights", "destination"), "2e-4"),
        ],
    ).scenario
    assert nested is not None
    assert nested.layer("rough").weights.destination == 2e-4  # type: ignore[union-attr]
    blc = nested.controller("blc")
    assert isinstance(blc, BiLevel) and blc.setpoints.radius_m == 8000.0


def test_overrides_reach_every_kind_of_named_block() -> None:
    """Aircraft, forbidden areas (once silently ignored: their owner is "forbidden area F"),
    layers and controllers each take their own --set, and no other block's."""
    source = (EXAMPLES / "scenario1_static.atc").read_text()
    plain = compile_source(source, "s1.atc").scenario
    assert plain is not None
    area = plain.forbidden[0]
    ac = plain.aircraft[0]
    changed = compile_source(
        source,
        "s1.atc",
        [
            Override(area.name, ("radius",), "12345"),
            Override(ac.name, ("speed",), "190"),
        ],
    ).scenario
    assert changed is not None
    assert changed.forbidden[0].radius_m == 12345.0
    assert [f.radius_m for f in changed.forbidden[1:]] == [f.radius_m for f in plain.forbidden[1:]]
    assert changed.aircraft[0].speed_mps == 190.0


def test_a_bad_override_is_a_diagnostic_pointing_into_the_set_text() -> None:
    result = compile_source(SCENARIO4, "s4.atc", [Override("rough", ("period",), "60km")])
    assert result.scenario is None
    (d,) = [d for d in result.diagnostics if d.is_error]
    assert d.code == "E103" and d.span is not None
    assert d.span.path == "--set rough.period=60km"
    assert d.span.path in result.override_sources


def test_sweep_runs_the_grid_and_the_sl_ac_reference(tmp_path: Path) -> None:
    result = sweep(SMALL, "small.atc", "blc", [parse_axis("rough.period=60,120")], 2, tmp_path)
    assert [r.point.settings for r in result.points] == [
        (("rough.period", "60"),),
        (("rough.period", "120"),),
    ]
    docs = [r.result for r in result.points]
    horizons = [{x.role: x.horizon for x in d.metrics.compute.layers} for d in docs if d]
    assert horizons == [{"global": 10, "local": 4}, {"global": 5, "local": 8}]
    # sl-ac is derived: the global layer at 30 s with the 10 min look-ahead, the same at both
    assert len(result.references) == 1
    (ref,) = result.references.values()
    assert ref.result is not None and ref.result.controller == "sl-ac"
    t_ac, cpu_ac = ref.result.metrics.compute.total_s, ref.result.metrics.compute.cpu_total_s
    for r in result.points:
        assert r.result is not None
        c = r.result.metrics.compute
        assert r.result.reduction_vs_sl_ac == pytest.approx((cpu_ac - c.cpu_total_s) / cpu_ac)
        assert r.result.reduction_vs_sl_ac_wall == pytest.approx((t_ac - c.total_s) / t_ac)
    assert len(list(tmp_path.glob("small.sweep.*.mcap"))) == 3


def test_a_sweep_of_sl_ac_is_its_own_reference() -> None:
    """The first point of each SL-AC configuration is the reference: its reduction is 0, in the
    points and in the references alike (as the --json document lists both)."""
    result = sweep(SMALL, "small.atc", "sl-ac", [parse_axis("rough.period=60,120")], 2, None)
    first, second = (r.result for r in result.points)
    (ref,) = result.references.values()
    assert first is not None and second is not None and ref.result is not None
    assert first.reduction_vs_sl_ac == 0.0 and ref.result == first
    t0, t1 = first.metrics.compute.cpu_total_s, second.metrics.compute.cpu_total_s
    assert second.reduction_vs_sl_ac == pytest.approx((t0 - t1) / t0)


def test_sweep_cli(tmp_path: Path) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    runner = CliRunner()
    ok = runner.invoke(
        app,
        [
            "sweep",
            str(f),
            "-c",
            "blc",
            "--set",
            "rough.period=60,120",
            "--out",
            str(tmp_path / "logs"),
            "--plots",
            str(tmp_path),
            "--json",
        ],
    )
    assert ok.exit_code == 0, ok.output
    assert (tmp_path / "small.sweep.png").stat().st_size > 10_000
    # stderr is no terminal here: a plain line per run (two points and SL-AC's reference)
    done = [x for x in ok.stderr.splitlines() if "runs done" in x]
    assert [x.split(",")[0] for x in done] == [
        f"small.atc · blc: {k}/3 runs done" for k in (1, 2, 3)
    ]
    bad_name = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "ruogh.period=60"])
    assert bad_name.exit_code == 2 and "did you mean 'rough'" in bad_name.output
    bad_value = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=60km"])
    assert bad_value.exit_code == 1
    assert "--set rough.period=60km" in bad_value.output and "nothing was run" in bad_value.output
    bad_grid = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=100"])
    assert bad_grid.exit_code == 1 and "E211" in bad_grid.output  # 100 s is not a multiple of 30


def test_report_of_a_sweep_log_rebuilds_the_point_with_its_overrides(tmp_path: Path) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    runner = CliRunner()
    swept = runner.invoke(
        app,
        [
            "sweep",
            str(f),
            "-c",
            "blc",
            "--set",
            "AC1.destination=(150,0)km",
            "--out",
            str(tmp_path),
            "--json",
        ],
    )
    assert swept.exit_code == 0, swept.output
    point = json.loads(swept.stdout)["points"][0]["result"]
    log = tmp_path / "small.sweep.blc.000.mcap"
    reported = runner.invoke(app, ["report", str(log), "--json"])
    assert reported.exit_code == 0, reported.output
    result = json.loads(reported.stdout)["results"][0]
    assert result["aircraft"] == point["aircraft"]
    assert result["max_intrusion_m"] == point["max_intrusion_m"]
    # and says which --set made the point
    assert json.loads(reported.stdout)["set"] == ["--set AC1.destination=(150,0)km"]
    text = runner.invoke(app, ["report", str(log)])
    assert "sweep point: --set AC1.destination=(150,0)km" in text.stdout


def test_sweep_usage_errors(tmp_path: Path) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    runner = CliRunner()
    twice = runner.invoke(
        app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", "--set", "rough.period=120"]
    )
    assert twice.exit_code == 2 and "given twice" in twice.output
    repeated = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=60,60"])
    assert repeated.exit_code == 2 and "repeats a value" in repeated.output
    jobs = runner.invoke(app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", "-j", "0"])
    assert jobs.exit_code == 2 and "--jobs must be at least 1" in jobs.output
    workers = runner.invoke(
        app, ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", "--workers", "0"]
    )
    assert workers.exit_code == 2 and "--workers must be at least 1, found 0" in workers.output


def test_sweep_output_directories_are_checked_before_anything_runs(tmp_path: Path) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    (tmp_path / "afile").write_text("")
    runner = CliRunner()
    for option in ("--out", "--plots"):
        other = ["--plots", str(tmp_path / "plots")] if option == "--out" else []
        other = other or ["--out", str(tmp_path / "logs")]
        argv = ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", *other]
        result = runner.invoke(app, [*argv, option, str(tmp_path / "afile")])
        assert result.exit_code == 2, result.output
        assert f"{option} '{tmp_path / 'afile'}' cannot be a directory" in result.output
        assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not list(tmp_path.glob("**/*.mcap"))  # nothing ran
    assert not Path("runs").exists() or not list(Path("runs").glob("small.sweep.*"))


def test_each_point_runs_in_a_fresh_process_and_a_crash_is_that_points_failure(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The points are forked from the sweep, one process each; one that raises fails alone."""
    import atcctl.sweep as sweep_module

    def fake_run_point(
        source: str, path: str, controller: str, point: Point, log: Path | None, workers: int
    ) -> PointResult:
        if point.settings == (("rough.period", "90"),) and controller == "blc":
            raise RuntimeError("solver exploded")
        return PointResult(point, made_up_result(log=str(os.getpid())))

    monkeypatch.setattr(sweep_module, "run_point", fake_run_point)
    result = sweep(SMALL, "small.atc", "blc", [parse_axis("rough.period=60,90,120")], 2, None)
    by_value = {r.point.settings[0][1]: r for r in result.points}
    assert by_value["90"].result is None
    assert by_value["90"].errors == ["RuntimeError: solver exploded"]
    pids = [by_value[v].result.log for v in ("60", "120")]  # type: ignore[union-attr]
    (reference,) = result.references.values()
    assert reference.result is not None
    pids.append(reference.result.log)
    assert len(set(pids)) == 3 and str(os.getpid()) not in pids
    assert not result.interrupted


def test_a_point_whose_process_is_killed_fails_alone_and_says_how(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import signal

    import atcctl.sweep as sweep_module

    def fake_run_point(
        source: str, path: str, controller: str, point: Point, log: Path | None, workers: int
    ) -> PointResult:
        if point.settings == (("rough.period", "90"),) and controller == "blc":
            os.kill(os.getpid(), signal.SIGKILL)
        return PointResult(point, made_up_result())

    monkeypatch.setattr(sweep_module, "run_point", fake_run_point)
    result = sweep(SMALL, "small.atc", "blc", [parse_axis("rough.period=60,90,120")], 2, None)
    by_value = {r.point.settings[0][1]: r for r in result.points}
    assert by_value["90"].result is None
    assert by_value["90"].errors == [
        "the point's process ended without a result (killed by signal SIGKILL)"
    ]
    assert by_value["60"].result is not None and by_value["120"].result is not None


def test_sweep_repeat_gives_medians_of_identical_runs(tmp_path: Path) -> None:
    result = sweep(
        SMALL, "small.atc", "blc", [parse_axis("rough.period=60,120")], 2, tmp_path, repeat=2
    )
    (ref,) = result.references.values()
    assert ref.result is not None and ref.result.repeats == 2
    for r in result.points:
        doc = r.result
        assert doc is not None and doc.repeats == 2 and doc.repeats_identical
        runs = doc.compute_runs
        assert doc.compute.cpu_total_s == pytest.approx(
            (runs[0].cpu_total_s + runs[1].cpu_total_s) / 2
        )
        assert [x.sqp_iterations for x in runs[0].layers] == [
            x.sqp_iterations for x in runs[1].layers
        ]
        cpu_ac = ref.result.compute.cpu_total_s
        assert doc.reduction_vs_sl_ac == pytest.approx((cpu_ac - doc.compute.cpu_total_s) / cpu_ac)
        assert len(doc.reduction_runs) == 2
        out = doc.to_json()
        assert out["repeats"] == 2 and len(out["compute_runs"]) == 2
    # three runs (SL-AC and two points), twice: the first under the single run's log name
    assert len(list(tmp_path.glob("small.sweep.*.mcap"))) == 6
    assert len(list(tmp_path.glob("small.sweep.*.r2.mcap"))) == 3
    first = read_log(tmp_path / "small.sweep.blc.000.mcap")
    again = read_log(tmp_path / "small.sweep.blc.000.r2.mcap")
    np.testing.assert_array_equal(first.states, again.states)


def test_sweep_cli_repeat(tmp_path: Path) -> None:
    f = tmp_path / "small.atc"
    f.write_text(SMALL)
    runner = CliRunner()
    args = ["sweep", str(f), "-c", "blc", "--set", "rough.period=60", "--out", str(tmp_path)]
    ok = runner.invoke(app, [*args, "--repeat", "2", "--json"])
    assert ok.exit_code == 0, ok.output
    doc = json.loads(ok.stdout)
    (point,) = doc["points"]
    assert point["result"]["repeats"] == 2 and point["result"]["repeats_identical"] is True
    assert len(point["result"]["compute_runs"]) == 2
    assert [ref["repeats"] for ref in doc["references"]] == [2]
    bad = runner.invoke(app, [*args, "--repeat", "0"])
    assert bad.exit_code == 2 and "--repeat must be at least 1" in bad.output


def test_a_sweep_point_may_have_solver_processes(tmp_path: Path) -> None:
    """``--workers 2``: each point's run has its own solver processes (the point's process is
    not daemonic, which would forbid them) and flies as with one."""
    from tests.test_cli_run import SHORT_BLC_ONLY

    axes = [parse_axis("detailed.horizon=6")]
    for n in ("1", "2"):
        (tmp_path / n).mkdir()
    one, two = (
        sweep(SHORT_BLC_ONLY, "short.atc", "blc", axes, 1, tmp_path / n, workers=int(n))
        for n in ("1", "2")
    )
    assert not two.interrupted and all(r.result is not None for r in two.points)
    assert not multiprocessing.active_children()
    for a, b in zip(one.points, two.points, strict=True):
        assert a.result is not None and b.result is not None
        assert a.result.metrics.aircraft == b.result.metrics.aircraft
        assert a.result.metrics.min_separation_m == b.result.metrics.min_separation_m
    for name in ("short.sweep.blc.000.mcap", "short.sweep.sl-ac.000.mcap"):
        a_log, b_log = read_log(tmp_path / "1" / name), read_log(tmp_path / "2" / name)
        assert a_log.plans == b_log.plans
        np.testing.assert_array_equal(a_log.states, b_log.states)
