"""The summary tables: the real-time ratio per layer, and whether a controller keeps up."""

from __future__ import annotations

import io
import math
from dataclasses import replace

from rich.console import Console, RenderableType

from atcctl.model.results import Compute, ResultDocument
from atcctl.report.summary import compare_table, run_summary
from tests.model.test_results import LAYERS, metrics, solve


def text(renderable: RenderableType, width: int = 250) -> str:
    console = Console(file=io.StringIO(), width=width, record=True, color_system=None)
    console.print(renderable)
    return console.export_text()


def result(controller: str, cpu_s: float) -> ResultDocument:
    """One run whose global layer (60 s) took ``cpu_s`` CPU seconds at most, its local layer
    (10 s) 2 s."""
    compute = Compute.of(
        LAYERS[:2],
        [solve("rough", "global", 0.1, 1, cpu=cpu_s), solve("fine", "local", 0.1, 1, cpu=2.0)],
    )
    return ResultDocument(controller, None, None, replace(metrics(1.0), compute=compute))


def row(table: str, label: str) -> list[str]:
    (line,) = [x for x in table.splitlines() if label in x]
    return [cell.strip() for cell in line.split("│")[2:-1]]


def test_compare_says_which_controller_keeps_up_in_real_time() -> None:
    runs = [result("fast", 6.0), result("slow", 61.0), result("old", math.nan)]  # old: unmeasured
    assert row(text(compare_table(runs, "t")), "keeps up in real time") == ["yes", "no", "—"]


def test_the_run_summary_gives_each_layer_s_real_time_ratio() -> None:
    assert (
        "real-time ratio (longest CPU solve / period): rough 75.00%, fine 20.00%; keeps up in "
        "real time"
    ) in text(run_summary(result("blc", 45.0), "t"))
    assert "rough 101.67%, fine 20.00%; does not keep up" in text(run_summary(result("x", 61), "t"))
    assert "rough —, fine 20.00%; not measured" in text(run_summary(result("x", math.nan), "t"))


def test_a_narrow_terminal_gets_the_tables_split_not_their_numbers_cut() -> None:
    doc = result("blc", 45.0)
    wide = text(run_summary(doc, "t"))
    narrow = text(run_summary(doc, "t"), width=80)
    assert "…" not in narrow and max(len(line) for line in narrow.splitlines()) <= 80
    # the same cells, the compute table in two parts, each with the layer's name and role
    assert wide.count("│ rough") == 1 and narrow.count("│ rough") == 2
    for cell in ("SQP it.", "max/period", "elastic", "CPU", "path length", "fuel"):
        assert cell in wide and cell in narrow
