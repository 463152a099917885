from __future__ import annotations

import dataclasses

from atcctl.check import check_source
from atcctl.diagnostics import Diagnostic, Severity
from atcctl.lint.separation import check_local_separation, check_separation_sampling
from atcctl.model.scenario import Aircraft, LayerDef
from tests.lint.conftest import Builder, layer_def, only


def test_head_on_global_layer_samples_too_rarely(build: Builder) -> None:
    # Eq. 31: δ = 9.26 km, v = 200 m/s → c ≤ 23.15 s; rough runs at 30 s.
    scenario = build.head_on()
    [found] = check_separation_sampling(scenario)
    assert (found.code, found.severity) == ("W230", Severity.WARNING)
    # Eq. 34 with r_s = 2 km: √((9.26 + 4)² + 6²) = 14.55 km.
    assert found.message == (
        "layer rough checks separation every 30 s, more than δ/(2·v_max) = 23.1 s at 200 m/s "
        "(eq. 31): aircraft can lose separation between samples; holding 9.26 km would need a "
        "14.55 km constraint (eq. 34 with r_s = 2.00 km)"
    )
    # blc only: blc-sep's local layer keeps separation itself, and the plant flies its plans
    assert found.notes == ("in controller blc",)
    assert found.hint == (
        "shorten the period of layer rough to at most 23.1 s, set separation 14.6 km in layer "
        "rough, enforce separation in a faster layer, or set closest_approach on"
    )
    assert found.span == layer_def(scenario, "rough").spans["period"]


