"""A bi-level run (thesis Algorithm 1): setpoint constraints at exactly the local steps that
eqs. 24–26 give, `target next`, `feedback on|off`, decentralized local solves."""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from atcctl.control import controllers, sqp
from atcctl.control.ocp import Ocp
from atcctl.control.sqp import SqpResult
from atcctl.model import dynamics
from atcctl.model.scenario import BiLevel, Role, Scenario
from atcctl.sim.run import RunResult, run
from tests.sim.conftest import compile_scenario

Array = NDArray[np.float64]
RADIUS_M = 2000.0


@dataclass(frozen=True)
class Solve:
    role: Role
    t_ms: int
    group: tuple[int, ...]
    ocp: Ocp
    result: SqpResult
    failed: bool


def bilevel_source(
    c_r: int,
    c_s: int,
    c_d: int,
    count: int,
    local_horizon: int,
    *,
    target: str = "final",
    feedback: str = "off",
    aircraft: int = 1,
    duration: str = "3 min",
) -> str:
    planes = [
        "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
        "  destination (300, 40) km }",
        "aircraft AC2 { position (0, 60) km  heading 90 deg  speed 200 m/s"
        "  destination (300, 20) km }",
    ][:aircraft]
    newline = "\n"
    return f"""
scenario "bilevel" {{ duration {duration}  step 5 s }}
{newline.join(planes)}
forbidden F {{ center (30, -30) km  radius 10 km }}
layer rough {{
    period {c_r} s;  horizon 4
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights {{ destination 1e-4 }}
}}
layer fine extends rough {{ period {c_d} s;  horizon {local_horizon} }}
controller blc {{
    global rough  local fine
    setpoints {{ count {count}  every {c_s} s  radius {RADIUS_M / 1000} km
                 target {target}  feedback {feedback} }}
}}
"""


def run_capturing(
    scenario: Scenario, monkeypatch: pytest.MonkeyPatch
) -> tuple[RunResult, list[Solve]]:
    """The run, and every layer solve's OCP and result, in order (LayerSolver.solve receives
    the solve's time, so it is spied on rather than the bare `solve` it calls)."""
    solves: list[Solve] = []
    original = controllers.LayerSolver.solve

    def spy(
        self: controllers.LayerSolver, t_ms: int, group: list[int], ocp: Ocp
    ) -> tuple[SqpResult, Array, bool]:
        out = original(self, t_ms, group, ocp)
        solves.append(Solve(self.layer.role, t_ms, tuple(group), ocp, out[0], out[2]))
        return out

    monkeypatch.setattr(controllers.LayerSolver, "solve", spy)
    spec = scenario.controller("blc")
    assert isinstance(spec, BiLevel)
    result = run(scenario, spec)
    assert not any(s.failed for s in solves)
    return result, solves


def global_setpoints(solve: Solve, c_s: int) -> tuple[NDArray[np.int64], Array]:
    """Eqs. 15-16, computed here independently: the global plan's inputs held over each global
    period, rolled out with the global model at the setpoint spacing c_s."""
    ocp = solve.ocp
    per_period = round(ocp.period_s * 1000) // c_s
    held = np.repeat(solve.result.inputs[0], per_period, axis=0)
    states = dynamics.rollout(ocp.x0[0], held, c_s / 1000.0, ocp.method)
    times = solve.t_ms + c_s * np.arange(1, held.shape[0] + 1, dtype=np.int64)
    return times, states[1:, :2]


CASES = [
    # c_r, c_s, c_d (s), count, N_d
    pytest.param(60, 30, 10, 2, 6, id="intermediate setpoints"),
    pytest.param(60, 60, 20, 1, 3, id="setpoints at the global period"),
    pytest.param(40, 20, 5, 3, 12, id="three setpoints, c_s/c_d = 4"),
]


