"""The problem-size estimate (atcctl/model/size.py) against the QP atcctl/control/ocp builds: the
first solve of every layer of every controller, examples and generated cases, counted exactly."""

from __future__ import annotations

from pathlib import Path

import pytest
import scipy.sparse as sp

from atcctl.check import check_file, check_source
from atcctl.control import controllers as ctl
from atcctl.control.ocp import Ocp, QpBuilder
from atcctl.control.sqp import initial_guess
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import BiLevel, Controller, Layer, Role, Scenario
from atcctl.model.size import _setpoint_rows, problem_size, pruned_minimum_m, steps_in_reach
from atcctl.sim.plant import Plant
from tests.conftest import EXAMPLES
from tests.lint.test_size import converging


def first_solves(
    scenario: Scenario, spec: Controller, monkeypatch: pytest.MonkeyPatch
) -> list[tuple[Layer, tuple[int, ...], Ocp]]:
    """Every problem the controller solves at t = 0, as the run builds it."""
    seen: list[tuple[Layer, tuple[int, ...], Ocp]] = []
    solve = ctl.LayerSolver.solve

    def spy(self: ctl.LayerSolver, t_ms: int, group: list[int], ocp: Ocp) -> object:
        seen.append((self.layer, tuple(group), ocp))
        return solve(self, t_ms, group, ocp)

    with monkeypatch.context() as m:
        m.setattr(ctl.LayerSolver, "solve", spy)
        plant = Plant(scenario)
        controller = ctl.build_controller(spec, scenario)
        for event in controller.events():
            for record in event.callback(0, plant):
                # the global plan's setpoints constrain the local solves that follow it
                if isinstance(record, ctl.PlanRecord) and record.role is Role.GLOBAL:
                    assert isinstance(controller, ctl.BiLevelController)
                    controller.adopt(record)
    return seen


def compare(scenario: Scenario, monkeypatch: pytest.MonkeyPatch) -> int:
    specs = list(scenario.controllers)
    for name in ("sl-ac", "sl-rc", "sl-dc"):
        if scenario.controller(name) is None and len(scenario.bilevel_controllers()) == 1:
            derived = derive_controller(scenario, name)
            if derived is not None:
                specs.append(derived)
    checked = 0
    for spec in specs:
        for layer, group, ocp in first_solves(scenario, spec, monkeypatch):
            local = isinstance(spec, BiLevel) and layer.role is Role.LOCAL
            setpoints = _setpoint_rows(spec, len(group)) if isinstance(spec, BiLevel) else 0
            est = problem_size(
                scenario,
                layer,
                [scenario.aircraft[i] for i in group],
                setpoints if local else 0,
                pruned_minimum_m(scenario, spec, layer),
            )
            builder = QpBuilder(ocp)
            u = initial_guess(ocp)
            x = ocp.rollout(u)
            qp = builder.build(u, x, ocp.adjoint_costates(u, x), None)
            real = {
                "variables": qp.q.size,
                "equality_rows": qp.A.shape[0],
                "inequality_rows": qp.G.shape[0],
                "circle_rows": builder.rows.c_ac.size,
                "pair_rows": builder.rows.s_i.size + builder.cpa.size,
                "nnz_p": qp.P.nnz,
                "nnz_a": qp.A.nnz,
                "nnz_g": qp.G.nnz,
            }
            assert {k: getattr(est, k) for k in real} == real, (spec.name, layer.name, group)
            kkt = (
                sp.triu(qp.P).nnz + qp.A.nnz + qp.G.nnz + qp.q.size + qp.A.shape[0] + qp.G.shape[0]
            )
            assert est.kkt_nonzeros == kkt
            checked += 1
    return checked


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.atc")), ids=lambda p: p.stem)
def test_the_examples_count_exactly(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = check_file(path).scenario
    assert scenario is not None
    assert compare(scenario, monkeypatch) > 0


# some pairs start within δ (closest_approach's first interval), some circles out of reach, L1
# weights on both inputs (on u and on Δu), a fixed acceleration (no speed rows)
GENERATED = """
scenario "counts" { step 1 s  separation 5 nm }
aircraft A { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (300, 0) km }
aircraft B { position (6, 0) km  heading 90 deg  speed 190 m/s  destination (300, 10) km }
aircraft C { position (60, 40) km  heading 180 deg  speed 200 m/s  destination (60, -200) km }
aircraft D { position (-250, 0) km  heading 0 deg  speed 180 m/s  destination (-250, 100) km }
forbidden near { center (40, 15) km  radius 10 km }
forbidden far { center (900, 900) km  radius 10 km }
layer big {
    period 20 s  horizon 12  speed 180..210 m/s  accel ±0.3 m/s2  turn ±1 deg/s
    weights { destination 1e-4  accel 0.1  turn_change 2  accel_change 1 }
    separation on  closest_approach on
}
layer fixed extends big { accel 0 m/s2  closest_approach off  weights { turn 1 } }
layer one extends big { horizon 1  separation off  closest_approach off }
controller sl-big { layer big }
controller sl-fixed { layer fixed }
controller sl-one { layer one }
"""


def test_generated_cases_count_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = check_source(GENERATED, "counts.atc").scenario
    assert scenario is not None
    assert compare(scenario, monkeypatch) == 1 + 1 + 4
    converging_ten = check_source(converging(10, 15, True), "c.atc").scenario
    assert converging_ten is not None
    assert compare(converging_ten, monkeypatch) == 1


def test_steps_in_reach_is_prunes_test() -> None:
    for gap, speed, period, horizon in [
        (100.0, 10.0, 1.0, 20),
        (0.3, 0.1, 1.0, 5),
        (7e4, 400.0, 30.0, 8),
    ]:
        by_loop = sum(1 for k in range(1, horizon + 1) if gap <= speed * (period * k))
        assert steps_in_reach(gap, speed, period, horizon) == by_loop
