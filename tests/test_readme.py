"""README.md's language tour: its blocks, joined in order, are one scenario that lints without
errors (a newcomer pastes them into a file; issue 14 found `layer accurate` missing)."""

from __future__ import annotations

import re
from pathlib import Path

from atcctl.check import check_source

README = Path(__file__).resolve().parent.parent / "README.md"


def tour_blocks() -> list[str]:
    text = README.read_text(encoding="utf-8")
    section = text.split("## The language in five minutes", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^```\n(.*?)^```", section, re.S | re.M)


def test_the_tour_joined_is_a_scenario_without_errors() -> None:
    blocks = tour_blocks()
    assert len(blocks) >= 4  # scenario and aircraft, layers, controllers, generators
    report = check_source("\n".join(blocks), "README.md")
    assert report.scenario is not None
    assert [d.code for d in report.diagnostics if d.is_error] == []
    assert {c.name for c in report.scenario.controllers} >= {"blc", "sl-ac"}
