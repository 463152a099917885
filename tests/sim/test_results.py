"""Eq. 29 across a comparison's result documents."""

from __future__ import annotations

from typing import Any

import pytest

from atcctl.sim.results import add_reductions


def doc(controller: str, total_s: float, interrupted: bool = False) -> dict[str, Any]:
    return {"controller": controller, "compute": {"total_s": total_s}, "interrupted": interrupted}


def test_reductions_against_sl_ac() -> None:
    results = [doc("blc", 0.25), doc("sl-ac", 1.0), doc("sl-rc", 2.0)]
    add_reductions(results)
    assert [r["reduction_vs_sl_ac"] for r in results] == [0.75, 0.0, -1.0]


def test_no_reduction_from_or_against_a_run_stopped_early() -> None:
    stopped = [doc("blc", 0.1, interrupted=True), doc("sl-ac", 1.0)]
    add_reductions(stopped)
    assert stopped[0]["reduction_vs_sl_ac"] is None
    assert stopped[1]["reduction_vs_sl_ac"] == pytest.approx(0.0)
    base_stopped = [doc("blc", 0.5), doc("sl-ac", 0.2, interrupted=True)]
    add_reductions(base_stopped)
    assert [r["reduction_vs_sl_ac"] for r in base_stopped] == [None, None]


def test_without_sl_ac_there_is_no_reduction() -> None:
    results = [doc("blc", 0.5)]
    add_reductions(results)
    assert "reduction_vs_sl_ac" not in results[0]
