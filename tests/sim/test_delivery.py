"""Compute in the loop: plans that take effect after their layer's delay, plans that arrive too
late, and `delay off` as the thesis has it (docs/control.md, "Compute delay")."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from atcctl.control.controllers import SolveRecord
from atcctl.io.mcap_log import LoggedRun, read_log
from atcctl.model import dynamics
from atcctl.model.records import Plan
from atcctl.model.scenario import BiLevel, Delay, DelayMode, Layer, Role, Scenario, SingleLevel
from atcctl.sim import delivery
from atcctl.sim.delivery import Splits, delay_ms
from atcctl.sim.run import RunResult, run
from tests.sim.conftest import compile_scenario, single_level_source
from tests.sim.test_bilevel import bilevel_source, global_setpoints, run_capturing

Array = NDArray[np.float64]
PERIOD_MS = 10_000  # single_level_source's layer
TURNING = (  # a plan that turns left at once: each plan's inputs differ from the last's
    "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (40, 60) km }"
)


def single_level(delay: str | None, step: str = "1 s", duration: str = "1 min") -> Scenario:
    source = single_level_source(TURNING, duration=duration, step=step)
    if delay is not None:
        source = source.replace("separation off", f"separation off\n    delay {delay}")
    return compile_scenario(source)


def flown(scenario: Scenario, tmp_path: Path) -> tuple[RunResult, LoggedRun]:
    spec = scenario.controllers[0]
    log = tmp_path / "run.mcap"
    result = run(scenario, spec, log)
    return result, read_log(log)


def inputs_at(result: RunResult, t_ms: int) -> Array:
    """The inputs held from the plant sample at ``t_ms`` on."""
    (k,) = np.flatnonzero(result.path.times_ms == t_ms)
    return np.asarray(result.path.inputs[k, 0])


def plan_inputs(plans: list[Plan], t_ms: int) -> Array:
    (plan,) = [p for p in plans if p.t_ms == t_ms]
    return np.asarray(plan.inputs[0])


def assert_the_path_is_its_arcs(result: RunResult) -> None:
    """Each sample is the exact arc of the inputs held since the one before: no input changed
    between two samples."""
    times, states, inputs = result.path.times_ms, result.path.states[:, 0], result.path.inputs[:, 0]
    for k in range(len(times) - 1):
        dt = (times[k + 1] - times[k]) / 1000.0
        expected = dynamics.step(states[k][None], inputs[k][None], dt)[0]
        np.testing.assert_allclose(states[k + 1], expected, rtol=1e-12, atol=1e-6)


def test_a_fixed_delay_switches_the_held_input_at_exactly_t_plus_delay(tmp_path: Path) -> None:
    result, logged = flown(single_level("2 s"), tmp_path)
    plans = logged.plans
    assert [p.t_ms for p in plans] == list(range(0, 60_000, PERIOD_MS))
    assert all(p.effective_ms == p.t_ms + 2000 and p.delay_ms == 2000 for p in plans)
    np.testing.assert_array_equal(result.path.times_ms, np.arange(0, 60_001, 1000))
    # before the first plan arrives the aircraft flies what it had: nothing (straight)
    for t in (0, 1000):
        np.testing.assert_array_equal(inputs_at(result, t), [0.0, 0.0])
    for t in range(0, 60_000, PERIOD_MS):
        u = plan_inputs(plans, t)
        # the plan computed at t is flown from t + 2 s: its first input, to the end of its period
        for at in range(t + 2000, t + PERIOD_MS, 1000):
            np.testing.assert_array_equal(inputs_at(result, at), u[0])
        # the period after, until the next plan arrives, it flies this plan's second input
        if t + PERIOD_MS < 60_000:
            for at in (t + PERIOD_MS, t + PERIOD_MS + 1000):
                np.testing.assert_array_equal(inputs_at(result, at), u[1])
    assert not np.array_equal(plan_inputs(plans, 0)[1], plan_inputs(plans, 10_000)[0])
    assert_the_path_is_its_arcs(result)
    assert not [e for e in logged.events if e.kind == "late_plan"]


def test_a_delay_between_plant_steps_is_a_sample_of_its_own(tmp_path: Path) -> None:
    result, logged = flown(single_level("2 s", step="5 s"), tmp_path)
    times = result.path.times_ms.tolist()
    # the 5 s steps, and each plan's arrival at t + 2 s
    expected = sorted({*range(0, 60_001, 5000), *range(2000, 60_000, PERIOD_MS)})
    assert times == expected
    for t in range(0, 60_000, PERIOD_MS):
        u = plan_inputs(logged.plans, t)
        np.testing.assert_array_equal(inputs_at(result, t + 2000), u[0])
        np.testing.assert_array_equal(inputs_at(result, t + 5000), u[0])
        if t > 0:  # from t to t + 2 s: the second input of the plan of t − 10 s
            np.testing.assert_array_equal(
                inputs_at(result, t), plan_inputs(logged.plans, t - PERIOD_MS)[1]
            )
    assert_the_path_is_its_arcs(result)
    # the log holds the extra samples, and the metrics rebuilt from it are the run's
    np.testing.assert_array_equal(logged.plant_times_ms, result.path.times_ms)
    assert logged.metrics == result.metrics


def test_a_plan_later_than_the_next_solve_is_discarded_and_the_old_plan_flown(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """2 s for every solve but the one at 20 s, which takes 15 s: it would arrive at 35 s,
    after the solve of 30 s has started."""

    def measured(layer: Layer, solve: SolveRecord) -> int:
        assert layer.delay.mode is DelayMode.MEASURED
        return 15_000 if solve.t_ms == 20_000 else 2000

    monkeypatch.setattr(delivery, "delay_ms", measured)
    result, logged = flown(single_level("measured"), tmp_path)
    effective = {p.t_ms: p.effective_ms for p in logged.plans}
    assert effective == {t: None if t == 20_000 else t + 2000 for t in range(0, 60_000, PERIOD_MS)}
    (late,) = [e for e in logged.events if e.kind == "late_plan"]
    assert late.t_ms == 30_000  # discarded as the next solve starts
    assert dict(late.data) == {
        "layer": "straight",
        "aircraft": ["AC1"],
        "computed_ms": 20_000,
        "would_arrive_ms": 35_000,
    }
    # the plan of 10 s flies on: its first input to 20 s, its second to 30 s, its third until
    # the plan of 30 s arrives at 32 s
    u = plan_inputs(logged.plans, 10_000)
    for at, k in ((12_000, 0), (19_000, 0), (20_000, 1), (29_000, 1), (30_000, 2), (31_000, 2)):
        np.testing.assert_array_equal(inputs_at(result, at), u[k])
    np.testing.assert_array_equal(inputs_at(result, 32_000), plan_inputs(logged.plans, 30_000)[0])
    assert not np.array_equal(plan_inputs(logged.plans, 20_000)[0], u[1])
    assert_the_path_is_its_arcs(result)


def test_a_fixed_delay_longer_than_the_period_discards_every_plan(tmp_path: Path) -> None:
    result, logged = flown(single_level("12 s"), tmp_path)
    assert [p.effective_ms for p in logged.plans] == [None] * 6
    late = [e for e in logged.events if e.kind == "late_plan"]
    assert [(e.t_ms, e.data["computed_ms"], e.data["would_arrive_ms"]) for e in late] == [
        (t + PERIOD_MS, t, t + 12_000) for t in range(0, 50_000, PERIOD_MS)
    ]  # the plan of 50 s would be discarded at 60 s, the end, where no solve runs
    # the aircraft keeps what it had: straight flight
    np.testing.assert_array_equal(result.path.inputs[:, 0], 0.0)


def test_delay_off_is_the_thesis_hold_and_the_same_as_no_setting(tmp_path: Path) -> None:
    plain, logged = flown(single_level(None), tmp_path)
    explicit = single_level("off")
    off = run(explicit, explicit.controllers[0])
    np.testing.assert_array_equal(plain.path.times_ms, off.path.times_ms)
    assert np.array_equal(plain.path.states, off.path.states)
    assert np.array_equal(plain.path.inputs, off.path.inputs)
    # each plan's first input is held from its own instant for one period, no sample between
    np.testing.assert_array_equal(plain.path.times_ms, np.arange(0, 60_001, 1000))
    assert all(p.effective_ms == p.t_ms for p in logged.plans)
    for t in range(0, 60_000, 1000):
        u = plan_inputs(logged.plans, t - t % PERIOD_MS)
        np.testing.assert_array_equal(inputs_at(plain, t), u[0])


def test_the_delay_of_a_solve() -> None:
    scenario = single_level("off")
    spec = scenario.controllers[0]
    assert isinstance(spec, SingleLevel)
    layer = spec.layer

    class Result:
        total_cpu_time = 0.0123

    solve = SolveRecord(0, layer.name, layer.role, (0,), Result(), False)  # type: ignore[arg-type]
    assert delay_ms(layer, solve) == 0
    assert delay_ms(replace(layer, delay=Delay(DelayMode.FIXED, 2000)), solve) == 2000
    assert delay_ms(replace(layer, delay=Delay(DelayMode.MEASURED)), solve) == 13  # rounded up


def test_splits_cut_the_plant_step_they_fall_in() -> None:
    splits = Splits(5000)
    assert not splits.add(10_000)  # a step: sampled anyway
    assert splits.add(2000) and splits.add(3000) and not splits.add(2000)
    assert splits.next_sample(0) == 2000
    assert splits.next_sample(2000) == 3000
    assert splits.next_sample(3000) == 5000
    assert not splits.add(4000)  # behind the plant, which is at 5 s
    assert splits.next_sample(5000) == 10_000


def test_a_delayed_global_plan_s_setpoints_come_into_force_at_t_plus_delay(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """c_r = 60 s, c_s = 30 s, c_d = 10 s, the global layer 15 s late: each local solve uses
    the setpoints of the latest global plan that has arrived, none before the first has."""
    c_s, c_d = 30_000, 10_000
    source = bilevel_source(60, 30, 10, 2, 6).replace(
        "}\nlayer fine extends rough { ",
        "    delay 15 s\n}\nlayer fine extends rough { delay off  ",
    )
    scenario = compile_scenario(source)
    spec = scenario.controller("blc")
    assert isinstance(spec, BiLevel) and spec.global_layer.delay == Delay(DelayMode.FIXED, 15_000)
    assert spec.local_layer.delay.off
    _, solves = run_capturing(scenario, monkeypatch)
    globals_ = {s.t_ms: s for s in solves if s.role is Role.GLOBAL}
    assert sorted(globals_) == [0, 60_000, 120_000]
    for local in (s for s in solves if s.role is Role.LOCAL):
        t = local.t_ms
        arrived = [g for g in globals_ if g + 15_000 <= t]
        if not arrived:  # 0 s and 10 s: no setpoints yet
            assert t < 15_000 and local.ocp.sp_step.size == 0
            continue
        times, positions = global_setpoints(globals_[max(arrived)], c_s)
        first = (t // c_s + 1) * c_s
        expected = [first, first + c_s]
        assert list(local.ocp.sp_step) == [(x - t) // c_d for x in expected], t
        rows = [int(np.flatnonzero(times == x)[0]) for x in expected]
        np.testing.assert_allclose(local.ocp.sp_center, positions[rows], rtol=0, atol=1e-6)
    # at 60 s and 70 s the plan of 0 s is still in force: the plan of 60 s arrives at 75 s
    at_70 = next(s for s in solves if s.role is Role.LOCAL and s.t_ms == 70_000)
    times, positions = global_setpoints(globals_[0], c_s)
    np.testing.assert_allclose(at_70.ocp.sp_center[0], positions[times == 90_000][0], atol=1e-6)
