"""benchmarks/rti.py: every layer of every example controller goes to RTI and nothing else
changes; the controllers enumerated; the verdict's path and LoS criterion."""

from __future__ import annotations

import math
from dataclasses import replace

from rti import EXAMPLES, Comparison, Figures, controller_names, relative_difference, with_rti

from atcctl.check import check_file
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import SqpMode


def test_every_layer_goes_to_rti_and_nothing_else() -> None:
    scenario = check_file(EXAMPLES / "head_on.atc").scenario
    assert scenario is not None
    names = controller_names(scenario)
    assert names[:3] == ["blc", "blc-sep", "sl-ac"] and len(names) == len(set(names))
    for name in names:
        spec = derive_controller(scenario, name)
        assert spec is not None
        rti = with_rti(spec)
        assert all(layer.sqp.mode is SqpMode.FULL for layer in spec.layers)
        assert all(layer.sqp.mode is SqpMode.RTI for layer in rti.layers)
        for before, after in zip(spec.layers, rti.layers, strict=True):
            assert replace(after, sqp=before.sqp) == before


def figures(paths_m: tuple[float, ...], los: int, cpu_s: float) -> Figures:
    return Figures(("full",), paths_m, los, 0, 2, 2, 10, 10, cpu_s, 1.0, False)


def test_within_one_percent_and_no_new_los_passes() -> None:
    full = figures((100_000.0, 200_000.0), 1, 2.0)
    ok = Comparison("x", "blc", full, figures((100_500.0, 199_000.0), 1, 1.0))
    assert math.isclose(ok.path_difference, 0.005) and ok.cpu_ratio == 0.5 and ok.passes
    assert not Comparison("x", "blc", full, figures((101_500.0, 200_000.0), 1, 1.0)).passes
    new_los = Comparison("x", "blc", full, figures((100_000.0, 200_000.0), 2, 1.0))
    assert new_los.new_los == 1 and not new_los.passes
    assert Comparison("x", "blc", full, figures((100_000.0, 200_000.0), 0, 1.0)).passes
    assert not Comparison("x", "blc", None, None, "boom").passes
    assert relative_difference(0.0, 0.0) == 0.0 and relative_difference(0.0, 1.0) == math.inf