def test_single_level_margin_has_no_setpoint_radius(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    # at the samples only (`separation samples`, the thesis's semantics)
    rough = dataclasses.replace(build.layer("rough", 30, 8), separation_samples=True)
    [found] = check_separation_sampling(build.scenario(ac, [], [build.single("sl", rough, 2)]))
    # √((9.26 + 0.39)² + 6²) = 11.37 km: eq. 34 with the arcs' bow, A·c²/4 = 1.745 m/s² · 30² / 4
    assert found.message.endswith(
        "holding 9.26 km would need a 11.37 km constraint (eq. 34 with the arcs' bow)"
    )


def test_separation_on_keeps_the_margin_a_single_level_layer_needs(build: Builder) -> None:
    """`separation on` on a layer that flies the aircraft keeps eq. 34's margin itself."""
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = build.layer("rough", 30, 8)  # separation on by default: single-level, 2 aircraft
    assert not list(
        check_separation_sampling(build.scenario(ac, [], [build.single("sl", rough, 2)]))
    )


def test_closest_approach_holds_separation_between_samples(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = dataclasses.replace(build.layer("rough", 30, 8), closest_approach=True)
    scenario = build.scenario(ac, [], [build.single("sl", rough, 2)])
    assert not list(check_separation_sampling(scenario))


def test_separation_sampled_fast_enough(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    fast = build.layer("fast", 23, 8)
    scenario = build.scenario(ac, [], [build.single("sl", fast, 2)])
    assert not list(check_separation_sampling(scenario))


def test_separation_sampling_needs_two_aircraft(build: Builder) -> None:
    rough = build.layer("rough", 30, 8, separation=True)
    scenario = build.scenario([build.aircraft()], [], [build.single("sl", rough)])
    assert not list(check_separation_sampling(scenario))


def test_layer_without_separation_is_not_judged(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = build.layer("rough", 30, 8, separation=False)
    scenario = build.scenario(ac, [], [build.single("sl", rough, 2)])
    assert not list(check_separation_sampling(scenario))


def test_head_on_local_layer_without_separation(build: Builder) -> None:
    # Scenario 7: eq. 32 δ_r = √(9.26² − 6²) = 7.05 km, eq. 33 δ_d = 7.05 − 4 = 3.05 km.
    scenario = build.head_on()
    [found] = check_local_separation(scenario)
    assert (found.code, found.severity) == ("W231", Severity.WARNING)
    assert found.message == (
        "controller blc: local layer detailed does not enforce separation, so aircraft may "
        "come within 3.05 km of each other (eq. 33: δ_d = δ_r − 2·r_s = 7.05 km − 2 × 2.00 km), "
        "below the 9.26 km minimum"
    )
    blc = scenario.bilevel_controllers()[0]
    assert found.span == blc.local_layer.span_of("separation")
    assert found.hint is not None and "`separation on` in layer detailed" in found.hint
    # blc-sep (scenario 8) has separation on its local layer: no warning for it.


def test_local_separation_lost_entirely(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = build.layer("rough", 30, 8)
    local = build.layer("local", 10, None)
    blc = build.bilevel("blc", rough, local, radius_km=5, n_aircraft=2)
    [found] = check_local_separation(build.scenario(ac, [], [blc]))
    assert "may come arbitrarily close (eq. 33: δ_d = δ_r − 2·r_s = 7.05 km − 2 × 5.00 km ≤ 0)" in (
        found.message
    )


def test_neither_level_enforces_separation(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = build.layer("rough", 30, 8, separation=False)
    local = build.layer("local", 10, None)
    blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
    [found] = check_local_separation(build.scenario(ac, [], [blc]))
    assert found.message == (
        "controller blc: neither global layer rough nor local layer local enforces separation: "
        "nothing keeps the aircraft 9.26 km apart"
    )


def test_local_separation_needs_two_aircraft(build: Builder) -> None:
    rough = build.layer("rough", 30, 8)
    local = build.layer("local", 10, None)
    blc = build.bilevel("blc", rough, local, radius_km=2)
    assert not list(check_local_separation(build.scenario([build.aircraft()], [], [blc])))


def test_defaulted_local_separation_points_at_the_controller(build: Builder) -> None:
    ac = [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]
    rough = build.layer("rough", 20, 8)
    local = build.layer("local", 10, None)  # separation defaults to off for a local layer
    blc = build.bilevel("blc", rough, local, radius_km=1, n_aircraft=2)
    [found] = check_local_separation(build.scenario(ac, [], [blc]))
    assert found.span == blc.spans["local"]
    # 20 s at 200 m/s: δ_r = √(9.26² − 4²) = 8.35 km, δ_d = 6.35 km.
    assert "within 6.35 km of each other" in found.message


def own_minimum(defn: LayerDef, metres: float) -> LayerDef:
    """``defn`` with ``separation METRES`` written in it."""
    return dataclasses.replace(defn, separation=True, separation_m=metres)


def two_head_on(build: Builder) -> list[Aircraft]:
    return [build.aircraft("AC1"), build.aircraft("AC2", (140, 0), -90)]


def test_a_layer_with_eq34s_margin_and_the_bow_holds_separation(build: Builder) -> None:
    # Single level at 30 s: eq. 34 with r_s = 0 is √(9.26² + 6²) = 11.034 km (the thesis's);
    # the arcs between samples bow in by A·c²/4 = 393 m at 0.5 deg/s, so it needs
    # √((9.26 + 0.393)² + 6²) = 11.365 km, what `separation on` keeps
    rough = own_minimum(build.layer("rough", 30, 8), 11_370.0)
    scenario = build.scenario(two_head_on(build), [], [build.single("sl", rough, 2)])
    assert not list(check_separation_sampling(scenario))
    thesis = own_minimum(build.layer("rough", 30, 8), 11_040.0)
    scenario = build.scenario(two_head_on(build), [], [build.single("sl", thesis, 2)])
    [found] = check_separation_sampling(scenario)
    assert found.message.endswith("holding 9.26 km needs 11.37 km (eq. 34 with the arcs' bow)")


def test_a_layer_below_eq34s_margin_is_judged_whatever_its_period(build: Builder) -> None:
    # 10 s is within eq. 31's 23 s, but an own minimum is held to eq. 34 with the arcs' bow:
    # 9.3 km is below √((9.26 + 0.0436)² + 2²) = 9.516 km, and between samples a pair may close
    # to √(9.3² − 2²) = 9.082 km on the chords, 43.6 m less on arcs that both turn.
    fast = own_minimum(build.layer("fast", 10, 8, separation=True), 9_300.0)
    scenario = build.scenario(two_head_on(build), [], [build.single("sl", fast, 2)])
    [found] = check_separation_sampling(scenario)
    assert found.message == (
        "layer fast keeps 9.30 km at its samples every 10 s, and between them a head-on pair at "
        "200 m/s may close to 9.04 km (eq. 32 less the arcs' bow, 44 m, when both turn); holding "
        "9.26 km needs 9.52 km (eq. 34 with the arcs' bow)"
    )
    assert found.hint is not None and found.hint.startswith("set separation 9.52 km in layer fast")
    assert found.span == fast.spans["separation"]


def test_global_margin_counts_the_setpoint_radius(build: Builder) -> None:
    # Global layer at 30 s with r_s = 2 km: eq. 34 √((9.26 + 4)² + 6²) = 14.55 km.
    local = build.layer("local", 10, None)
    for metres, warned in ((14_560.0, False), (11_040.0, True)):
        rough = own_minimum(build.layer("rough", 30, 8), metres)
        blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
        scenario = build.scenario(two_head_on(build), [], [blc])
        assert bool(list(check_separation_sampling(scenario))) is warned
        assert bool(list(check_local_separation(scenario))) is warned


def test_local_without_separation_suggests_eq34s_margin(build: Builder) -> None:
    rough = own_minimum(build.layer("rough", 30, 8), 11_040.0)
    local = build.layer("local", 10, None)
    blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
    [found] = check_local_separation(build.scenario(two_head_on(build), [], [blc]))
    # eq. 32 with δ_s = 11.04 km: √(11.04² − 6²) = 9.27 km; eq. 33: 9.27 − 4 = 5.27 km
    assert "within 5.27 km of each other" in found.message
    assert found.hint is not None and found.hint.startswith(
        "set separation 14.6 km in layer rough (eq. 34), or turn `separation on` in layer local"
    )
    assert found.notes[0].endswith("between its samples (eq. 32, δ_s = 11.0 km)")


def test_local_without_separation_under_a_closest_approach_global_layer(build: Builder) -> None:
    # With closest_approach on the global plan keeps δ_s between samples too: eq. 33 alone.
    local = build.layer("local", 10, None)
    rough = dataclasses.replace(build.layer("rough", 30, 8), closest_approach=True)
    blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
    [found] = check_local_separation(build.scenario(two_head_on(build), [], [blc]))
    assert "within 5.26 km of each other (eq. 33: δ_d = δ_r − 2·r_s = 9.26 km − 2 × 2.00 km)" in (
        found.message
    )
    assert found.hint is not None and found.hint.startswith("set separation 13.3 km in layer rough")
    assert "also between its samples (closest_approach on)" in found.notes[0]
    # δ + 2·r_s = 13.26 km is enough
    rough = own_minimum(rough, 13_260.0)
    blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
    assert not list(check_local_separation(build.scenario(two_head_on(build), [], [blc])))


def lint_text(text: str) -> list[Diagnostic]:
    report = check_source(text, "t.atc")
    assert report.scenario is not None
    return list(report.diagnostics)


HEAD_ON = (
    "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s  destination (140, 0) km }\n"
    "aircraft AC2 { position (140, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }\n"
)
ROUGH = "layer rough { period 20 s  horizon 12  speed 200 m/s  turn ±0.5 deg/s }\n"
BLC = "controller blc { global rough  local detailed  setpoints { count 2  radius 1 km } }\n"


def test_closest_approach_where_separation_is_off_does_nothing() -> None:
    defaulted = lint_text(
        HEAD_ON + ROUGH + "layer detailed extends rough { period 10 s  horizon 4"
        "  closest_approach on }\n" + BLC
    )
    [found] = only(defaulted, "W232")
    assert found.message == (
        "layer detailed has closest_approach on, which does nothing here: the layer has "
        "separation off (the default for a local layer)"
    )
    assert found.span is not None and (found.span.line, found.span.column) == (4, 56)
    written = lint_text(
        HEAD_ON
        + ROUGH.replace("}", "separation off  closest_approach on }")
        + "controller sl { layer rough }\n"
    )
    assert only(written, "W232")[0].message.endswith("the layer has separation off")
    alone = lint_text(
        HEAD_ON.splitlines(keepends=True)[0]
        + ROUGH.replace("}", "closest_approach on }")
        + "controller sl { layer rough }\n"
    )
    [lonely] = only(alone, "W232")
    assert lonely.message.endswith("there is only one aircraft")
    assert lonely.hint == "remove closest_approach"  # separation is on: nothing to turn on
    coupled = lint_text(
        HEAD_ON + ROUGH + "layer detailed extends rough { period 10 s  horizon 4"
        "  separation on  closest_approach on }\n" + BLC
    )
    assert not only(coupled, "W232")


def test_the_margin_hint_warns_of_a_local_layer_that_would_inherit_it() -> None:
    inherits = lint_text(
        HEAD_ON + ROUGH + "layer detailed extends rough { period 10 s  horizon 4 }\n" + BLC
    )
    [found] = only(inherits, "W231")
    assert found.hint is not None and found.hint.startswith(
        "set separation 12.0 km in layer rough (eq. 34; layer detailed extends it and would "
        "inherit the value: write separation in it too, or put the margin in a new layer that "
        "extends rough), or"
    )
    # the hint followed: the local layer stays decentralised and W231 is not given
    followed = lint_text(
        HEAD_ON
        + ROUGH.replace("}", "separation 12 km }")
        + "layer detailed extends rough { period 10 s  horizon 4  separation off }\n"
        + BLC
    )
    assert not only(followed, "W231") and not only(followed, "W230")
    own = lint_text(
        HEAD_ON + ROUGH + "layer detailed { period 10 s  horizon 4  speed 200 m/s"
        "  turn ±0.5 deg/s }\n" + BLC
    )
    [found] = only(own, "W231")
    assert found.hint is not None and "which would inherit it" not in found.hint


def test_a_minimum_below_delta_is_reported_even_with_closest_approach(build: Builder) -> None:
    fast = own_minimum(build.layer("fast", 10, 8, separation=True), 5_000.0)
    for layer in (fast, dataclasses.replace(fast, closest_approach=True)):
        scenario = build.scenario(two_head_on(build), [], [build.single("sl", layer, 2)])
        [found] = check_separation_sampling(scenario)
        assert found.message == (
            "layer fast keeps only 5.00 km, less than the 9.26 km separation minimum the runs "
            "are measured against"
        )
        assert found.hint is not None and found.hint.endswith(
            "in layer fast (eq. 34), or separation on"
        )


def test_delta_written_out_is_judged_like_separation_on(build: Builder) -> None:
    # `separation 5 nm` is the scenario's δ: eq. 31's period test, as for `separation on`
    for period_s, warned in ((10, False), (30, True)):
        layer = own_minimum(build.layer("l", period_s, 8, separation=True), 5 * 1852.0)
        scenario = build.scenario(two_head_on(build), [], [build.single("sl", layer, 2)])
        assert bool(list(check_separation_sampling(scenario))) is warned


def test_a_global_layer_over_a_separating_local_layer_is_not_judged(build: Builder) -> None:
    rough = build.layer("rough", 30, 8, separation=True)
    local = build.layer("local", 10, None, separation=True)
    blc = build.bilevel("blc", rough, local, radius_km=2, n_aircraft=2)
    assert not list(check_separation_sampling(build.scenario(two_head_on(build), [], [blc])))


def test_the_w230_hint_names_the_layers_that_would_inherit_the_margin() -> None:
    found = lint_text(
        HEAD_ON
        + ROUGH.replace("20 s", "30 s").replace(" }", "  separation samples }")
        + "layer fine extends rough { period 10 s }\n"
        + "layer own extends rough { period 10 s  separation on }\n"
        + "controller sl { layer rough }\ncontroller f { layer fine }\ncontroller o { layer own }\n"
    )
    [w230] = only(found, "W230")
    assert (
        w230.hint is not None
        and (
            "set separation 11.4 km in layer rough (layer fine extends it and would inherit the "
            "value: write separation in it too, or put the margin in a new layer that extends "
            "rough)"
        )
        in w230.hint
    )


def test_a_global_period_too_long_for_eq32_says_so(build: Builder) -> None:
    # 120 s at 200 m/s: v·c_r = 24 km > δ, so eq. 32 has no δ_r (scenario 6's global layer)
    rough = build.layer("rough", 120, 5)
    local = build.layer("local", 30, None)
    blc = build.bilevel("blc", rough, local, radius_km=3.5, n_aircraft=2)
    [found] = check_local_separation(build.scenario(two_head_on(build), [], [blc]))
    assert found.message.endswith("may come arbitrarily close (eq. 32 has no δ_r: see the note)")
    assert found.notes[0] == (
        "the global plan of layer rough may pass a head-on pair through each other between its "
        "samples: v_max·c_r = 24.0 km is not below δ_s = 9.26 km, so eq. 32 has no δ_r"
    )
    assert found.hint is not None and found.hint.startswith("set separation 29.0 km in layer rough")