@pytest.mark.parametrize(("c_r", "c_s", "c_d", "count", "n_d"), CASES)
def test_setpoint_constraints_sit_at_the_steps_of_eqs_24_to_26(
    monkeypatch: pytest.MonkeyPatch, c_r: int, c_s: int, c_d: int, count: int, n_d: int
) -> None:
    scenario = compile_scenario(bilevel_source(c_r, c_s, c_d, count, n_d))
    _, solves = run_capturing(scenario, monkeypatch)
    c_r_ms, c_s_ms, c_d_ms = c_r * 1000, c_s * 1000, c_d * 1000
    globals_ = {s.t_ms: s for s in solves if s.role is Role.GLOBAL}
    locals_ = [s for s in solves if s.role is Role.LOCAL]
    assert sorted(globals_) == list(range(0, 180_000, c_r_ms))
    assert [s.t_ms for s in locals_] == list(range(0, 180_000, c_d_ms))
    assert not any(s.result.elastic for s in solves)
    one_step_away = 0
    for local in locals_:
        t = local.t_ms
        ocp = local.ocp
        assert ocp.horizon == n_d and ocp.period_s == c_d
        # the setpoints in force come from the latest global solve, at or before t
        source = globals_[t - t % c_r_ms]
        times, positions = global_setpoints(source, c_s_ms)
        # the next `count` setpoints after t, on the c_s grid: k·c_d = (k_s + n_set)·c_s
        first = (t // c_s_ms + 1) * c_s_ms
        expected_times = [first + n * c_s_ms for n in range(count)]
        expected_steps = [(t_s - t) // c_d_ms for t_s in expected_times]
        assert all((t_s - t) % c_d_ms == 0 for t_s in expected_times)
        assert list(ocp.sp_step) == expected_steps, f"local solve at {t} ms"
        assert list(ocp.sp_aircraft) == [0] * count
        np.testing.assert_array_equal(ocp.sp_radius, RADIUS_M)
        rows = [int(np.flatnonzero(times == t_s)[0]) for t_s in expected_times]
        np.testing.assert_allclose(ocp.sp_center, positions[rows], rtol=0, atol=1e-6)
        # eq. 26: h counts local steps since the last setpoint, so the first is c_s/c_d − h away
        h = (t % c_s_ms) // c_d_ms
        assert expected_steps[0] == c_s // c_d - h
        one_step_away += expected_steps[0] == 1
        # and the local plan honours them (eq. 23)
        reached = local.result.states[0, ocp.sp_step, :2]
        assert (np.linalg.norm(reached - ocp.sp_center, axis=1) <= RADIUS_M + 1.0).all()
    assert one_step_away > 0  # some solve had its first setpoint one local step away


def test_the_local_steps_at_chosen_instants(monkeypatch: pytest.MonkeyPatch) -> None:
    """c_r = 60 s, c_s = 30 s, c_d = 10 s, count 2, N_d = 6, written out by hand."""
    scenario = compile_scenario(bilevel_source(60, 30, 10, 2, 6))
    _, solves = run_capturing(scenario, monkeypatch)
    steps = {s.t_ms: list(s.ocp.sp_step) for s in solves if s.role is Role.LOCAL}
    assert steps[0] == [3, 6]  # setpoints at 30 s and 60 s
    assert steps[10_000] == [2, 5]
    assert steps[20_000] == [1, 4]  # the first setpoint is one local step away
    assert steps[30_000] == [3, 6]  # 60 s and 90 s: h is reset (eq. 26)
    assert steps[50_000] == [1, 4]  # 60 s and 90 s, from the global plan of 0 s
    assert steps[60_000] == [3, 6]  # 90 s and 120 s, from the new global plan of 60 s


@pytest.mark.parametrize("target", ["final", "next"])
def test_target_next_pulls_toward_setpoint_count_plus_one(
    monkeypatch: pytest.MonkeyPatch, target: str
) -> None:
    c_s_ms, count = 30_000, 2
    scenario = compile_scenario(bilevel_source(60, 30, 10, count, 6, target=target))
    _, solves = run_capturing(scenario, monkeypatch)
    globals_ = {s.t_ms: s for s in solves if s.role is Role.GLOBAL}
    destination = np.array([300_000.0, 40_000.0])
    for local in (s for s in solves if s.role is Role.LOCAL):
        t = local.t_ms
        if target == "final":
            np.testing.assert_array_equal(local.ocp.targets, [destination])
            continue
        times, positions = global_setpoints(globals_[t - t % 60_000], c_s_ms)
        t_next = (t // c_s_ms + 1 + count) * c_s_ms  # setpoint count + 1 after t
        (row,) = np.flatnonzero(times == t_next)
        np.testing.assert_allclose(local.ocp.targets, positions[None, row], rtol=0, atol=1e-6)
        assert not np.allclose(local.ocp.targets, destination)


def test_feedback_off_starts_the_global_layer_from_its_own_prediction(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scenario = compile_scenario(bilevel_source(60, 30, 10, 2, 6, feedback="off", aircraft=2))
    result, solves = run_capturing(scenario, monkeypatch)
    globals_ = [s for s in solves if s.role is Role.GLOBAL]
    assert [g.t_ms for g in globals_] == [0, 60_000, 120_000]
    np.testing.assert_array_equal(globals_[0].ocp.x0, result.path.states[0])
    for previous, now in itertools.pairwise(globals_):
        predicted = previous.ocp.rollout(previous.result.inputs)[:, 1]
        np.testing.assert_array_equal(now.ocp.x0, predicted)
        k = int(np.flatnonzero(result.path.times_ms == now.t_ms)[0])
        measured = result.path.states[k]
        assert not np.array_equal(now.ocp.x0, measured)  # the plant did not fly the prediction


def test_feedback_on_starts_the_global_layer_from_the_measured_state(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scenario = compile_scenario(bilevel_source(60, 30, 10, 2, 6, feedback="on", aircraft=2))
    result, solves = run_capturing(scenario, monkeypatch)
    globals_ = [s for s in solves if s.role is Role.GLOBAL]
    assert [g.t_ms for g in globals_] == [0, 60_000, 120_000]
    for previous, now in zip([None, *globals_], globals_, strict=False):
        k = int(np.flatnonzero(result.path.times_ms == now.t_ms)[0])
        np.testing.assert_array_equal(now.ocp.x0, result.path.states[k])
        if previous is not None:
            predicted = previous.ocp.rollout(previous.result.inputs)[:, 1]
            assert not np.array_equal(now.ocp.x0, predicted)


def test_local_solves_are_decentralized(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each aircraft's local layer knows only its own state, the areas and its setpoints; the
    global layer plans both together, with separation."""
    scenario = compile_scenario(bilevel_source(60, 30, 10, 2, 6, aircraft=2))
    result, solves = run_capturing(scenario, monkeypatch)
    for s in solves:
        k = int(np.flatnonzero(result.path.times_ms == s.t_ms)[0])
        if s.role is Role.GLOBAL:
            assert s.group == (0, 1) and s.ocp.n_aircraft == 2
            assert s.ocp.separation_m == scenario.settings.separation_m
            continue
        assert len(s.group) == 1 and s.ocp.n_aircraft == 1
        assert s.ocp.separation_m is None
        np.testing.assert_array_equal(s.ocp.x0, result.path.states[k, list(s.group)])
        assert set(s.ocp.sp_aircraft) == {0}
        assert s.ocp.centers.shape == (1, 2)
    local_times = [s.t_ms for s in solves if s.role is Role.LOCAL]
    assert local_times == sorted(t for t in range(0, 180_000, 10_000) for _ in range(2))


def test_a_layers_own_separation_minimum_reaches_its_solves(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """`separation 20 km` in the global layer (eq. 34's margin): its OCPs keep 20 km, while the
    scenario's δ, which the metrics measure, stays 5 nm."""
    source = bilevel_source(60, 30, 10, 2, 6, aircraft=2)
    source = source.replace(
        "weights { destination 1e-4 }", "weights { destination 1e-4 }\n    separation 20 km"
    )
    source = source.replace("horizon 6 }", "horizon 6;  separation off }")
    scenario = compile_scenario(source)
    assert scenario.settings.separation_m == pytest.approx(9260.0)
    _, solves = run_capturing(scenario, monkeypatch)
    globals_ = [s for s in solves if s.role is Role.GLOBAL]
    assert len(globals_) == 3 and all(s.ocp.separation_m == 20_000.0 for s in globals_)
    assert all(s.ocp.separation_m is None for s in solves if s.role is Role.LOCAL)


CROSSING = """
scenario "crossing" { duration 4 min  step 5 s }
aircraft AC1 { position (-40, 0) km  heading 90 deg  speed 200 m/s  destination (60, 0) km }
aircraft AC2 { position (0, -40) km  heading 0 deg  speed 200 m/s  destination (0, 60) km }
layer rough {
    period 30 s;  horizon 8;  model exact
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
    separation on
}
layer fine extends rough { period 10 s;  horizon 6 }
controller blc {
    global rough  local fine
    setpoints { count 2  every 30 s  radius 2 km }
}
"""


def test_separation_on_both_levels_keeps_the_local_minimum_between_global_samples(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A right-angle crossing: each global solve keeps, per pair and sample, the minimum the
    chords of its plan's relative motion need to hold the local layer's D_d between the
    samples (LayerSolver._solve_between), less than the head-on bound √(D_d² + (v·c_r)²) that
    BiLevel.global_minimum_m is, and its plans keep D_d between their samples."""
    scenario = compile_scenario(CROSSING)
    spec = scenario.controller("blc")
    assert isinstance(spec, BiLevel)
    delta = scenario.settings.separation_m
    between, upper = spec.between_samples_m(delta), spec.global_minimum_m(delta)
    assert between is not None and between < upper
    posed: list[tuple[Ocp, SqpResult]] = []

    def spy(ocp: Ocp, *args: Any) -> SqpResult:
        result = sqp.solve(ocp, *args)
        if ocp.period_s == 30.0:
            posed.append((ocp, result))
        return result

    monkeypatch.setattr(controllers, "solve", spy)
    closest = run(scenario, spec).metrics.min_separation_m
    assert closest is not None and closest >= delta - 1e-3
    assert posed
    for ocp, solved in posed:
        minima = ocp.pair_minimum_m
        assert ocp.separation_m == upper and minima is not None
        assert np.all(minima >= between - 1e-6) and np.all(minima <= upper)
        own = dataclasses.replace(ocp, pair_minimum_m=None, separation_m=between)
        arcs = dataclasses.replace(own, closest_approach=True).pair_distances(solved.states)
        assert arcs.min() >= between - 100.0
    assert min(float(ocp.pair_minimum_m.min()) for ocp, _ in posed) < upper - 500.0  # type: ignore[union-attr]
