"""The reactive controllers (atcctl/control/reactive.py) in runs: what MVP commands first, how
the commands become inputs, resolving and resuming, `none` flying to the destination, the
built-in names, determinism, and the log of a run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from atcctl.cli import app
from atcctl.control.controllers import PlanRecord, StepRecord
from atcctl.control.reactive import ReactiveController, track_inputs
from atcctl.io.mcap_log import read_log
from atcctl.model.records import EventKind
from atcctl.model.resolve import choose_controller, derive_controller
from atcctl.model.scenario import Bounds, Range, Reactive, ReactiveKind, Resolution, Scenario
from atcctl.sim.plant import Plant
from atcctl.sim.replay import metrics_from_log
from atcctl.sim.run import run
from tests.conftest import EXAMPLES
from tests.sim.conftest import compile_scenario

DEG = math.pi / 180.0
DELTA = 5 * 1852.0
HEAD_ON = EXAMPLES / "head_on.atc"
CROSSING_FILE = Path(__file__).parents[1] / "fixtures" / "crossing.atc"

# The crossing of tests/control/test_mvp.py, with bounds that clip nothing in the first step
CROSSING = """
scenario "crossing" { duration 20 min  step 1 s  separation 5 nm }
aircraft AC1 { position (-60, 0) km  heading 90 deg  speed 200 m/s  destination (140, 0) km }
aircraft AC2 { position (0, -50) km  heading 0 deg   speed 200 m/s  destination (0, 150) km }
controller mvp  { kind mvp   speed 150 .. 250 m/s  accel ±0.5 m/s2  turn ±3 deg/s }
controller none { kind none  speed 150 .. 250 m/s  accel ±0.5 m/s2  turn ±3 deg/s }
"""


def chosen(scenario: Scenario, name: str) -> Reactive:
    spec = choose_controller(scenario, name)
    assert isinstance(spec, Reactive)
    return spec


def test_the_first_step_commands_mvp_s_velocity_and_inputs_that_reach_it() -> None:
    scenario = compile_scenario(CROSSING)
    spec = chosen(scenario, "mvp")
    controller = ReactiveController(spec, scenario)
    records = controller.on_step(0, Plant(scenario))
    step, plan = records[0], records[1]
    assert isinstance(step, StepRecord) and isinstance(plan, PlanRecord)
    assert (step.status, step.aircraft, plan.aircraft) == ("resolving", (0, 1), (0, 1))
    assert step.total_cpu_time > 0.0 and step.total_time > 0.0
    # mvp.py's change for this pair (worked by hand in tests/control/test_mvp.py)
    dcpa, tcpa, dist, zone = 5000.0 * math.sqrt(2), 275.0, math.hypot(60e3, 50e3), 1.05 * DELTA
    erratum = math.cos(math.asin(zone / dist) - math.asin(dcpa / dist))
    dv = (zone / erratum - dcpa) / (tcpa * dcpa) * 5000.0  # both components
    v1, v2 = (200.0 - dv, -dv), (dv, 200.0 + dv)
    assert plan.commands is not None
    np.testing.assert_allclose(
        plan.commands,
        [[math.atan2(*v1), math.hypot(*v1)], [math.atan2(*v2), math.hypot(*v2)]],
        rtol=1e-12,
    )
    # one period (1 s) to get there, within ±3 deg/s and ±0.5 m/s²
    turn = [math.atan2(*v1) - 90 * DEG, math.atan2(*v2)]
    accel = [max(-0.5, math.hypot(*v1) - 200.0), min(0.5, math.hypot(*v2) - 200.0)]
    np.testing.assert_allclose(plan.inputs[:, 0, 1], np.clip(turn, -3 * DEG, 3 * DEG))
    np.testing.assert_allclose(plan.inputs[:, 0, 0], accel)
    assert plan.states.shape == (2, 2, 4) and plan.period_ms == 1000
    conflict = [r for r in records[2:]]
    assert [getattr(r, "kind", None) for r in conflict] == [EventKind.CONFLICT]


def test_inputs_take_the_shorter_way_round_within_the_bounds() -> None:
    bounds = Bounds(Range(180.0, 220.0), Range(-0.2, 0.1), Range(-0.5 * DEG, 1.0 * DEG))
    s = np.array([[0.0, 0.0, 200.0, 170 * DEG]] + [[0.0, 0.0, 200.0, 0.0]] * 3)
    heading = np.array([-170 * DEG, 0.3 * DEG, 180 * DEG, -0.2 * DEG])
    speed = np.array([200.0, 200.05, 150.0, 219.0])
    u = track_inputs(s, heading, speed, 1.0, bounds)
    np.testing.assert_allclose(u[:, 1], [1.0 * DEG, 0.3 * DEG, -0.5 * DEG, -0.2 * DEG])
    np.testing.assert_allclose(u[:, 0], [0.0, 0.05, -0.2, 0.1])


def test_mvp_resolves_resumes_and_arrives_while_none_flies_straight_through(
    tmp_path: Path,
) -> None:
    scenario = compile_scenario(CROSSING)
    mvp = run(scenario, chosen(scenario, "mvp"), tmp_path / "mvp.mcap")
    none = run(scenario, chosen(scenario, "none"), tmp_path / "none.mcap")
    assert mvp.metrics.min_separation_m is not None and none.metrics.min_separation_m is not None
    assert mvp.metrics.min_separation_m > DELTA and not mvp.metrics.los_events
    assert none.metrics.min_separation_m == pytest.approx(5000.0 * math.sqrt(2), rel=1e-6)
    assert all(a.arrival_time_s is not None for a in mvp.metrics.aircraft)
    logged = read_log(tmp_path / "mvp.mcap")
    kinds = [(e.kind, e.data.get("aircraft")) for e in logged.events]
    assert kinds[0] == ("conflict", None)
    resumed = [e for e in logged.events if e.kind == "resume"]
    assert sorted(e.data["aircraft"] for e in resumed) == ["AC1", "AC2"]
    # resumed past the closest point: from then on each flies to its destination
    t = resumed[0].t_ms
    after = next(p for p in logged.plans if p.t_ms == t)
    assert after.commands is not None
    to = scenario.aircraft[0].destination
    x, y = after.states[0, 0, :2]
    assert after.commands[0, 0] == pytest.approx(math.atan2(to.x - x, to.y - y))
    assert after.commands[0, 1] == 200.0  # its initial speed again
    # none: the bearing to the destination at the initial speed, all the way
    flown = read_log(tmp_path / "none.mcap")
    assert {s.status for s in flown.solves} == {"direct"}
    assert not [e for e in flown.events if e.kind in ("conflict", "resume")]


def test_none_turns_to_its_destination_at_the_full_rate_and_arrives() -> None:
    scenario = compile_scenario(
        """
