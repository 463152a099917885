from __future__ import annotations

import math

import pytest

from atcctl.diagnostics import Severity
from atcctl.lint.common import intrusion_bound, period_for_intrusion, worst_intrusion
from atcctl.lint.detail import check_coarse_layer, check_setpoints_inside
from tests.lint.conftest import Builder, layer_def


def test_eq28_figures_of_the_thesis() -> None:
    # CONTROL.md: R = 50 km, v = 250 m/s: c = 240 s → 10 km; c = 60 s → 0.56 km.
    assert intrusion_bound(50_000, 250, 240) == pytest.approx(10_000, rel=1e-12)
    assert intrusion_bound(50_000, 250, 60) == pytest.approx(565.7, abs=0.1)
    # The circle fits between two samples: at most its radius.
    assert intrusion_bound(50_000, 250, 400) == 50_000
    assert intrusion_bound(50_000, 0, 240) == 0


def test_eq28_small_chords_keep_precision() -> None:
    x = intrusion_bound(50_000, 1, 1e-3)  # b = 0.5 mm: x = b²/2R to first order
    assert x == pytest.approx(0.0005**2 / 100_000, rel=1e-9)


def test_worst_intrusion_is_not_always_the_smallest_area(build: Builder) -> None:
    # Half-chord 30 km: a 20 km area fits wholly (x = 20 km), a 30 km one too (x = 30 km), a
    # 50 km one is cut 10 km deep.
    areas = [build.area(n, (0, 0), r) for n, r in (("a", 20), ("b", 30), ("c", 50))]
    worst = worst_intrusion(areas, 250, 240)
    assert worst is not None
    assert worst[0] == pytest.approx(30_000)
    assert worst[1].name == "b"
    assert worst_intrusion([], 250, 240) is None


def test_period_for_intrusion_inverts_eq28(build: Builder) -> None:
    areas = [build.area("F", (0, 0), 50)]
    c = period_for_intrusion(areas, 250, 10_000)
    assert c == pytest.approx(240)
    assert period_for_intrusion([build.area("small", (0, 0), 0.5)], 250, 1000) == math.inf


def test_scenario1_sl_rc_is_coarse_and_the_rest_is_not(build: Builder) -> None:
    scenario = build.scenario1()
    [found] = check_coarse_layer(scenario)
    assert (found.code, found.severity) == ("W221", Severity.WARNING)
    assert found.message == (
        "layer rough (240 s at up to 250 m/s) can cut 10.0 km into forbidden area row1_a "
        "(radius 50.0 km) between its samples (eq. 28)"
    )
    # Only SL-RC flies with rough: as blc's global layer it is judged by W220 instead.
    assert found.notes == ("in controller sl-rc",)
    assert found.hint == (
        "shorten the period of layer rough to at most 79.5 s to keep within 1.00 km"
    )
    assert found.span == layer_def(scenario, "rough").spans["period"]


def test_scenario1_blc_setpoints_exactly_at_the_bound(build: Builder) -> None:
    # x = 10 km = r_s exactly: the thesis's own choice, must not warn.
    assert not list(check_setpoints_inside(build.scenario1()))


def test_setpoint_radius_below_the_global_intrusion(build: Builder) -> None:
    rough = build.layer("rough", 240, 4, speed_mps=250)
    detailed = build.layer("detailed", 60, 4, speed_mps=250)
    blc = build.bilevel("blc", rough, detailed, radius_km=9.9, every_s=120)
    scenario = build.scenario([build.aircraft()], [build.area("F1", (400, 25), 50)], [blc])
    [found] = check_setpoints_inside(scenario)
    assert (found.code, found.severity) == ("W220", Severity.WARNING)
    assert found.message == (
        "controller blc: global layer rough (240 s at up to 250 m/s) can cut 10.0 km into "
        "forbidden area F1 (radius 50.0 km, eq. 28), more than the setpoint radius 9.90 km: "
        "a setpoint circle can fall wholly inside it"
    )
    assert found.span == blc.setpoints.spans["radius"]
    assert found.hint == (
        "raise the setpoint radius to at least 10.0 km, or shorten the period of layer rough "
        "to at most 238.9 s"
    )
    assert not list(check_coarse_layer(scenario))  # its local layer is fine


def test_no_forbidden_areas_no_detail_warnings(build: Builder) -> None:
    rough = build.layer("rough", 600, 4, speed_mps=250)
    detailed = build.layer("detailed", 300, 4, speed_mps=250)
    blc = build.bilevel("blc", rough, detailed, radius_km=1)
    scenario = build.scenario([build.aircraft()], [], [blc, build.single("sl", rough)])
    assert not list(check_setpoints_inside(scenario))
    assert not list(check_coarse_layer(scenario))


def test_coarse_local_layer(build: Builder) -> None:
    rough = build.layer("rough", 240, 4, speed_mps=250)
    coarse = build.layer("coarse", 120, 4, speed_mps=250)
    blc = build.bilevel("blc", rough, coarse, radius_km=10)
    [found] = check_coarse_layer(
        build.scenario([build.aircraft()], [build.area("F", (0, 500), 50)], [blc])
    )
    assert found.message.startswith("layer coarse (120 s at up to 250 m/s) can cut 2.30 km")


def test_just_below_the_large_intrusion(build: Builder) -> None:
    # 75 s at 250 m/s, R 50 km: x ≈ 0.88 km.
    layer = build.layer("l", 75, 4, speed_mps=250)
    scenario = build.scenario(
        [build.aircraft()], [build.area("F", (0, 500), 50)], [build.single("sl", layer)]
    )
    assert not list(check_coarse_layer(scenario))


def test_values_that_differ_never_print_the_same(build: Builder) -> None:
    # eq. 28 at 300 s and 200 m/s into 75 km is 6.2614 km: just above a 6.26 km radius
    rough = build.layer("rough", 300, 6, speed_mps=200)
    detailed = build.layer("detailed", 30, 20, speed_mps=200)
    blc = build.bilevel("blc", rough, detailed, radius_km=6.26, every_s=300)
    scenario = build.scenario([build.aircraft()], [build.area("F1", (400, 25), 75)], [blc])
    [found] = check_setpoints_inside(scenario)
    assert "can cut 6.261 km" in found.message and "setpoint radius 6.260 km" in found.message
    assert found.hint is not None and "at least 6.27 km" in found.hint
