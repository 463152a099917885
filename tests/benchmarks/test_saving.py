"""benchmarks/saving.py: its traffic generator (the same seed gives the same file, entries and
exits keep the spacing, the file checks without errors), eq. 29 and its bounds between points,
and one point run in its own process, to the end and stopped at its budget."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
from saving import (
    KM,
    SEPARATION_M,
    Point,
    add_point_reductions,
    crossing_traffic,
    plot_curve,
    row,
    run_point,
    run_repeats,
    section,
    sector_side_m,
    verdict,
)

from atcctl.check import check_source
from atcctl.io.jsonenc import jsonable
from atcctl.model.results import Compute, ResultDocument
from tests.conftest import made_up_result

# the head-on example's own warnings (its header explains them): eq. 31 for the 30 s global
# layer, eq. 33 for the decentralised local layer of blc
EXPECTED = {"W230", "W231"}


def test_the_same_seed_gives_the_same_file() -> None:
    assert crossing_traffic(20, seed=4).source() == crossing_traffic(20, seed=4).source()
    assert crossing_traffic(20, seed=4).source() != crossing_traffic(20, seed=5).source()
    # each n its own draw, not the first n of a longer one
    assert crossing_traffic(5).flights != crossing_traffic(10).flights[:5]


@pytest.mark.parametrize("n", [2, 20, 100])
def test_entries_and_exits_keep_the_spacing_on_opposite_sides(n: int) -> None:
    traffic = crossing_traffic(n)
    side = sector_side_m(n)
    assert traffic.side_m == side and len(traffic.flights) == n
    for a, b in itertools.combinations(traffic.flights, 2):
        assert math.dist(a.entry, b.entry) >= SEPARATION_M
        assert math.dist(a.exit, b.exit) >= SEPARATION_M
    for f in traffic.flights:
        (x0, y0), (x1, y1) = f.entry, f.exit
        # opposite sides: x from 0 to side (or back), or y
        assert {x0, x1} == {0.0, side} or {y0, y1} == {0.0, side}, f
        assert all(0.0 <= v <= side for v in (x0, y0, x1, y1))
        assert f.speed_ms == 200.0  # head_on.atc's layers fix the speed


def test_the_sector_grows_with_the_root_of_n_beyond_twenty() -> None:
    assert sector_side_m(1) == sector_side_m(20) == 300 * KM
    assert sector_side_m(80) == 600 * KM and sector_side_m(100) == 671 * KM


def test_a_sector_too_full_is_refused() -> None:
    with pytest.raises(ValueError, match="no room for aircraft"):
        crossing_traffic(60, side_m=100 * KM)


@pytest.mark.parametrize("n", [1, 2, 5, 20, 100])
def test_the_file_checks_without_errors(n: int) -> None:
    report = check_source(crossing_traffic(n).source(), f"traffic-{n}.atc")
    assert report.scenario is not None and report.errors == 0
    # 100 aircraft: lint estimates SL-AC's solve at more than its period (W260), as it is
    allowed = EXPECTED | ({"W260"} if n == 100 else set())
    assert {d.code for d in report.diagnostics} <= allowed
    assert len(report.scenario.aircraft) == n
    assert {c.name for c in report.scenario.controllers} == {"blc", "blc-sep", "sl-ac"}


def _point(controller: str, cpu_s: float, stopped: bool = False) -> Point:
    doc = made_up_result()
    metrics = replace(doc.metrics, compute=Compute(cpu_s, (), cpu_s), interrupted=stopped)
    p = Point(
        5, controller, Path("x.atc"), Path("x.mcap"), status="over budget" if stopped else "ok"
    )
    p.result = ResultDocument(controller, None, None, metrics)
    return p


def test_eq_29_is_exact_between_whole_runs_and_a_bound_against_a_stopped_one() -> None:
    sl_ac, blc = _point("sl-ac", 10.0), _point("blc", 1.0)
    add_point_reductions([sl_ac, blc])
    assert blc.reduction == pytest.approx(0.9) and blc.bound is None
    # SL-AC stopped after 10 s of compute: a whole run would have cost more
    sl_ac, blc = _point("sl-ac", 10.0, stopped=True), _point("blc", 1.0)
    add_point_reductions([sl_ac, blc])
    assert blc.reduction == pytest.approx(0.9) and blc.bound == ">"
    assert "lower bound" in verdict([sl_ac, blc], "blc")
    # BLC stopped: its reduction is at most that
    sl_ac, blc = _point("sl-ac", 10.0), _point("blc", 4.0, stopped=True)
    add_point_reductions([sl_ac, blc])
    assert blc.reduction == pytest.approx(0.6) and blc.bound == "<"


@pytest.mark.parametrize("with_sl_ac", [True, False])
def test_the_curve_and_the_section_are_written_with_or_without_sl_ac(
    tmp_path: Path, with_sl_ac: bool
) -> None:
    points = []
    for n, cpu in [(1, 1.0), (2, 2.0), (5, 5.0)]:
        at_n = [_point("blc", cpu), _point("blc-sep", cpu / 2)]
        if with_sl_ac:
            at_n.append(_point("sl-ac", 2 * cpu, stopped=n == 5))
        for p in at_n:
            p.n = n
        add_point_reductions(at_n)
        points += at_n
    # saving.json keeps what the table and the section need (`--render` reads it back)
    for p in points:
        again = Point.from_json(json.loads(json.dumps(jsonable(p.to_json()))))
        assert row(again) == row(p) and again.bound == p.bound
    controllers = ["blc", "blc-sep", "sl-ac"] if with_sl_ac else ["blc", "blc-sep"]
    plot_curve(points, tmp_path / "saving.png", controllers)
    assert (tmp_path / "saving.png").stat().st_size > 0
    about = {
        "seed": 1,
        "budget_s": 60.0,
        "repeats": 3,
        "commit": "abc",
        "date": "today",
        "machine": "m",
    }
    text = "\n".join(
        section(points, controllers, "results/saving.png", about | {"seconds": 3.0, "files": "f"})
    )
    assert "![The saving curve](results/saving.png)" in text
    if with_sl_ac:
        assert (
            "**blc**: cheaper, but short of the thesis's band, with 1 and 2 aircraft (50 %, 50 %)"
            in text
        )
        assert "lower bound), with 5 aircraft (> 50 %)" in text
    else:
        assert "no eq. 29 with 1, 2 and 5 aircraft" in text


def test_a_point_runs_to_the_end_in_its_own_process_and_again(tmp_path: Path) -> None:
    file = tmp_path / "traffic-1.atc"
    file.write_text(crossing_traffic(1).source(), encoding="utf-8")
    p = run_repeats(Point(1, "sl-ac", file, tmp_path / "traffic-1.sl-ac.mcap"), 120.0, 2)
    assert p.status == "ok" and p.complete and p.result is not None, p.message
    assert p.result.metrics.aircraft[0].arrival_time_s is not None
    assert p.cpu_s > 0 and p.wall_s > p.cpu_s
    # run twice (it took less than a minute): the median of two deterministic runs
    assert p.repeats == 2 and len(p.result.compute_runs) == 2 and p.result.repeats_identical
    assert (tmp_path / "traffic-1.sl-ac.r2.mcap").is_file()


def test_a_point_over_its_budget_is_stopped_and_says_so(tmp_path: Path) -> None:
    file = tmp_path / "traffic-20.atc"
    file.write_text(crossing_traffic(20).source(), encoding="utf-8")
    p = run_point(Point(20, "sl-ac", file, tmp_path / "traffic-20.sl-ac.mcap"), 4.0)
    assert p.status == "over budget" and not p.complete
    # stopped in the run (not still starting up): the figures of what ran
    if p.result is not None:
        assert p.result.interrupted and p.result.metrics.simulated_s < 2700
