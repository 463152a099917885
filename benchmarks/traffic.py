"""The experiment plan (issue 13, item 6): phase II's pairwise encounters at every relative
angle and an overtake, the circle problems of 2 to 16 aircraft, and phase III's random traffic
at four densities × 10 seeds, each flown by none, mvp, blc-sep and sl-ac; per run the losses of
separation, the closest approach, the extra path, the arrivals and the compute, and per case
whether blc-sep and sl-ac meet the issue's Done-when. Run by hand:

    python benchmarks/traffic.py                          # the whole plan (hours, at 40 aircraft)
    python benchmarks/traffic.py --only phase2 circles --max-n 12
    python benchmarks/traffic.py --only phase3 --max-n 10 --seeds 3
    python benchmarks/traffic.py --only phase3 --min-n 40 --seeds 3-5    # more, kept with the rest
    python benchmarks/traffic.py --render                 # the page and the plots from the JSON

**Cases.** Each case is a file of its own, written with the language's generator blocks and
examples/head_on.atc's layers and controllers, unchanged (as examples/encounter.atc is):

- *phase II*: ``encounter pair`` of two aircraft at 200 m/s whose straight flights meet at the
  centre after 10 min, at relative angles 15° to 180° in 15° steps, and an overtake: angle 0°
  at 180 and 220 m/s (the faster catches up from 24 km behind). The head-on layers fix the
  speed at 200 m/s (``accel 0``): each aircraft of the overtake keeps its own speed, and lint
  says so (W207). Each destination is as far beyond the centre as the start is before it, so
  at 15° the two destinations are 2 · 120 km · sin 7.5° = 31 km apart (3.4 δ); with
  examples/encounter.atc's 5 min they would be 16 km apart, and a shallow encounter would be
  resolved at the destinations.
- *circles*: ``circle ring`` of 2, 3, 4, 6, 8, 12 and 16 aircraft at 200 m/s on a 60 km circle
  (examples/circle.atc's), all at the centre at 300 s; 16 start 23 km apart.
- *phase III*: ``traffic sector`` of 5, 10, 20 and 40 aircraft, seeds 0 to 9, at 200 m/s
  through examples/traffic.atc's sector without its forbidden areas: radius 80 km, entries over
  the first 10 minutes, 10 nm apart at every entry and exit (traffic.atc's spacing: no two
  aircraft enter or leave within 2 δ of each other). A fixed sector, so that the count is the
  density: over seeds 0 to 9, 5 aircraft give 0 to 3 conflicts if nobody acts, 10 give 4 to
  11, 20 give 22 to 37 and 40 give 104 to 129.

Each file's duration is 1.25 × its longest direct flight + 5 min, in whole minutes (the run
ends when every aircraft has arrived); the table says how far from its destination the farthest
aircraft that had not arrived ended. Measured on the phase II files of the run that
examples/results/traffic.json holds (2026-12-18): the three runs that left an aircraft out
(blc-sep at 15° and 45°, sl-ac at 15°; it circles its destination outside its 5 km arrival
circle, and the turn radius at 200 m/s and 0.5 deg/s is 23 km), run for 90 min instead of 30,
still had not brought it in (14 to 36 km out at the end): the duration does not decide it;
such an aircraft orbits a destination inside its tightest turn, and since 2026-12-25 goes
around instead (docs/control.md, "Go-around").

**Controllers**: ``none`` and ``mvp`` are built in (BlueSky's settings, within blc's bounds:
±0.5 deg/s at 200 m/s), ``blc-sep`` and ``sl-ac`` are the files' own (head_on.atc's scenario 8
and its baseline).

**Runs.** Each point is ``atcctl run FILE --controller C --workers 1 --json --out LOG`` in a
process of its own with this checkout's code (benchmarks/spawn.py), stopped after ``--budget``
seconds and reported as over budget. The points run one after the other, and traffic.json is
written after each case; a later invocation replaces the runs it makes and keeps the others
(``--fresh`` starts over), so that the plan can be run a family at a time.

**Figures** (docs/control.md, "Metrics", on the continuous path): losses of separation (every
interval below δ = 5 nm, however shallow, with the deepest), the closest approach, the extra
path summed over the aircraft that arrived (and as a share of their direct flights), the
arrivals, the conflicts if nobody acted, the compute per aircraft per simulated minute (CPU
time of the solving thread) and the longest solve's CPU time over its period.

**Verdict** for blc-sep and sl-ac, the issue's Done-when: phase II and circles, the run ended,
no loss of separation, every aircraft arrived, closest approach at most 1.1 δ, and extra path no
more than MVP's on the same case (summed over the aircraft that arrived in both, 1 m of
tolerance); phase III, no loss of separation and every aircraft arrived.

Output in ``--out`` (examples/results): the case files in ``traffic/``, their logs beside them
(not kept in git), ``traffic.json``, ``traffic.md`` (the section that benchmarks/results.py
puts into examples/RESULTS.md, and that this script splices into it when writing to
examples/results) and one plot per family.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from checkout import describe
from saving import LAYERS
from spawn import run_atcctl

from atcctl.check import check_source
from atcctl.io.jsonenc import jsonable
from atcctl.model.results import ResultDocument
from atcctl.sim.metrics import conflicts, direct_flights

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
RESULTS = EXAMPLES / "results"
PAGE = EXAMPLES / "RESULTS.md"
TITLE = "The experiment plan: encounters, circles and traffic"

FAMILIES = ("phase2", "circles", "phase3")
FAMILY_TITLES = {
    "phase2": "Phase II: two aircraft at every relative angle, and an overtake",
    "circles": "Circle problems",
    "phase3": "Phase III: random traffic at four densities",
}
ANGLES_DEG = tuple(range(15, 181, 15))
OVERTAKE = (180, 220)  # m/s, the slower first
CIRCLE_COUNTS = (2, 3, 4, 6, 8, 12, 16)
DENSITIES = (5, 10, 20, 40)
SEEDS = 10
CONTROLLERS = ("none", "mvp", "blc-sep", "sl-ac")
JUDGED = ("blc-sep", "sl-ac")
BASELINE = "mvp"

KM = 1000.0
SEPARATION_M = 5 * 1852.0  # the files' δ, `separation 5 nm`
TIGHT = 1.1  # the closest approach at most 10 % above δ: no airspace wasted
PATH_TOLERANCE_M = 1.0  # "no more than MVP's", to the metre
BUDGET_S = 600.0
# eq. 32: how far below δ two aircraft at 200 m/s may come between the samples of a 10 s layer
# that keeps δ at them, δ − √(δ² − (v·c)²)
EQ32_M = SEPARATION_M - math.sqrt(SEPARATION_M**2 - (200.0 * 10.0) ** 2)
STEP_S = 5  # head_on.atc's plant step

# the Done-when's criteria per family (Verdict's fields)
CRITERIA = {
    "phase2": ("ran", "separated", "arrived", "tight", "path"),
    "circles": ("ran", "separated", "arrived", "tight", "path"),
    "phase3": ("ran", "separated", "arrived"),
}
FAILURE_WORDS = {
    "ran": "did not run to the end",
    "separated": "LoS",
    "arrived": "not all arrived",
    "tight": "closest > 1.1 δ",
    "path": "extra path > MVP's",
}


# --- the cases ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One scenario of the plan: a generator block with head_on.atc's layers."""

    family: str
    key: str  # the file's stem: angle-045, overtake, circle-08, traffic-10-s3
    label: str  # as the page names it: 45°, overtake, 8, 10 · seed 3
    n: int
    x: float  # on the family's plot: the angle (the overtake at 0), the count, the density
    block: str  # the generator block
    seed: int | None = None

    def source(self, duration_min: int) -> str:
        return "\n".join(
            [
                f"# Generated by benchmarks/traffic.py ({self.family}, {self.key}): do not edit, "
                "regenerate.",
                "# The layers and controllers are examples/head_on.atc's; none and mvp are "
                "built in.",
                "",
                f'scenario "{FAMILY_TITLES[self.family].split(":")[0]}: {self.label}" {{',
                f"    duration    {duration_min} min",
                f"    step        {STEP_S} s",
                "    separation  5 nm",
                "}",
                "",
                self.block,
                "",
                LAYERS,
            ]
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "key": self.key,
            "label": self.label,
            "n": self.n,
            "x": self.x,
            "seed": self.seed,
            "block": self.block,
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Case:
        seed = doc.get("seed")
        return cls(
            str(doc["family"]),
            str(doc["key"]),
            str(doc["label"]),
            int(doc["n"]),
            float(doc["x"]),
            str(doc["block"]),
            None if seed is None else int(seed),
        )


def encounter(angle_deg: int) -> Case:
    block = (
        f"encounter pair {{ angle {angle_deg} deg  speed 200 m/s  time_to_conflict 10 min  "
        "offset 0 nm }"
    )
    return Case("phase2", f"angle-{angle_deg:03d}", f"{angle_deg}°", 2, angle_deg, block)


def overtake() -> Case:
    slow, fast = OVERTAKE
    block = (
        f"encounter pair {{ angle 0 deg  speed {slow} .. {fast} m/s  time_to_conflict 10 min  "
        "offset 0 nm }"
    )
    return Case("phase2", "overtake", f"overtake {slow}/{fast} m/s", 2, 0.0, block)


def circle(n: int) -> Case:
    block = f"circle ring {{ aircraft {n}  radius 60 km  speed 200 m/s }}"
    return Case("circles", f"circle-{n:02d}", str(n), n, n, block)


def traffic(n: int, seed: int) -> Case:
    block = (
        f"traffic sector {{ aircraft {n}  seed {seed}  radius 80 km  speed 200 m/s  "
        "entry 0 .. 10 min  spacing 10 nm }"
    )
    return Case("phase3", f"traffic-{n:02d}-s{seed}", f"{n} · seed {seed}", n, n, block, seed)


def plan(
    families: Iterable[str] = FAMILIES,
    max_n: int = max(DENSITIES),
    seeds: int | Sequence[int] = SEEDS,
    min_n: int = 2,
) -> list[Case]:
    """The cases of ``families``: phase II whole, circles and phase III of ``min_n`` to
    ``max_n`` aircraft, phase III with seeds 0 to ``seeds`` − 1 (or those listed)."""
    drawn = range(seeds) if isinstance(seeds, int) else seeds
    cases: list[Case] = []
    for family in families:
        if family == "phase2":
            cases += [encounter(a) for a in ANGLES_DEG] + [overtake()]
        elif family == "circles":
            cases += [circle(n) for n in CIRCLE_COUNTS if min_n <= n <= max_n]
        elif family == "phase3":
            sizes = [n for n in DENSITIES if min_n <= n <= max_n]
            cases += [traffic(n, s) for n in sizes for s in drawn]
        else:
            raise ValueError(f"no family {family!r}: choose from {', '.join(FAMILIES)}")
    return cases


@dataclass(frozen=True)
class Written:
    """A case as its file: the duration chosen and the conflicts if nobody acted."""

    path: Path
    duration_min: int
    conflicts: int
    warnings: tuple[str, ...]  # lint's codes


class CaseError(ValueError):
    pass


def duration_min(case: Case) -> int:
    """1.25 × the longest direct flight + 5 min, in whole minutes (from the case compiled with
    a day's duration)."""
    report = check_source(case.source(24 * 60), f"{case.key}.atc")
    if report.scenario is None:
        raise CaseError(f"{case.key} does not compile: {_errors(report.diagnostics)}")
    _, flight_s = direct_flights(report.scenario)
    return math.ceil((1.25 * float(flight_s.max()) + 300.0) / 60.0)


def _errors(diagnostics: Iterable[Any]) -> str:
    return "; ".join(f"{d.code} {d.message}" for d in diagnostics if d.is_error)


def write_case(case: Case, directory: Path) -> Written:
    """``directory``/KEY.atc, checked: raises CaseError when it has errors."""
    minutes = duration_min(case)
    text = case.source(minutes)
    path = directory / f"{case.key}.atc"
    report = check_source(text, str(path))
    if report.scenario is None:
        raise CaseError(f"{case.key} does not compile: {_errors(report.diagnostics)}")
    path.write_text(text, encoding="utf-8")
    codes = tuple(sorted({d.code for d in report.diagnostics}))
    return Written(path, minutes, len(conflicts(report.scenario)), codes)


# --- one run's figures and the verdict ---------------------------------------------------------


@dataclass(frozen=True)
class Figures:
    """What the page reports of one run."""

    n: int
    complete: bool  # ran to the end (not stopped, not failed)
    simulated_s: float
    arrived: int
    los: int
    deepest_m: float  # δ less the smallest distance of any loss of separation; 0 without one
    closest_m: float
    extra_m: float  # over the aircraft that arrived
    direct_m: float  # their direct flights
    delay_s: float
    cpu_s: float
    worst_ratio: float  # the longest solve's CPU time over its period, the worst layer
    farthest_m: float = math.nan  # of the aircraft that did not arrive, the farthest at the end

    @property
    def extra_share(self) -> float:
        return self.extra_m / self.direct_m if self.direct_m > 0 else math.nan

    @property
    def compute_ms(self) -> float:
        """CPU per aircraft per simulated minute, in ms."""
        if self.simulated_s <= 0:
            return math.nan
        return 1000 * self.cpu_s / self.n / (self.simulated_s / 60)

    @property
    def closest_delta(self) -> float:
        return self.closest_m / SEPARATION_M


def figures(result: ResultDocument, n: int, complete: bool) -> Figures:
    m = result.metrics
    landed = [a for a in m.aircraft if a.arrival_time_s is not None]
    deepest = max((SEPARATION_M - x.min_m for x in m.los_events), default=0.0)
    return Figures(
        n=n,
        complete=complete,
        simulated_s=m.simulated_s,
        arrived=len(landed),
        los=len(m.los_events),
        deepest_m=deepest,
        closest_m=math.nan if m.min_separation_m is None else m.min_separation_m,
        extra_m=sum(a.extra_path_m or 0.0 for a in landed),
        direct_m=sum(a.direct_m or 0.0 for a in landed),
        delay_s=sum(a.delay_s or 0.0 for a in landed),
        cpu_s=result.compute.cpu_total_s,
        worst_ratio=max((x.cpu_realtime_margin for x in result.compute.layers), default=math.nan),
        farthest_m=max(
            (a.final_distance_m for a in m.aircraft if a.arrival_time_s is None), default=math.nan
        ),
    )


@dataclass(frozen=True)
class Verdict:
    """The Done-when's checks of one run; ``path`` is None when MVP has no whole run of the
    case to compare with."""

    criteria: tuple[str, ...]
    ran: bool
    separated: bool
    arrived: bool
    tight: bool
    path: bool | None

    @property
    def passed(self) -> bool:
        return all(getattr(self, c) is True for c in self.criteria)

    def failures(self) -> list[str]:
        out = [FAILURE_WORDS[c] for c in self.criteria if getattr(self, c) is False]
        if "path" in self.criteria and self.path is None:
            out.append("no MVP run to compare")
        return out

    def text(self) -> str:
        return "pass" if self.passed else "fail: " + ", ".join(self.failures())


def extra_against(result: ResultDocument, baseline: ResultDocument) -> tuple[float, float]:
    """Extra path of ``result`` and of ``baseline``, each summed over the aircraft that arrived
    in both."""
    theirs = {a.name: a.extra_path_m for a in baseline.metrics.aircraft}
    mine = {a.name: a.extra_path_m for a in result.metrics.aircraft}
    both = [k for k, v in mine.items() if v is not None and theirs.get(k) is not None]
    return sum(mine[k] or 0.0 for k in both), sum(theirs[k] or 0.0 for k in both)


def judge(family: str, run: Run, baseline: Run | None) -> Verdict:
    """``run`` against the Done-when of ``family``, with ``baseline`` (MVP's run of the same
    case) for the extra path."""
    f = run.figures
    if f is None or run.result is None:
        return Verdict(CRITERIA[family], False, False, False, False, None)
    path: bool | None = None
    if baseline is not None and baseline.result is not None and baseline.complete:
        mine, theirs = extra_against(run.result, baseline.result)
        path = mine <= theirs + PATH_TOLERANCE_M
    return Verdict(
        CRITERIA[family],
        ran=f.complete,
        separated=f.los == 0,
        arrived=f.arrived == f.n,
        tight=f.closest_m <= TIGHT * SEPARATION_M,
        path=path,
    )


# --- one point: a case run by one controller, in a process of its own --------------------------


@dataclass
class Run:
    case: str  # the case's key
    controller: str
    n: int
    file: Path
    log: Path
    status: str = "not run"  # ok, over budget, failed, interrupted
    wall_s: float = math.nan
    budget_s: float = math.inf
    result: ResultDocument | None = None
    message: str = ""
    commit: str = ""
    date: str = ""

    @property
    def complete(self) -> bool:
        return self.status == "ok" and self.result is not None and not self.result.interrupted

    @property
    def figures(self) -> Figures | None:
        return None if self.result is None else figures(self.result, self.n, self.complete)

    def command(self) -> str:
        return f"atcctl run {self.file} --controller {self.controller} --workers 1"

    def to_json(self) -> dict[str, Any]:
        f = self.figures
        return {
            "case": self.case,
            "controller": self.controller,
            "n": self.n,
            "status": self.status,
            "message": self.message,
            "file": str(self.file),
            "log": str(self.log),
            "command": self.command(),
            "wall_s": self.wall_s,
            "budget_s": self.budget_s,
            "commit": self.commit,
            "date": self.date,
            # derived, for a reader of the JSON (not read back)
            "figures": None
            if f is None
            else {
                "arrived": f.arrived,
                "los": f.los,
                "deepest_los_m": f.deepest_m,
                "closest_m": f.closest_m,
                "closest_over_delta": f.closest_delta,
                "farthest_not_arrived_m": f.farthest_m,
                "extra_path_m": f.extra_m,
                "extra_path_share": f.extra_share,
                "delay_s": f.delay_s,
                "cpu_s": f.cpu_s,
                "cpu_ms_per_aircraft_minute": f.compute_ms,
                "cpu_max_over_period": f.worst_ratio,
            },
            "result": None if self.result is None else self.result.to_json(),
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Run:
        def number(key: str, missing: float) -> float:
            value = doc.get(key)
            return missing if value is None else float(value)

        result = doc.get("result")
        return cls(
            case=str(doc["case"]),
            controller=str(doc["controller"]),
            n=int(doc["n"]),
            file=Path(doc["file"]),
            log=Path(doc["log"]),
            status=str(doc["status"]),
            wall_s=number("wall_s", math.nan),
            budget_s=number("budget_s", math.inf),
            result=None if result is None else ResultDocument.from_json(result),
            message=str(doc.get("message", "")),
            commit=str(doc.get("commit", "")),
            date=str(doc.get("date", "")),
        )


def run_case(run: Run, budget_s: float) -> Run:
    run.budget_s = budget_s
    outcome = run_atcctl(run.file, run.controller, run.log, budget_s, ("--workers", "1"))
    run.status, run.wall_s = outcome.status, outcome.wall_s
    run.result, run.message = outcome.result, outcome.message
    return run


# --- the table ---------------------------------------------------------------------------------

COLUMNS = (
    "case",
    "conflicts",
    "controller",
    "status",
    "LoS (deepest)",
    "closest",
    "extra path",
    "vs MVP",
    "arrived",
    "compute / ac / min",
    "max solve / period",
    "Done-when",
)


def km(value: float) -> str:
    return "—" if math.isnan(value) else f"{value / KM:.2f} km"


def ratio(value: float) -> str:
    """A solve's share of its period: two significant digits below 10 %."""
    if math.isnan(value):
        return "—"
    return f"{100 * value:.2g} %" if value < 0.1 else f"{100 * value:.0f} %"


def _plain(value: float, digits: int = 2) -> str:
    """``digits`` decimals, without a minus sign on a rounded 0."""
    return f"{round(value, digits) + 0.0:.{digits}f}"


def depth(metres: float) -> str:
    """How deep a loss of separation went: mm below a metre, km from 100 m."""
    if metres < 1:
        return f"{metres * 1000:.0f} mm"
    return f"{metres:.1f} m" if metres < 100 else km(metres)


@dataclass
class Book:
    """Every case and run of a traffic.json, with the lookups the page needs."""

    cases: dict[str, Case]
    written: dict[str, dict[str, Any]]  # per case: file, duration_min, conflicts, warnings
    runs: list[Run] = field(default_factory=list)

    def run(self, case: str, controller: str) -> Run | None:
        return next((r for r in self.runs if r.case == case and r.controller == controller), None)

    def family(self, family: str) -> list[Case]:
        return [c for c in self.cases.values() if c.family == family]

    def verdict(self, run: Run) -> Verdict | None:
        if run.controller not in JUDGED:
            return None
        case = self.cases[run.case]
        return judge(case.family, run, self.run(run.case, BASELINE))

    def vs_mvp(self, run: Run) -> float:
        """Extra path over MVP's, on the aircraft that arrived in both."""
        base = self.run(run.case, BASELINE)
        if run.result is None or base is None or base.result is None or run is base:
            return math.nan
        mine, theirs = extra_against(run.result, base.result)
        return mine / theirs if theirs > 0 else (math.inf if mine > 0 else math.nan)

    def extra_sums(self, runs: Sequence[Run]) -> tuple[float, float]:
        """The extra path of ``runs`` and MVP's on the same cases, on the aircraft that arrived
        in both."""
        mine = theirs = 0.0
        for run in runs:
            base = self.run(run.case, BASELINE)
            if run.result is not None and base is not None and base.result is not None:
                a, b = extra_against(run.result, base.result)
                mine, theirs = mine + a, theirs + b
        return mine, theirs

    def compute_vs_mvp(self, run: Run) -> float:
        """Compute per aircraft per simulated minute over MVP's on the same case."""
        base = self.run(run.case, BASELINE)
        mine = run.figures
        theirs = None if base is None else base.figures
        if mine is None or theirs is None or not theirs.compute_ms > 0:
            return math.nan
        return mine.compute_ms / theirs.compute_ms

    def row(self, run: Run) -> list[str]:
        case = self.cases[run.case]
        status = run.status
        if status == "over budget":
            status = f"over budget (> {run.budget_s:.0f} s)"
        f = run.figures
        conflicts = str(self.written.get(run.case, {}).get("conflicts", "—"))
        if f is None:
            return [case.label, conflicts, run.controller, status, *["—"] * (len(COLUMNS) - 4)]
        if not f.complete and run.result is not None and run.result.interrupted:
            status += f", stopped at {f.simulated_s:.0f} s"
        los = "0" if f.los == 0 else f"{f.los} ({depth(f.deepest_m)})"
        closest = "—" if math.isnan(f.closest_m) else f"{km(f.closest_m)} ({f.closest_delta:.2f} δ)"
        # a straight flight's extra path is a rounding error either side of 0: no "-0.00"
        share = "" if math.isnan(f.extra_share) else f" ({_plain(100 * f.extra_share)} %)"
        versus = self.vs_mvp(run)
        verdict = self.verdict(run)
        return [
            case.label,
            conflicts,
            run.controller,
            status,
            los,
            closest,
            f"{_plain(f.extra_m / KM)} km{share}",
            "—" if math.isnan(versus) else "∞" if math.isinf(versus) else f"{_plain(versus)}×",
            f"{f.arrived}/{f.n}" + ("" if f.arrived == f.n else f" ({km(f.farthest_m)} out)"),
            "—" if math.isnan(f.compute_ms) else f"{f.compute_ms:.3g} ms",
            ratio(f.worst_ratio),
            "—" if verdict is None else verdict.text(),
        ]

    def table(self, family: str, controllers: Sequence[str]) -> list[str]:
        lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        for case in self.family(family):
            for c in controllers:
                run = self.run(case.key, c)
                if run is not None:
                    lines.append("| " + " | ".join(self.row(run)) + " |")
        return lines


# --- the summary and the sentences --------------------------------------------------------------


def _median(values: Sequence[float]) -> float:
    kept = sorted(v for v in values if not math.isnan(v))
    if not kept:
        return math.nan
    k = len(kept) // 2
    return kept[k] if len(kept) % 2 else (kept[k - 1] + kept[k]) / 2


SUMMARY = (
    "family",
    "controller",
    "cases run",
    "Done-when",
    "without LoS",
    "LoS intervals (deepest)",
    "all arrived",
    "closest ≤ 1.1 δ",
    "extra path ≤ MVP's",
    "extra path (sum, × MVP's)",
    "compute / ac / min (median, × MVP's)",
    "max solve / period (worst)",
)


def summary(book: Book, controllers: Sequence[str]) -> list[str]:
    """One row per family and controller: how many cases pass each check."""
    lines = ["| " + " | ".join(SUMMARY) + " |", "|" + "---|" * len(SUMMARY)]
    for family in FAMILIES:
        cases = book.family(family)
        for c in controllers:
            runs = [r for k in cases if (r := book.run(k.key, c)) is not None]
            if not runs:
                continue
            figs = [f for r in runs if (f := r.figures) is not None]
            verdicts = [v for r in runs if (v := book.verdict(r)) is not None]

            def count(test: Callable[[Figures], bool], figs: Sequence[Figures] = figs) -> str:
                return str(sum(1 for f in figs if test(f)))

            judged = c in JUDGED
            passed = f"{sum(v.passed for v in verdicts)}/{len(runs)}" if judged else "—"
            path = str(sum(v.path is True for v in verdicts)) if judged else "—"
            total_los = sum(f.los for f in figs)
            deepest = max((f.deepest_m for f in figs), default=0.0)
            extra = f"{_plain(sum(f.extra_m for f in figs) / KM, 1)} km"
            compute = f"{_median([f.compute_ms for f in figs]):.3g} ms"
            if c != BASELINE:
                mine, theirs = book.extra_sums(runs)
                extra += f" ({_plain(mine / theirs)}×)" if theirs > 0 else ""
                against = _median([book.compute_vs_mvp(r) for r in runs])
                compute += "" if math.isnan(against) else f" ({against:.3g}×)"
            lines.append(
                "| "
                + " | ".join(
                    [
                        FAMILY_TITLES[family].split(":")[0],
                        c,
                        str(len(runs)),
                        passed,
                        count(lambda f: f.los == 0),
                        "0" if total_los == 0 else f"{total_los} ({depth(deepest)})",
                        count(lambda f: f.arrived == f.n),
                        # none resolves nothing: its closest approach is no measure of waste
                        "—"
                        if c == "none"
                        else count(lambda f: f.closest_m <= TIGHT * SEPARATION_M),
                        path,
                        extra,
                        compute,
                        ratio(max((f.worst_ratio for f in figs), default=math.nan)),
                    ]
                )
                + " |"
            )
    return lines


def _cases_text(labels: Sequence[str]) -> str:
    return labels[0] if len(labels) == 1 else ", ".join(labels[:-1]) + " and " + labels[-1]


def sentence(book: Book, family: str, controller: str) -> str:
    """Where ``controller`` meets the Done-when in ``family``, and why it does not elsewhere."""
    runs = [r for k in book.family(family) if (r := book.run(k.key, controller)) is not None]
    if not runs:
        return f"**{controller}**: not run."
    failing: dict[str, list[Case]] = {}
    passed: list[Case] = []
    for r in runs:
        v = book.verdict(r)
        assert v is not None
        case = book.cases[r.case]
        if v.passed:
            passed.append(case)
        for word in v.failures():
            failing.setdefault(word, []).append(case)
    head = f"**{controller}** meets the Done-when in {len(passed)} of {len(runs)} cases"
    if passed and len(passed) < len(runs):
        head += f" ({labels(passed)})"
    easy = [c for c in passed if book.written.get(c.key, {}).get("conflicts") == 0]
    if easy:
        head += f", {len(easy)} of them without a conflict to resolve"
    if not failing:
        return head + "."
    parts = [f"{word}: {labels(cases)}" for word, cases in failing.items()]
    text = head + "; " + "; ".join(parts) + "."
    figs = [f for r in runs if (f := r.figures) is not None and f.los]
    if figs:
        deepest = max(f.deepest_m for f in figs)
        shallow = sum(f.deepest_m <= EQ32_M for f in figs)
        some = "the one run with any" if len(figs) == 1 else f"the {len(figs)} runs with any"
        if len(figs) > 1:
            some = ("every one of " if shallow == len(figs) else f"{shallow} of ") + some
        text += f" Its losses of separation are at most {depth(deepest)} deep" + (
            f"; in {some}, no deeper than the {EQ32_M:.0f} m that eq. 32 allows between the "
            "samples of a 10 s layer that keeps δ at its samples only (`separation samples`; "
            "`separation on` keeps eq. 34's margin there, widened by the arcs' bow: such a dip "
            "is an elastic solve's)."
            if shallow
            else "."
        )
    return text


def labels(cases: Sequence[Case]) -> str:
    """The cases as the page names them; phase III's seeds by density."""
    if not all(c.family == "phase3" for c in cases):
        return _cases_text([c.label for c in cases])
    by_n: dict[int, list[int | None]] = {}
    for c in cases:
        by_n.setdefault(c.n, []).append(c.seed)
    words = [f"{n} aircraft (seed{'s' if len(s) > 1 else ''} {_seeds(s)})" for n, s in by_n.items()]
    return _cases_text(words)


def not_run(book: Book, controllers: Sequence[str]) -> list[str]:
    """What of the whole plan traffic.json holds no run of, per family."""
    out = []
    for family in FAMILIES:
        missing: dict[int, list[Case]] = {}
        partial = []
        for case in plan([family]):
            have = [c for c in CONTROLLERS if book.run(case.key, c) is not None]
            if not have:
                missing.setdefault(case.n, []).append(case)
            elif len(have) < len(CONTROLLERS):
                partial.append(f"{case.label} ({', '.join(sorted(set(CONTROLLERS) - set(have)))})")
        words = []
        for n, cases in missing.items():
            if family == "phase3":
                seeds = [c.seed for c in cases]
                words.append(f"{n} aircraft seeds {_seeds(seeds)}")
            else:
                words += [c.label for c in cases]
        if len(missing) and not partial and sum(map(len, missing.values())) == len(plan([family])):
            out.append(f"{FAMILY_TITLES[family].split(':')[0]}: not run")
        elif words or partial:
            out.append(
                f"{FAMILY_TITLES[family].split(':')[0]}: "
                + "; ".join(
                    ([f"not run: {_cases_text(words)}"] if words else [])
                    + ([f"not by every controller: {_cases_text(partial)}"] if partial else [])
                )
            )
    return out


def _seeds(seeds: Sequence[int | None]) -> str:
    """Runs of three or more consecutive seeds as A–B: 1, 3–6, 9."""
    s = sorted(x for x in seeds if x is not None)
    groups: list[list[int]] = []
    for x in s:
        if groups and x == groups[-1][-1] + 1:
            groups[-1].append(x)
        else:
            groups.append([x])
    return ", ".join(f"{g[0]}–{g[-1]}" if len(g) > 2 else ", ".join(map(str, g)) for g in groups)


# --- the plots ---------------------------------------------------------------------------------


def plot_family(book: Book, family: str, controllers: Sequence[str], path: Path) -> None:
    """Four panels against the family's variable, one mark per run and controller: closest
    approach over δ (with δ and 1.1 δ), extra path as a share of the direct flights, losses of
    separation, compute per aircraft per simulated minute. Phase III: each seed a mark, the
    seeds' median joined."""
    from matplotlib.figure import Figure

    from atcctl.report.plot.figure import DPI, colour

    cases = book.family(family)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    xs = sorted({c.x for c in cases})
    position = {x: i for i, x in enumerate(xs)}
    width = 0.6 / max(1, len(controllers))

    def value(f: Figures, k: int) -> float:
        return [
            f.closest_delta,
            100 * f.extra_share,
            float(f.los),
            f.compute_ms,
        ][k]

    titles = [
        "closest approach (δ = 5 nm)",
        "extra path (% of the direct flights)",
        "loss-of-separation intervals",
        "compute per aircraft per simulated minute (CPU, ms)",
    ]
    for k, ax in enumerate(axes):
        plotted: list[float] = []
        for j, c in enumerate(controllers):
            offset = (j - (len(controllers) - 1) / 2) * width
            points: list[tuple[float, float, float, Run]] = []
            for case in cases:
                run = book.run(case.key, c)
                if run is not None and (f := run.figures) is not None:
                    points.append((position[case.x] + offset, value(f, k), case.x, run))
            if not points:
                continue
            plotted += [p[1] for p in points]
            hollow = [p for p in points if not p[3].complete]
            whole = sorted((p for p in points if p[3].complete), key=lambda p: p[0])
            xs_line, ys_line = [p[0] for p in whole], [p[1] for p in whole]
            if family == "phase2" and whole and whole[0][2] == 0:  # the overtake: no line to 15°
                xs_line.insert(1, math.nan)
                ys_line.insert(1, math.nan)
            ax.plot(
                xs_line,
                ys_line,
                "o" if family == "phase3" else "o-",
                color=colour(j),
                markersize=4 if family == "phase3" else 5,
                alpha=0.6 if family == "phase3" else 1.0,
                label=c,
            )
            if hollow:
                ax.plot(
                    [p[0] for p in hollow],
                    [p[1] for p in hollow],
                    "^",
                    color=colour(j),
                    markerfacecolor="none",
                    label=f"{c}: stopped (so far)",
                )
            if family == "phase3":
                medians = [
                    (position[x] + offset, _median([p[1] for p in points if p[2] == x]))
                    for x in xs
                    if any(p[2] == x for p in points)
                ]
                ax.plot([m[0] for m in medians], [m[1] for m in medians], "-", color=colour(j))
        ax.set_title(titles[k])
        if k == 3 and any(v > 0 for v in plotted):
            ax.set_yscale("log")
        if k == 2 and max(plotted, default=0.0) > 10:  # none's hundreds beside a few
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xticks(range(len(xs)), [_tick(family, x) for x in xs])
        ax.grid(True, alpha=0.3)
    axes[0].axhline(1.0, color="0.3", linewidth=0.8)
    axes[0].axhline(TIGHT, color="0.3", linewidth=0.8, linestyle="--")
    axes[0].set_ylabel("closest / δ (solid δ, dashed 1.1 δ)")
    axes[2].set_ylim(bottom=-0.5)
    label = {"phase2": "relative angle (deg)", "circles": "aircraft", "phase3": "aircraft"}
    for ax in axes:
        ax.set_xlabel(label[family])
    axes[0].legend(fontsize=8)
    fig.suptitle(FAMILY_TITLES[family] + " (head_on.atc's layers)")
    fig.savefig(path, dpi=DPI)


def _tick(family: str, x: float) -> str:
    if family == "phase2" and x == 0:
        return "over-\ntake"
    return f"{x:g}"


# --- the page's section -------------------------------------------------------------------------


def section(
    book: Book, controllers: Sequence[str], images: dict[str, str], about: Any
) -> list[str]:
    """The page's section, without its heading."""
    commits = sorted({r.commit for r in book.runs if r.commit}) or [about["commit"]]
    dates = sorted({r.date for r in book.runs if r.date}) or [about["date"]]
    when = dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}"
    wall = sum(r.wall_s for r in book.runs if not math.isnan(r.wall_s))
    lines = [
        "The issue's experiment plan (`python benchmarks/traffic.py`; its docstring says how each "
        "case is made): phase II, two aircraft at 200 m/s meeting after 10 min at relative "
        "angles 15° to 180° in 15° steps, and an overtake at 180 and 220 m/s; circle problems "
        "of 2 to 16 aircraft on a 60 km circle; phase III, random traffic of 5 to 40 aircraft "
        "through an 80 km sector, entering over 10 minutes, 10 seeds each. Every case is a file "
        f"of its own (`{about['files']}`) written with the generator blocks and "
        "examples/head_on.atc's layers and controllers; none and mvp are the built-in ones "
        "within blc's bounds (±0.5 deg/s at a fixed 200 m/s). Each run is one `atcctl run "
        "--workers 1` in a process of its own, stopped when over its budget. LoS counts every "
        "interval below δ = 5 nm on the continuous path, however shallow (deepest: δ less the "
        "closest distance in it); extra path is summed over the aircraft that arrived, as a "
        "share of their direct flights; *vs MVP* is that sum over MVP's on the aircraft that "
        "arrived in both; compute is the CPU time of the solving thread per aircraft per "
        "simulated minute; max solve / period the longest solve's CPU time over its period "
        "(worst layer). The Done-when, judged for blc-sep and sl-ac: phase II and circles, no "
        "LoS, every aircraft arrived, closest approach at most 1.1 δ, extra path no more than "
        "MVP's (to 1 m); phase III, no LoS and every aircraft arrived. Measured at "
        f"{'commit' if len(commits) == 1 else 'commits'} {', '.join(commits)}, {when}, "
        f"{about['machine']}; the {len(book.runs)} runs took {wall:.0f} s of wall time in all.",
        "",
        *summary(book, controllers),
    ]
    rest = not_run(book, controllers)
    if rest:
        lines += ["", "Not run here (the time this machine had): " + "; ".join(rest) + "."]
    for family in FAMILIES:
        if not book.family(family) or not any(
            book.run(c.key, x) for c in book.family(family) for x in controllers
        ):
            continue
        lines += ["", f"### {FAMILY_TITLES[family]}", ""]
        lines += [f"- {sentence(book, family, c)}" for c in JUDGED if c in controllers]
        lines += ["", *book.table(family, controllers)]
        if family in images:
            lines += ["", f"![{FAMILY_TITLES[family]}]({images[family]})"]
    return lines


def splice(page: Path, title: str, lines: Sequence[str]) -> None:
    """Replace the section ``## title`` of ``page`` (up to the next ``## ``) with ``lines``, or
    add it at the end."""
    text = page.read_text(encoding="utf-8").splitlines() if page.is_file() else []
    head = f"## {title}"
    block = [head, "", *lines, ""]
    if head in text:
        start = text.index(head)
        end = next((i for i in range(start + 1, len(text)) if text[i].startswith("## ")), len(text))
        text[start:end] = block
    else:
        while text and not text[-1].strip():
            text.pop()
        text += ["", *block] if text else block
    page.write_text("\n".join(text).rstrip("\n") + "\n", encoding="utf-8")


# --- the whole plan ------------------------------------------------------------------------------

ABOUT = ("commit", "date", "machine", "seconds", "files")


def load(path: Path) -> tuple[Book, dict[str, Any]]:
    document = json.loads(path.read_text(encoding="utf-8"))
    cases = {c["key"]: Case.from_json(c) for c in document["cases"]}
    written = {c["key"]: dict(c.get("written", {})) for c in document["cases"]}
    book = Book(cases, written, [Run.from_json(r) for r in document["runs"]])
    return book, {key: document.get(key) for key in ABOUT}


def save(book: Book, about: dict[str, Any], path: Path) -> None:
    """traffic.json: every case in the plan's order and its runs in the controllers' order."""
    order = {c.key: i for i, c in enumerate(plan())}
    keys = sorted(book.cases, key=lambda k: order.get(k, len(order)))
    runs = sorted(
        book.runs,
        key=lambda r: (order.get(r.case, len(order)), _index(CONTROLLERS, r.controller)),
    )
    document = {
        **about,
        "controllers": list(CONTROLLERS),
        "judged": list(JUDGED),
        "separation_m": SEPARATION_M,
        "cases": [book.cases[k].to_json() | {"written": book.written.get(k, {})} for k in keys],
        "runs": [r.to_json() for r in runs],
    }
    text = json.dumps(jsonable(document), indent=1, allow_nan=False)
    partial = path.with_suffix(".json.partial")
    partial.write_text(text + "\n", encoding="utf-8")
    partial.replace(path)


def _index(items: Sequence[str], item: str) -> int:
    return items.index(item) if item in items else len(items)


def write_page(book: Book, about: dict[str, Any], out: Path) -> Path:
    """``out``/traffic.md and one plot per family run; spliced into examples/RESULTS.md when
    ``out`` is examples/results."""
    # the plan's order, whatever order the runs were made in
    order = {c.key: i for i, c in enumerate(plan())}
    book.cases = dict(sorted(book.cases.items(), key=lambda kv: order.get(kv[0], len(order))))
    controllers = [c for c in CONTROLLERS if any(r.controller == c for r in book.runs)]
    images = {}
    for family in FAMILIES:
        if any(book.cases[r.case].family == family for r in book.runs if r.case in book.cases):
            png = out / f"traffic-{family}.png"
            plot_family(book, family, controllers, png)
            images[family] = os.path.relpath(png, EXAMPLES)
    lines = section(book, controllers, images, about)
    md = out / "traffic.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if out.resolve() == RESULTS.resolve():
        splice(PAGE, TITLE, lines)
    return md


def seed_list(text: str) -> int | list[int]:
    """``--seeds``: a count (seeds 0 to N − 1), a range A-B (inclusive) or a list A,B,…"""
    try:
        if "-" in text:
            first, last = (int(x) for x in text.split("-"))
            return list(range(first, last + 1))
        if "," in text:
            return [int(x) for x in text.split(",") if x.strip()]
        count = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N, A-B or A,B,…, found {text!r}") from None
    if count < 1:
        raise argparse.ArgumentTypeError("a count of seeds is at least 1 (seed 0 alone: 0-0)")
    return count


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=FAMILIES, help="these families (default all)")
    parser.add_argument(
        "--max-n", type=int, default=max(DENSITIES), help="circles and phase III up to this many"
    )
    parser.add_argument(
        "--min-n", type=int, default=2, help="circles and phase III from this many (default 2)"
    )
    parser.add_argument(
        "--seeds",
        type=seed_list,
        default=SEEDS,
        help="phase III seeds: N for 0 to N-1 (default %(default)s), or A-B, or A,B,…",
    )
    parser.add_argument(
        "--controllers", default=",".join(CONTROLLERS), help="comma-separated (default %(default)s)"
    )
    parser.add_argument(
        "--budget", type=float, default=BUDGET_S, help="seconds per run (default %(default)g)"
    )
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="where everything goes (default examples/results)"
    )
    parser.add_argument("--json", type=Path, help="the JSON document (default OUT/traffic.json)")
    parser.add_argument("--fresh", action="store_true", help="forget the runs of the JSON")
    parser.add_argument(
        "--render", action="store_true", help="only rewrite the page and the plots from the JSON"
    )
    args = parser.parse_args(argv)
    out: Path = args.out
    document: Path = args.json or out / "traffic.json"
    if args.render:
        book, stored = load(document)
        md = write_page(book, stored, out)
        print(f"[traffic] wrote {md} and the plots from {document}")
        return 0
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not controllers or set(controllers) - set(CONTROLLERS):
        parser.error(f"--controllers: choose from {', '.join(CONTROLLERS)}")
    files = out / "traffic"
    files.mkdir(parents=True, exist_ok=True)
    book = load(document)[0] if document.is_file() and not args.fresh else Book({}, {}, [])
    commit = describe(ROOT, ("atcctl", "benchmarks/traffic.py", "benchmarks/spawn.py"))
    about: dict[str, Any] = {
        "commit": commit,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()})",
        "seconds": 0.0,
        "files": str(
            files.resolve().relative_to(ROOT) if files.resolve().is_relative_to(ROOT) else files
        ),
    }
    cases = plan(args.only or FAMILIES, args.max_n, args.seeds, args.min_n)
    started = time.perf_counter()
    print(" | ".join(COLUMNS), flush=True)
    try:
        for k, case in enumerate(cases, 1):
            written = write_case(case, files)
            book.cases[case.key] = case
            book.written[case.key] = {
                "file": str(written.path),
                "duration_min": written.duration_min,
                "conflicts": written.conflicts,
                "lint": list(written.warnings),
            }
            for c in controllers:
                print(
                    f"[traffic] {case.family} {case.label} ({k}/{len(cases)}), {c} …",
                    file=sys.stderr,
                    flush=True,
                )
                run = Run(case.key, c, case.n, written.path, files / f"{case.key}.{c}.mcap")
                run.commit, run.date = commit, time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
                run_case(run, args.budget)
                if run.status == "interrupted":
                    raise KeyboardInterrupt
                book.runs = [r for r in book.runs if (r.case, r.controller) != (case.key, c)] + [
                    run
                ]
                print(" | ".join(book.row(run)), flush=True)
            about["seconds"] = time.perf_counter() - started
            save(book, about, document)
    except KeyboardInterrupt:
        print("[traffic] interrupted: writing what ran", file=sys.stderr, flush=True)
    about["seconds"] = time.perf_counter() - started
    save(book, about, document)
    write_page(book, about, out)
    for family in FAMILIES:
        if any(book.cases[r.case].family == family for r in book.runs):
            print(f"{FAMILY_TITLES[family]}:")
            for c in JUDGED:
                if c in controllers:
                    print(f"  {sentence(book, family, c)}")
    print(f"[traffic] wrote {document} and the page's section in {about['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