scenario "turn" { duration 20 min  step 1 s }
aircraft AC1 { position (0, 0) km  heading 0 deg  speed 200 m/s  destination (100, 0) km }
controller none { kind none  speed 200 m/s  turn ±0.5 deg/s }
"""
    )
    result = run(scenario, chosen(scenario, "none"))
    path = result.path
    # a right turn at 0.5 deg/s for the first 180 s, then straight on
    assert np.all(path.inputs[:179, 0, 1] == pytest.approx(0.5 * DEG))
    assert result.metrics.aircraft[0].arrival_time_s is not None
    # clockwise on the turn circle of radius v/β from its west end, until the tangent points
    # at the destination; then straight on, to 5 km short of it
    r = 200.0 / (0.5 * DEG)
    d = 100e3 - r  # from the circle's centre (r, 0) to the destination
    arc = r * (math.pi - math.acos(r / d))
    tangent = math.sqrt(d * d - r * r)
    assert result.metrics.aircraft[0].path_length_m == pytest.approx(
        arc + tangent - 5000.0, rel=2e-3
    )


def test_built_in_names_take_the_bounds_of_the_default_controller_s_flying_layer() -> None:
    scenario = compile_scenario(HEAD_ON.read_text())
    for name, kind in (("mvp", ReactiveKind.MVP), ("none", ReactiveKind.NONE)):
        spec = derive_controller(scenario, name)
        assert isinstance(spec, Reactive)
        assert (spec.kind, spec.derived_from, spec.period_ms) == (kind, "blc", 1000)
        assert (spec.lookahead_ms, spec.margin, spec.resolve) == (300_000, 1.05, Resolution.BOTH)
        detailed = scenario.layer("detailed")
        assert detailed is not None
        assert spec.bounds == Bounds(detailed.speed, detailed.accel, detailed.turn)


def test_compare_runs_the_built_in_names_without_a_definition(tmp_path: Path) -> None:
    """tests/fixtures/crossing.atc defines blc and blc-sep only: a 90° crossing in which the
    aircraft would collide."""
    result = CliRunner().invoke(
        app,
        ["compare", str(CROSSING_FILE), "--controllers", "none,mvp,blc", "--out", str(tmp_path)],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.output
    assert "none *" in result.stdout and "mvp *" in result.stdout
    assert "none, mvp: built in, within the bounds of the layer that flies blc" in result.stdout
    logged = read_log(tmp_path / "crossing.mvp.mcap")
    assert (logged.controller, logged.derived_from) == ("mvp", "blc")
    assert [(x.layer, x.role, x.period_ms, x.horizon) for x in logged.layers] == [
        ("mvp", "single", 1000, 1)
    ]
    metrics = {
        name: read_log(tmp_path / f"crossing.{name}.mcap").metrics for name in ("none", "mvp")
    }
    none, mvp = metrics["none"], metrics["mvp"]
    assert none is not None and mvp is not None
    assert none.min_separation_m == pytest.approx(0.0, abs=1.0) and len(none.los_events) == 1
    assert mvp.min_separation_m is not None and mvp.min_separation_m > DELTA
    assert not mvp.los_events


def test_a_run_is_deterministic_and_report_rebuilds_it_from_the_log(tmp_path: Path) -> None:
    scenario = compile_scenario(HEAD_ON.read_text())
    spec = chosen(scenario, "mvp")
    a = run(scenario, spec, tmp_path / "a.mcap")
    b = run(scenario, spec, tmp_path / "b.mcap")
    np.testing.assert_array_equal(a.path.states, b.path.states)
    np.testing.assert_array_equal(a.path.inputs, b.path.inputs)
    logged = read_log(tmp_path / "a.mcap")
    again = read_log(tmp_path / "b.mcap")
    assert [p.to_json() for p in logged.plans] == [p.to_json() for p in again.plans]
    assert logged.events == again.events
    # the compute is counted like an MPC layer's: a solve per step, CPU and wall time
    compute = a.metrics.compute
    (layer,) = compute.layers
    assert (layer.layer, layer.solves) == ("mvp", len(logged.solves))
    assert layer.cpu_total_s == pytest.approx(sum(s.total_cpu_s for s in logged.solves))
    assert 0.0 < layer.cpu_max_s < 0.05
    rebuilt = metrics_from_log(logged, scenario)
    assert rebuilt.to_json() == a.metrics.to_json()


def test_the_plant_is_sampled_at_every_step_of_the_controller(tmp_path: Path) -> None:
    """head_on.atc steps the plant every 5 s; MVP's 1 s steps are plant samples too, so that
    each step sees the state at its own instant."""
    scenario = compile_scenario(HEAD_ON.read_text().replace("duration    15 min", "duration 1 min"))
    result = run(scenario, chosen(scenario, "mvp"), tmp_path / "x.mcap")
    assert result.path.times_ms.tolist() == list(range(0, 60_001, 1000))
    seen = [p.states[:, 0] for p in read_log(tmp_path / "x.mcap").plans]
    for k, state in enumerate(seen):
        np.testing.assert_array_equal(state, result.path.states[k])
