from __future__ import annotations

import re

import pytest

from atcctl.diagnostics import Severity, sort_key
from atcctl.lint import RULE_INFOS, RULES, fmt, lint_scenario, rule_info
from tests.lint.conftest import Builder, codes, only


def test_codes_are_unique_and_labelled() -> None:
    all_codes = [info.code for info in RULE_INFOS]
    assert len(set(all_codes)) == len(all_codes)
    assert all_codes == sorted(all_codes, key=lambda code: code[1:])
    for info in RULE_INFOS:
        assert re.fullmatch(r"[EW]2\d\d", info.code)
        expected = Severity.ERROR if info.code.startswith("E") else Severity.WARNING
        assert info.severity is expected
        assert info.summary and "\n" not in info.summary
        assert info.explanation.count(". ") >= 1 and info.explanation.endswith("."), info.code
        assert re.fullmatch(r"[a-z]+(-[a-z0-9]+)*", info.name)


def test_every_code_of_the_brief() -> None:
    assert [info.code for info in RULE_INFOS] == [
        "E201", "E202", "E203", "E204", "E205", "W206", "W207",
        "E210", "E211", "E212", "W220", "W221", "W230", "W231", "W232", "W240", "E250",
        "W260", "E261", "W270", "W271", "E280", "W281",
    ]  # fmt: skip


def test_rule_info_lookup() -> None:
    info = rule_info("w221")
    assert info is not None and info.code == "W221"
    assert rule_info("E999") is None


def test_scenario1_lints_to_the_sl_rc_warning_only(build: Builder) -> None:
    found = lint_scenario(build.scenario1())
    assert codes(found) == ["W221"]
    assert "10.0 km" in found[0].message


def test_head_on_lints_to_the_thesis_warnings(build: Builder) -> None:
    assert codes(lint_scenario(build.head_on())) == ["W230", "W231"]


def test_scenario3_variants(build: Builder) -> None:
    assert codes(lint_scenario(build.scenario3(every_s=150))) == ["E211"]
    assert codes(lint_scenario(build.scenario3())) == []
    assert codes(lint_scenario(build.scenario3(local_speed=(180, 220)))) == ["W240"]


def test_diagnostics_carry_their_rules_code(build: Builder) -> None:
    # A scenario that trips many rules at once.
    ac1 = build.aircraft("AC1", (0, 0), speed_mps=250)
    ac2 = build.aircraft("AC2", (1, 0), destination_km=(400, 0))
    area = build.area("F", (400, 0), 50)
    rough = build.layer("rough", 240, 4, (180, 200), (-0.1, 0.1))
    local = build.layer("local", 50, 2, (180, 220), (-0.1, 0.1))
    blc = build.bilevel("blc", rough, local, radius_km=1, n_aircraft=2, every_s=75, feedback=True)
    scenario = build.scenario([ac1, ac2], [area], [blc])
    for rule in RULES:
        for d in rule.run(scenario):
            assert (d.code, d.severity) == (rule.info.code, rule.info.severity)
    found = codes(lint_scenario(scenario))
    for code in (
        "E205",
        "W206",
        "W207",
        "E210",
        "E211",
        "E212",
        "W220",
        "W230",
        "W231",
        "W240",
    ):
        assert code in found, code


def test_lint_is_sorted_and_deterministic(build: Builder) -> None:
    scenario = build.head_on()
    first = lint_scenario(scenario)
    assert first == lint_scenario(scenario)
    keys = [sort_key(d) for d in first]
    assert keys == sorted(keys)


def test_empty_file(build: Builder) -> None:
    found = lint_scenario(build.scenario())
    assert codes(found) == ["E201", "E202"]
    assert only(found, "E201")[0].is_error


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (12.0, "12.0"),
        (9.26, "9.26"),
        (0.5657, "0.566"),
        (23.15, "23.1"),
        (2500.0, "2500.0"),
        (9.996, "10.0"),
        (0.0, "0.0"),
        (-3.054, "-3.05"),
    ],
)
def test_number_format(value: float, text: str) -> None:
    assert fmt.number(value) == text


def test_exact_formats() -> None:
    assert fmt.period(240_000) == "240 s"
    assert fmt.period(1_500) == "1.5 s"
    assert fmt.period(1) == "0.001 s"
    assert fmt.duration(3 * 3_600_000) == "3 h"
    assert fmt.duration(12 * 60_000) == "12 min"
    assert fmt.duration(90_000) == "90 s"
    assert fmt.plain(-0.0001) == "0"
    assert fmt.count(10**6) == "1,000,000"
