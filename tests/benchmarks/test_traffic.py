"""benchmarks/traffic.py: the plan's cases (the issue's angles, counts and seeds, each file
compiling and linting with only the head-on example's own warnings), the Done-when's verdict on
figures made by hand, and the page and plots rendered from a small traffic.json."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest
from traffic import (
    ANGLES_DEG,
    BASELINE,
    CIRCLE_COUNTS,
    DENSITIES,
    SEPARATION_M,
    Book,
    Case,
    Run,
    circle,
    encounter,
    judge,
    labels,
    load,
    not_run,
    plan,
    save,
    seed_list,
    splice,
    traffic,
    write_case,
    write_page,
)

from atcctl.check import check_file
from atcctl.model.results import (
    AircraftMetrics,
    Compute,
    LayerCompute,
    ResultDocument,
    RunMetrics,
    SeparationLoss,
)
from atcctl.sim.metrics import direct_flights

# the head-on example's own warnings (its header explains them), and the overtake's W207: the
# layers fix the speed at 200 m/s, the overtake's aircraft fly 180 and 220
EXPECTED = {"W230", "W231"}


def test_the_plan_holds_the_issues_cases() -> None:
    cases = plan()
    phase2 = [c for c in cases if c.family == "phase2"]
    assert [c.x for c in phase2] == [*range(15, 181, 15), 0]
    assert tuple(range(15, 181, 15)) == ANGLES_DEG
    assert [c.n for c in cases if c.family == "circles"] == [2, 3, 4, 6, 8, 12, 16]
    phase3 = [(c.n, c.seed) for c in cases if c.family == "phase3"]
    assert phase3 == [(n, s) for n in (5, 10, 20, 40) for s in range(10)]
    assert len({c.key for c in cases}) == len(cases)
    # the options: families, sizes, seeds
    few = plan(["circles", "phase3"], max_n=10, seeds=3, min_n=4)
    assert [c.key for c in few] == [
        "circle-04",
        "circle-06",
        "circle-08",
        *[f"traffic-{n:02d}-s{s}" for n in (5, 10) for s in range(3)],
    ]
    with pytest.raises(ValueError, match="no family 'phase4'"):
        plan(["phase4"])


@pytest.mark.parametrize(
    "case",
    [
        *plan(["phase2", "circles"]),
        *[c for c in plan(["phase3"]) if c.seed in (0, 9)],
    ],
    ids=lambda c: c.key,
)
def test_each_case_compiles_and_lints_with_only_the_head_on_warnings(
    case: Case, tmp_path: Path
) -> None:
    written = write_case(case, tmp_path)
    report = check_file(written.path)
    assert report.scenario is not None and report.errors == 0
    expected = EXPECTED | ({"W207"} if case.key == "overtake" else set())
    assert {d.code for d in report.diagnostics} == expected
    scenario = report.scenario
    assert len(scenario.aircraft) == case.n
    assert {c.name for c in scenario.controllers} == {"blc", "blc-sep", "sl-ac"}
    assert scenario.settings.separation_m == SEPARATION_M
    # long enough to arrive flying straight, with 25 % and 5 min to spare
    _, flight_s = direct_flights(scenario)
    assert scenario.settings.duration_cap_ms / 1000 >= 1.25 * float(flight_s.max()) + 300
    if case.family == "phase2":
        first, second = scenario.aircraft
        turn = math.degrees(second.heading_rad - first.heading_rad) % 360
        assert turn == pytest.approx(case.x, abs=1e-9)
        speeds = sorted(a.speed_mps for a in scenario.aircraft)
        assert speeds == ([180.0, 220.0] if case.key == "overtake" else [200.0, 200.0])
        assert written.conflicts == 1
    elif case.family == "circles":
        assert written.conflicts == case.n * (case.n - 1) // 2  # all through the centre at once
    else:
        assert f"seed {case.seed}" in written.path.read_text(encoding="utf-8")
        assert not scenario.forbidden


def test_the_same_seed_gives_the_same_traffic_and_another_seed_other_traffic(
    tmp_path: Path,
) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir()
    second.mkdir()
    a, b = write_case(traffic(10, 3), first), write_case(traffic(10, 3), second)
    assert a.path.read_text(encoding="utf-8") == b.path.read_text(encoding="utf-8")
    other = check_file(write_case(traffic(10, 4), first).path).scenario
    same = check_file(a.path).scenario
    assert same is not None and other is not None
    assert [x.position for x in same.aircraft] != [x.position for x in other.aircraft]


# --- the verdict, on figures made by hand ------------------------------------------------------


def result(
    controller: str,
    closest_m: float,
    extra_m: tuple[float | None, ...] = (100.0, 100.0),
    los: tuple[float, ...] = (),
    cpu_s: float = 1.0,
    simulated_s: float = 600.0,
    interrupted: bool = False,
) -> ResultDocument:
    """Aircraft A1, A2, … with these extra paths (None: not arrived) on 100 km direct flights,
    losses of separation with these closest distances."""
    aircraft = tuple(
        AircraftMetrics(
            f"A{k + 1}",
            100_000.0 + (e or 0.0),
            4000.0 if e is not None else 50_000.0,
            None if e is None else 500.0,
            1000.0,
            direct_m=100_000.0,
            direct_s=500.0,
            arrival_path_m=None if e is None else 100_000.0 + e,
        )
        for k, e in enumerate(extra_m)
    )
    layer = LayerCompute(
        layer="accurate",
        role="single",
        period_s=10.0,
        horizon=24,
        solves=60,
        sqp_iterations=60,
        total_s=cpu_s,
        mean_s=cpu_s / 60,
        max_s=0.05,
        elastic=0,
        failures=0,
        realtime_margin=0.005,
        cpu_total_s=cpu_s,
        cpu_mean_s=cpu_s / 60,
        cpu_max_s=0.05,
    )
    metrics = RunMetrics(
        simulated_s=simulated_s,
        max_intrusion_m=0.0,
        intrusions=(),
        min_separation_m=closest_m,
        los_events=tuple(SeparationLoss(("A1", "A2"), 100.0, 110.0, m) for m in los),
        aircraft=aircraft,
        compute=Compute(cpu_s, (layer,), cpu_s),
        interrupted=interrupted,
    )
    return ResultDocument(controller, None, None, metrics)


def _run(case: str, doc: ResultDocument, status: str = "ok") -> Run:
    n = len(doc.metrics.aircraft)
    r = Run(case, doc.controller, n, Path(f"{case}.atc"), Path(f"{case}.mcap"), status=status)
    r.result, r.wall_s, r.budget_s, r.commit = doc, 2.0, 600.0, "abc1234"
    return r


MVP = _run("angle-090", result(BASELINE, 10_000.0, (300.0, 300.0)))
DELTA = SEPARATION_M


@pytest.mark.parametrize(
    ("doc", "failures"),
    [
        (result("sl-ac", DELTA + 1.0), []),
        (result("sl-ac", DELTA - 0.4, los=(DELTA - 0.4,)), ["LoS"]),
        (result("sl-ac", DELTA + 1.0, (100.0, None)), ["not all arrived"]),
        (result("sl-ac", 1.2 * DELTA), ["closest > 1.1 δ"]),
        (result("sl-ac", DELTA + 1.0, (300.0, 300.5)), []),  # within the metre
        (result("sl-ac", DELTA + 1.0, (300.0, 302.0)), ["extra path > MVP's"]),
        (
            result("blc-sep", 0.9 * DELTA, (900.0, None), los=(0.9 * DELTA,)),
            ["LoS", "not all arrived", "extra path > MVP's"],
        ),
    ],
)
def test_the_done_when_on_phase_2_and_circles(doc: ResultDocument, failures: list[str]) -> None:
    verdict = judge("phase2", _run("angle-090", doc), MVP)
    assert verdict.failures() == failures
    assert verdict.passed is (not failures)
    assert verdict.text() == ("pass" if not failures else "fail: " + ", ".join(failures))


def test_a_run_stopped_at_its_budget_or_without_mvp_does_not_pass() -> None:
    stopped = _run("circle-08", result("sl-ac", DELTA + 1, interrupted=True), "over budget")
    assert judge("circles", stopped, MVP).failures() == ["did not run to the end"]
    alone = judge("circles", _run("circle-08", result("sl-ac", DELTA + 1)), None)
    assert not alone.passed and alone.failures() == ["no MVP run to compare"]
    printed_nothing = Run("circle-08", "sl-ac", 8, Path("x"), Path("y"), status="failed")
    assert not judge("circles", printed_nothing, MVP).passed


def test_phase_3_asks_only_separation_and_arrivals() -> None:
    wide = _run("traffic-05-s0", result("blc-sep", 2 * DELTA, (5000.0, 5000.0)))
    assert judge("phase3", wide, MVP).passed  # a wide berth and a long way round: allowed
    assert judge("phase3", wide, None).passed
    lost = _run("traffic-05-s0", result("blc-sep", DELTA - 1, los=(DELTA - 1,)))
    assert judge("phase3", lost, MVP).failures() == ["LoS"]


# --- the page and the plots, from a small JSON -------------------------------------------------


def small_book() -> Book:
    cases = [encounter(90), circle(4), traffic(5, 0), traffic(5, 1)]
    book = Book({c.key: c for c in cases}, {c.key: {"conflicts": 1} for c in cases})
    for c in cases:
        n = c.n
        book.runs += [
            _run(c.key, result("none", 0.0, (0.0,) * n, los=(0.0,), cpu_s=0.01)),
            _run(c.key, result("mvp", 1.2 * DELTA, (300.0,) * n, cpu_s=0.1)),
            _run(c.key, result("blc-sep", DELTA + 1, (200.0,) * n, cpu_s=1.0)),
            _run(
                c.key,
                result("sl-ac", DELTA - 0.3, (400.0,) * n, los=(DELTA - 0.3,), cpu_s=0.5),
            ),
        ]
    # one run stopped at its budget
    book.runs[-1] = _run(
        "traffic-05-s1",
        result("sl-ac", DELTA + 1, (400.0,) * 5, interrupted=True, simulated_s=300.0),
        "over budget",
    )
    return book


def test_the_page_and_the_plots_are_rendered_from_the_json(tmp_path: Path) -> None:
    book = small_book()
    about = {"commit": "abc1234", "date": "today", "machine": "m", "seconds": 8.0, "files": "f"}
    save(book, about, tmp_path / "traffic.json")
    again, stored = load(tmp_path / "traffic.json")
    assert stored == about
    # what the table and the verdicts need survives the JSON
    assert [again.row(r) for r in again.runs] == [book.row(r) for r in book.runs]
    md = write_page(again, stored, tmp_path)
    text = md.read_text(encoding="utf-8")
    for family in ("phase2", "circles", "phase3"):
        assert (tmp_path / f"traffic-{family}.png").stat().st_size > 0
        assert f"(results/../{tmp_path.name}" not in text  # images relative to examples/
    assert "| 90° | 1 | blc-sep | ok | 0 | 9.26 km (1.00 δ) | 0.40 km (0.20 %) | 0.67× |" in text
    assert "fail: LoS |" in text  # sl-ac, 0.3 m deep
    assert "| 5 · seed 1 | 1 | sl-ac | over budget (> 600 s), stopped at 300 s |" in text
    assert "**blc-sep** meets the Done-when in 2 of 2 cases." in text
    assert "**sl-ac** meets the Done-when in 0 of 2 cases; LoS: 5 aircraft (seed 0)" in text
    assert "did not run to the end: 5 aircraft (seed 1)" in text
    assert "in the one run with any, no deeper than the 219 m that eq. 32" in text
    # the rest of the plan is named as not run
    assert "Phase II: not run: 15°, 30°, 45°" in text
    assert "Phase III: not run: 5 aircraft seeds 2–9, 10 aircraft seeds 0–9" in text


def test_not_run_names_whole_families_and_missing_controllers() -> None:
    book = small_book()
    book.runs = [r for r in book.runs if not (r.case == "circle-04" and r.controller == "none")]
    text = "; ".join(not_run(book, ["none", "mvp", "blc-sep", "sl-ac"]))
    assert "not by every controller: 4 (none)" in text
    book.runs = [r for r in book.runs if r.case != "angle-090"]
    assert "Phase II: not run" in not_run(book, ["mvp"])
    assert max(DENSITIES) == 40 and max(CIRCLE_COUNTS) == 16


def test_the_section_is_spliced_into_the_page_and_replaced(tmp_path: Path) -> None:
    page = tmp_path / "RESULTS.md"
    page.write_text("# Results\n\n## A\n\na\n\n## The saving curve\n\ns\n", encoding="utf-8")
    splice(page, "Plan", ["one"])
    assert page.read_text(encoding="utf-8").endswith("## The saving curve\n\ns\n\n## Plan\n\none\n")
    splice(page, "Plan", ["two", "lines"])
    splice(page, "A", ["b"])
    assert page.read_text(encoding="utf-8") == (
        "# Results\n\n## A\n\nb\n\n## The saving curve\n\ns\n\n## Plan\n\ntwo\nlines\n"
    )


def test_seeds_are_a_count_a_range_or_a_list() -> None:
    assert seed_list("3") == 3 and seed_list("3-5") == [3, 4, 5] and seed_list("0,7") == [0, 7]
    assert [c.seed for c in plan(["phase3"], min_n=40, seeds=seed_list("3-5"))] == [3, 4, 5]
    with pytest.raises(argparse.ArgumentTypeError, match="expected N, A-B or A,B"):
        seed_list("many")
    with pytest.raises(argparse.ArgumentTypeError, match=r"seed 0 alone: 0-0"):
        seed_list("0")  # not "no seeds"


def test_phase_3_cases_are_named_by_density_with_their_seeds() -> None:
    cases = [traffic(5, s) for s in (1, 3, 4, 5, 6, 9)] + [traffic(10, 2)]
    assert labels(cases) == "5 aircraft (seeds 1, 3–6, 9) and 10 aircraft (seed 2)"
    assert labels([encounter(15), encounter(30)]) == "15° and 30°"
