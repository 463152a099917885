from __future__ import annotations

from dataclasses import replace

from atcctl.diagnostics import Severity
from atcctl.lint.delay import check_longer_than_period, check_measured
from atcctl.model.scenario import Delay, DelayMode, LayerDef, Scenario
from tests.lint.conftest import Builder


def with_delay(build: Builder, delay: Delay, period_s: float = 10.0) -> tuple[Scenario, LayerDef]:
    plain = build.layer("fast", period_s, 6)
    layer = replace(plain, delay=delay, spans={**plain.spans, "delay": build.span()})
    scenario = build.scenario([build.aircraft()], [], [build.single("sl", layer)])
    return scenario, layer


def test_a_measured_delay_is_not_reproducible(build: Builder) -> None:
    scenario, layer = with_delay(build, Delay(DelayMode.MEASURED))
    [found] = check_measured(scenario)
    assert (found.code, found.severity) == ("W270", Severity.WARNING)
    assert found.message == (
        "layer fast has delay measured: its plans take effect after each solve's CPU time on "
        "this machine, so runs of this file are not reproducible"
    )
    assert found.span == layer.spans["delay"]
    assert not list(check_longer_than_period(scenario))


def test_no_delay_and_a_fixed_one_are_reproducible(build: Builder) -> None:
    for delay in (Delay(), Delay(DelayMode.FIXED, 2000)):
        assert not list(check_measured(with_delay(build, delay)[0]))


def test_a_fixed_delay_longer_than_the_period(build: Builder) -> None:
    scenario, layer = with_delay(build, Delay(DelayMode.FIXED, 10_500))
    [found] = check_longer_than_period(scenario)
    assert (found.code, found.severity) == ("W271", Severity.WARNING)
    assert found.message == (
        "layer fast has delay 10.5 s, longer than its period 10 s: every plan arrives after the "
        "next solve has started and is discarded"
    )
    assert found.span == layer.spans["delay"]
    assert found.hint == "use a delay of at most 10 s, or a period of at least 10.5 s"


def test_a_delay_up_to_the_period_arrives_in_time(build: Builder) -> None:
    for ms in (1, 2000, 10_000):  # equal to the period: it arrives as the next solve starts
        assert not list(check_longer_than_period(with_delay(build, Delay(DelayMode.FIXED, ms))[0]))
