"""The saving curve (issue 12, item 7): BLC's compute against SL-AC's on generated crossing
traffic of 1 to 100 aircraft, with eq. 29's reduction beside the thesis's 85–98 %. Run by hand:

    python benchmarks/saving.py                    # 1, 2, 5, 10, 20, 50, 100 aircraft
    python benchmarks/saving.py --max-n 5          # 1, 2 and 5 (a few minutes)
    python benchmarks/saving.py --controllers blc,sl-ac --budget 600 --out runs/saving
    python benchmarks/saving.py --render           # saving.md and .png again from saving.json

**Traffic.** :func:`crossing_traffic` draws ``n`` aircraft on the boundary of a square sector,
each flying straight for a point on the opposite side, seeded (``--seed``; the same seed and
``n`` give the same file). The sector's side is 300 km up to 20 aircraft and grows with √n
beyond, so that the number of aircraft per area stays that of 20 in 300 km × 300 km (one per
4,500 km²; 100 aircraft get 671 km): more aircraft mean denser traffic only up to 20, then more
of it. Entry points are at least the separation minimum (5 nm) apart, and so are exits; a draw
that is closer is drawn again. The speed is drawn from the layers' speed range, which for the
head-on example's layers is 200 m/s exactly (``accel 0``). Every aircraft starts at t = 0, so
two neighbours can start 5 nm apart converging: a loss of separation no controller can avoid
is possible, and falls on all of them alike. The run lasts until every aircraft has arrived, at
most 1.25 times the longest straight flight plus 5 min.

**Controllers.** The layers and controllers of examples/head_on.atc, unchanged (:data:`LAYERS`):
``blc`` (the decentralised local layer of scenario 7: each aircraft's local problem alone),
``blc-sep`` (scenario 8: the local layer keeps separation, and so plans all aircraft together)
and ``sl-ac`` (the global layer at the local period with the global look-ahead, N = 24).

**Runs.** Each point is the written file run as ``atcctl run FILE --controller C --json --out
LOG`` in a process of its own (this checkout's code), so that it can be stopped: a point still
running after ``--budget`` seconds is asked to stop (Ctrl-C: it closes its log and prints the
figures of what ran) and reported as over budget, with how far it got; its compute is then a
lower bound, and eq. 29 against it a bound too. Progress goes to stderr, the table to stdout as
the points finish; ``--out DIR`` gets the traffic files, the logs, ``saving.json`` (every
point), ``saving.png`` (the curve) and ``saving.md`` (the section that benchmarks/results.py
puts into examples/RESULTS.md when it is in examples/results/, the default).

Compute is CPU time of the solving thread (as ``compare``'s eq. 29): steadier on this shared
machine than wall time, but a run of a second still moves by tens of percent, so a point that
ran in under a minute is run ``--repeat`` times (3) and its compute is the median, as ``compare
--repeat`` takes it. The points run one after the other.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from checkout import describe
from spawn import run_atcctl

from atcctl.io.jsonenc import jsonable
from atcctl.model.comparison import add_reductions, merge_repeats, reduction
from atcctl.model.results import ResultDocument, RunMetrics

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
RESULTS = EXAMPLES / "results"

COUNTS = (1, 2, 5, 10, 20, 50, 100)
CONTROLLERS = ("blc", "blc-sep", "sl-ac")
REFERENCE = "sl-ac"
THESIS_BAND = (0.85, 0.98)  # eq. 29 in the thesis's scenarios 1-6 (85 % to 98 %)
SEED = 12
BUDGET_S = 900.0
REPEATS = 3  # a point that ran to the end in less than REPEAT_BELOW_S runs this often: medians
REPEAT_BELOW_S = 60.0
NOISE = 0.2  # run-to-run spread of eq. 29 on this machine (benchmarks/results.py's, measured)

KM = 1000.0
SEPARATION_M = 5 * 1852.0  # the scenario's δ, written `5 nm` in the files
SPEED_MS = (200.0, 200.0)  # the range of head_on.atc's layers: `speed 200 m/s`, `accel 0 m/s2`
STEP_S = 5  # head_on.atc's plant step
SIDE_M = 300 * KM  # the sector's side up to DENSE_AT aircraft
DENSE_AT = 20  # from here on the side grows with √n: the same aircraft per area
DRAWS = 10_000  # draws of one aircraft's entry and exit before the sector is called too full

# examples/head_on.atc's layers and controllers, unchanged (sl-ac is defined, not derived: a
# file with two bi-level controllers derives nothing)
LAYERS = """\
layer rough {
    period 30 s;  horizon 8
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
    separation on
}
layer detailed extends rough {
    period 10 s;  horizon 6
    separation off
}
layer detailed_sep extends detailed { separation on }
layer accurate extends rough { period 10 s;  horizon 24 }

controller blc      { global rough  local detailed      setpoints { count 2  radius 2 km } }
controller blc-sep  { global rough  local detailed_sep  setpoints { count 2  radius 2 km } }
controller sl-ac    { layer accurate }
"""


# --- the traffic -------------------------------------------------------------------------------


def sector_side_m(n: int) -> float:
    """300 km up to :data:`DENSE_AT` aircraft, then growing with √n (constant aircraft per
    area), in whole km."""
    return KM * round(SIDE_M / KM * max(1.0, math.sqrt(n / DENSE_AT)))


@dataclass(frozen=True)
class Flight:
    name: str
    entry: tuple[float, float]  # m, on the sector's boundary
    exit: tuple[float, float]  # m, on the opposite side: the destination
    speed_ms: float

    @property
    def heading_deg(self) -> float:
        """Toward the exit, clockwise from north."""
        dx, dy = self.exit[0] - self.entry[0], self.exit[1] - self.entry[1]
        return math.degrees(math.atan2(dx, dy)) % 360.0

    @property
    def length_m(self) -> float:
        return math.dist(self.entry, self.exit)


@dataclass(frozen=True)
class Traffic:
    n: int
    seed: int
    side_m: float
    spacing_m: float
    flights: tuple[Flight, ...]

    @property
    def duration_s(self) -> int:
        """Until all have arrived, at most 1.25 × the longest straight flight + 5 min, in whole
        minutes."""
        longest = max(f.length_m / f.speed_ms for f in self.flights)
        return 60 * math.ceil((1.25 * longest + 300.0) / 60.0)

    def source(self) -> str:
        """The traffic as an .atc file, with :data:`LAYERS`."""
        lines = [
            f"# Generated by benchmarks/saving.py (crossing_traffic(n={self.n}, "
            f"seed={self.seed})): do not edit, regenerate.",
            f"# {self.n} aircraft enter a {self.side_m / KM:.0f} km square sector at t = 0 and "
            "fly to a point on the opposite side;",
            f"# entries and exits at least {self.spacing_m / KM:.2f} km apart. The layers and "
            "controllers are examples/head_on.atc's.",
            "",
            f'scenario "Crossing traffic: {self.n} aircraft, seed {self.seed}" {{',
            f"    duration    {self.duration_s // 60} min",
            f"    step        {STEP_S} s",
            "    separation  5 nm",
            "}",
            "",
        ]
        width = len(str(self.n))
        for f in self.flights:
            lines.append(
                f"aircraft {f.name:<{width + 1}} {{ position ({f.entry[0] / KM:.3f}, "
                f"{f.entry[1] / KM:.3f}) km  heading {f.heading_deg:.4f} deg  speed "
                f"{f.speed_ms:g} m/s  destination ({f.exit[0] / KM:.3f}, {f.exit[1] / KM:.3f}) "
                "km }"
            )
        return "\n".join([*lines, "", LAYERS])


def _on_side(side: int, t: float, length: float) -> tuple[float, float]:
    """The point at ``t`` along side 0 (south), 1 (north), 2 (west) or 3 (east), rounded to the
    metre as the file writes it."""
    x, y = [(t, 0.0), (t, length), (0.0, t), (length, t)][side]
    return round(x), round(y)


def _clear(point: tuple[float, float], others: Sequence[tuple[float, float]], gap: float) -> bool:
    return all(math.dist(point, q) >= gap for q in others)


def crossing_traffic(
    n: int,
    seed: int = SEED,
    side_m: float | None = None,
    spacing_m: float = SEPARATION_M,
    speed_ms: tuple[float, float] = SPEED_MS,
) -> Traffic:
    """``n`` aircraft entering a square sector (side :func:`sector_side_m` unless given) at
    uniformly drawn points of its boundary, each bound for a uniformly drawn point of the
    opposite side, at a speed drawn from ``speed_ms``. Entries, and exits, are at least
    ``spacing_m`` apart: an aircraft whose draw is closer to one drawn before is drawn again.
    The same (n, seed) give the same traffic. Raises ValueError when the sector is too full."""
    if n < 1:
        raise ValueError(f"crossing traffic needs at least one aircraft, found {n}")
    side = sector_side_m(n) if side_m is None else side_m
    rng = np.random.default_rng([seed, n])
    opposite = (1, 0, 3, 2)
    flights: list[Flight] = []
    for k in range(n):
        for _ in range(DRAWS):
            s = int(rng.integers(4))
            entry = _on_side(s, float(rng.uniform(0.0, side)), side)
            exit_ = _on_side(opposite[s], float(rng.uniform(0.0, side)), side)
            speed = float(rng.uniform(*speed_ms))
            if _clear(entry, [f.entry for f in flights], spacing_m) and _clear(
                exit_, [f.exit for f in flights], spacing_m
            ):
                break
        else:
            raise ValueError(
                f"no room for aircraft {k + 1} of {n} in a {side / KM:.0f} km sector with "
                f"{spacing_m / KM:.2f} km between entries after {DRAWS} draws"
            )
        flights.append(Flight(f"A{k + 1:0{len(str(n))}d}", entry, exit_, speed))
    return Traffic(n, seed, side, spacing_m, tuple(flights))


# --- one point: a file run by one controller, in a process of its own ---------------------------


@dataclass
class Point:
    n: int
    controller: str
    file: Path
    log: Path
    status: str = "not run"  # ok, over budget, failed, interrupted
    wall_s: float = math.nan  # the process's, start to end (the repeats' sum)
    budget_s: float = math.inf
    result: ResultDocument | None = None  # None when the run printed nothing
    message: str = ""
    repeats: int = 1  # runs whose median ``result.compute`` is (ResultDocument.compute_runs)
    reduction: float | None = None  # eq. 29 on CPU time, against SL-AC at the same n
    bound: str | None = None  # ">" or "<" when ``reduction`` is only a bound (a run stopped)

    @property
    def complete(self) -> bool:
        return self.status == "ok" and self.result is not None and not self.result.interrupted

    @property
    def cpu_s(self) -> float:
        return math.nan if self.result is None else self.result.compute.cpu_total_s

    def command(self) -> str:
        return f"atcctl run {self.file} --controller {self.controller}"

    def to_json(self) -> dict[str, Any]:
        r = self.result
        return {
            "n": self.n,
            "controller": self.controller,
            "status": self.status,
            "message": self.message,
            "file": str(self.file),
            "log": str(self.log),
            "command": self.command(),
            "wall_s": self.wall_s,
            "repeats": self.repeats,
            "budget_s": self.budget_s,
            "reduction_vs_sl_ac": self.reduction,
            "reduction_bound": self.bound,
            "figures": None if r is None else figures(r),
            "result": None if r is None else r.to_json(),
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Point:
        """A point as :meth:`to_json` wrote it (``figures`` is derived, and not read)."""
        file = Path(doc["file"])
        result = doc.get("result")

        def number(key: str, missing: float) -> float:
            value = doc.get(key)
            return missing if value is None else float(value)

        return cls(
            n=int(doc["n"]),
            controller=str(doc["controller"]),
            file=file,
            log=Path(doc.get("log") or file.with_suffix(f".{doc['controller']}.mcap")),
            status=str(doc["status"]),
            wall_s=number("wall_s", math.nan),
            budget_s=number("budget_s", math.inf),
            result=None if result is None else ResultDocument.from_json(result),
            message=str(doc.get("message", "")),
            repeats=int(doc.get("repeats", 1)),
            reduction=None
            if doc.get("reduction_vs_sl_ac") is None
            else number("reduction_vs_sl_ac", math.nan),
            bound=doc.get("reduction_bound"),
        )


def figures(doc: ResultDocument) -> dict[str, Any]:
    """What the curve reports of one run."""
    c = doc.compute
    return {
        "simulated_s": doc.metrics.simulated_s,
        "cpu_total_s": c.cpu_total_s,
        "wall_total_s": c.total_s,
        "solves": c.solves,
        "layers": [
            {
                "layer": x.layer,
                "role": x.role,
                "period_s": x.period_s,
                "max_solve_s": x.max_s,
                "max_over_period": x.realtime_margin,
                "cpu_max_over_period": x.cpu_max_s / x.period_s,
            }
            for x in c.layers
        ],
        "los": len(doc.metrics.los_events),
        "closest_m": doc.metrics.min_separation_m,
        "arrived": arrived(doc),
        "aircraft": len(doc.metrics.aircraft),
    }


def arrived(doc: ResultDocument) -> int:
    return sum(a.arrival_time_s is not None for a in doc.metrics.aircraft)


def run_point(point: Point, budget_s: float) -> Point:
    """Run ``point`` in a process of its own (benchmarks/spawn.py); after ``budget_s`` it is
    asked to stop. Raises KeyboardInterrupt, once the point is filled in, on Ctrl-C."""
    point.budget_s = budget_s
    outcome = run_atcctl(point.file, point.controller, point.log, budget_s)
    point.status, point.wall_s = outcome.status, outcome.wall_s
    point.result, point.message = outcome.result, outcome.message
    if outcome.status == "interrupted":
        raise KeyboardInterrupt
    return point


def run_repeats(point: Point, budget_s: float, repeats: int) -> Point:
    """``point``, and when it ran to the end in less than :data:`REPEAT_BELOW_S`, again up to
    ``repeats`` runs in all (logs ``.rK``): its compute is then the runs' median, as ``compare
    --repeat`` takes it. The runs are deterministic; that they flew alike is checked."""
    run_point(point, budget_s)
    if repeats < 2 or not point.complete or point.wall_s >= REPEAT_BELOW_S:
        return point
    assert point.result is not None
    docs = [point.result]
    for k in range(2, repeats + 1):
        again = Point(point.n, point.controller, point.file, point.log.with_suffix(f".r{k}.mcap"))
        run_point(again, budget_s)
        point.wall_s += again.wall_s
        if not again.complete or again.result is None:
            point.message = f"repeat {k}: {again.status} {again.message}".strip()
            break
        docs.append(again.result)
    point.result, point.repeats = merge_repeats(docs), len(docs)
    if not point.result.repeats_identical:
        point.message = "the repeats did not fly alike (they should: please report it)"
    return point


def add_point_reductions(points: Sequence[Point]) -> None:
    """Eq. 29 on CPU time for the points of one ``n``, against its SL-AC point: exact when both
    ran to the end; a bound when one was stopped (its compute so far is less than a whole
    run's): SL-AC stopped, the reduction is above; the other stopped, below."""
    base = next((p for p in points if p.controller == REFERENCE), None)
    if base is None or base.result is None:
        return
    done = [p for p in points if p.complete]
    if base.complete:
        exact = {r.controller: r for r in add_reductions([p.result for p in done if p.result])}
        for p in done:
            p.reduction = exact[p.controller].reduction_vs_sl_ac
    for p in points:
        if p is base or p.result is None or (p.complete and base.complete):
            continue
        if p.complete and not base.complete:
            p.reduction, p.bound = reduction(base.cpu_s, p.cpu_s), ">"
        elif base.complete:
            p.reduction, p.bound = reduction(base.cpu_s, p.cpu_s), "<"


# --- the table ---------------------------------------------------------------------------------

COLUMNS = (
    "aircraft",
    "sector",
    "controller",
    "status",
    "CPU total",
    "wall compute",
    "max solve / period",
    "LoS",
    "closest",
    "arrived",
    "eq. 29 (CPU)",
    "wall (all runs)",
)


def percent(value: float | None, bound: str | None = None) -> str:
    if value is None or math.isnan(value):
        return "—"
    return f"{bound + ' ' if bound else ''}{100 * value:.0f} %"


def seconds(value: float) -> str:
    return f"{value:.1f} s" if value < 10 else f"{value:.0f} s"


def ratio(value: float) -> str:
    """A solve's share of its period: two significant digits below 10 %."""
    if math.isnan(value):
        return "—"
    return f"{100 * value:.2g} %" if value < 0.1 else f"{100 * value:.0f} %"


def _range(doc: ResultDocument) -> str:
    """The repeats' range of CPU total, when repeated."""
    spread = doc.spread(lambda c: c.cpu_total_s)
    return "" if spread is None else f" ({spread[0]:.2f}–{spread[1]:.2f})"


def row(p: Point) -> list[str]:
    side = f"{sector_side_m(p.n) / KM:.0f} km"
    status = p.status
    if p.status == "over budget":
        status = f"over budget (> {p.budget_s:.0f} s)"
    r = p.result
    if r is None:
        return [str(p.n), side, p.controller, status, *["—"] * 7, seconds(p.wall_s)]
    if r.interrupted:
        status += f", stopped at {r.metrics.simulated_s:.0f} s"
    if p.repeats > 1:
        status += f", median of {p.repeats}"
    ratios = " · ".join(f"{x.layer} {ratio(x.cpu_realtime_margin)}" for x in r.compute.layers)
    closest = r.metrics.min_separation_m
    more = "≥ " if not p.complete else ""  # compute so far: less than a whole run's
    return [
        str(p.n),
        side,
        p.controller,
        status,
        f"{more}{r.compute.cpu_total_s:.2f} s{_range(r)}",
        f"{more}{r.compute.total_s:.2f} s",
        ratios,
        str(len(r.metrics.los_events)),
        "—" if closest is None else f"{closest / KM:.2f} km",
        f"{arrived(r)}/{len(r.metrics.aircraft)}",
        percent(p.reduction, p.bound),
        seconds(p.wall_s),
    ]


def markdown_table(points: Sequence[Point]) -> list[str]:
    return [
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
        *("| " + " | ".join(row(p)) + " |" for p in points),
    ]


# --- the curve and the page's section ----------------------------------------------------------


def plot_curve(points: Sequence[Point], path: Path, controllers: Sequence[str]) -> None:
    """Total CPU compute against aircraft (log-log) per controller, the band where BLC would
    stand with the thesis's 85–98 % below SL-AC; and eq. 29 against aircraft with that band."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    from atcctl.report.plot.figure import DPI, colour

    fig = Figure(figsize=(11, 4.8), layout="constrained")
    left, right = fig.subplots(1, 2)
    base = {p.n: p.cpu_s for p in points if p.controller == REFERENCE and p.complete}
    if base:
        ns = sorted(base)
        t = np.array([base[n] for n in ns])
        left.fill_between(
            ns,
            (1 - THESIS_BAND[1]) * t,
            (1 - THESIS_BAND[0]) * t,
            color="0.85",
            label="thesis: 85–98 % below SL-AC",
        )
    for k, c in enumerate(controllers):
        mine = sorted((p for p in points if p.controller == c), key=lambda p: p.n)
        done = [p for p in mine if p.complete]
        stopped = [p for p in mine if not p.complete and p.result is not None]
        left.plot([p.n for p in done], [p.cpu_s for p in done], "o-", color=colour(k), label=c)
        if stopped:
            left.plot(
                [p.n for p in stopped],
                [p.cpu_s for p in stopped],
                "^",
                color=colour(k),
                markerfacecolor="none",
                label=f"{c}: stopped at the budget (at least)",
            )
        if c != REFERENCE:
            kept = [p for p in mine if p.reduction is not None]
            right.plot(
                [p.n for p in kept if p.bound is None],
                [100 * (p.reduction or 0.0) for p in kept if p.bound is None],
                "o-",
                color=colour(k),
                label=c,
            )
            for p in kept:
                if p.bound is not None:
                    marker = "^" if p.bound == ">" else "v"
                    right.plot(
                        [p.n],
                        [100 * (p.reduction or 0.0)],
                        marker,
                        color=colour(k),
                        markerfacecolor="none",
                    )
    counts = sorted({p.n for p in points}) or [1]
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlim(counts[0] / 1.3, counts[-1] * 1.3)
        ax.set_xticks(counts, [str(n) for n in counts])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("aircraft")
        ax.grid(True, which="both", alpha=0.3)
    left.set_yscale("log")
    if not any(p.cpu_s > 0 for p in points):
        left.set_ylim(0.01, 1.0)
        left.text(0.5, 0.5, "no run printed its figures", transform=left.transAxes, ha="center")
    left.set_ylabel("total solver CPU time (s)")
    left.set_title("compute of a whole run")
    left.legend(fontsize=8, loc="upper left")
    right.axhspan(100 * THESIS_BAND[0], 100 * THESIS_BAND[1], color="0.85", label="thesis")
    right.axhline(0.0, color="0.4", linewidth=0.8)
    right.set_ylabel("eq. 29: reduction of CPU time against SL-AC (%)")
    right.set_title("saving (open: a bound, a run was stopped)")
    found = [100 * p.reduction for p in points if p.reduction is not None]
    if not found:
        right.text(0.5, 0.5, "no eq. 29: SL-AC did not run", transform=right.transAxes, ha="center")
    right.set_ylim(min([-100.0, *found]) - 10, 105)
    right.legend(fontsize=8, loc="lower right")
    fig.suptitle("The saving curve: generated crossing traffic, head_on.atc's layers")
    fig.savefig(path, dpi=DPI)


def _aircraft(ns: Sequence[int]) -> str:
    words = [str(n) for n in ns]
    text = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
    return f"{text} aircraft"


def verdict(points: Sequence[Point], controller: str) -> str:
    """Where ``controller`` is and is not cheaper than SL-AC, how its separation and arrivals
    compare with SL-AC's, from the figures."""
    mine = sorted((p for p in points if p.controller == controller), key=lambda p: p.n)
    if not mine:
        return f"**{controller}**: not run."
    groups: list[tuple[str, list[Point]]] = [
        ("more costly than SL-AC with", []),
        (f"about as costly (within ±{100 * NOISE:.0f} %, the run-to-run noise) with", []),
        ("cheaper, but short of the thesis's band, with", []),
        ("within the thesis's band or above it with", []),
        ("cheaper than SL-AC, which was stopped at the budget (a lower bound), with", []),
        ("stopped at the budget where SL-AC was not (an upper bound), with", []),
    ]
    unknown: list[Point] = []
    for p in mine:
        r = p.reduction
        if r is None:
            unknown.append(p)
        elif p.bound is not None:
            groups[4 if p.bound == ">" else 5][1].append(p)
        else:
            k = 0 if r <= -NOISE else 1 if r < NOISE else 2 if r < THESIS_BAND[0] else 3
            groups[k][1].append(p)
    parts = [
        f"{what} {_aircraft([p.n for p in ps])} "
        f"({', '.join(percent(p.reduction, p.bound) for p in ps)})"
        for what, ps in groups
        if ps
    ]
    if unknown:
        parts.append(
            f"no eq. 29 with {_aircraft([p.n for p in unknown])} (a run that printed "
            "nothing, or no SL-AC there)"
        )
    sentence = f"**{controller}**: " + "; ".join(parts) + "."
    # a win: cheaper beyond the noise (a lower bound counts, an upper bound does not)
    measured = [p for p in mine if p.reduction is not None]
    wins = [p.n for p in measured if (p.reduction or 0.0) >= NOISE and p.bound != "<"]
    if wins and all(p.n in wins for p in measured if p.n >= wins[0]):
        sentence += f" It wins from {wins[0]} aircraft on, of the sizes measured."
    elif measured and not wins:
        sentence += " It does not win beyond the noise at any size measured."
    return sentence + _separation(points, mine)


def _separation(points: Sequence[Point], mine: Sequence[Point]) -> str:
    """Losses of separation and arrivals against SL-AC's at the same sizes (whole runs)."""
    ref = {p.n: p.result for p in points if p.controller == REFERENCE and p.complete}
    clean: list[int] = []
    lost: list[str] = []
    for p in mine:
        base = ref.get(p.n)
        if not p.complete or p.result is None or base is None:
            continue
        m, b = p.result.metrics, base.metrics
        if not (m.los_events or b.los_events):
            clean.append(p.n)
            continue

        def los(x: RunMetrics) -> str:
            closest = "—" if x.min_separation_m is None else f"{x.min_separation_m / KM:.2f} km"
            return f"{len(x.los_events)}, closest {closest}"

        lost.append(f"{p.n} aircraft {los(m)} (SL-AC {los(b)})")
    text = ""
    if clean or lost:
        text = " Loss-of-separation intervals:" + (
            f" none with {_aircraft(clean)}, nor for SL-AC;" if clean else ""
        )
        text += " " + "; ".join(lost) if lost else ""
        text = text.rstrip(";") + "."
    short = [
        f"{arrived(p.result)}/{p.n} with {p.n}"
        for p in mine
        if p.complete and p.result and arrived(p.result) < p.n
    ]
    if short:
        text += " Not every aircraft arrived before the run's end: " + ", ".join(short) + "."
    return text


def realtime(points: Sequence[Point], controllers: Sequence[str]) -> str:
    """Each controller's worst solve over its period (the worst layer) at the largest size it
    ran to the end, and where a run's solve took longer than its period."""
    parts = []
    for c in controllers:
        done = [p for p in points if p.controller == c and p.complete and p.result]
        if not done:
            continue
        last = max(done, key=lambda p: p.n)
        assert last.result is not None
        worst = max((x.cpu_realtime_margin for x in last.result.compute.layers), default=math.nan)
        parts.append(f"{c} {ratio(worst)} at {last.n}")
    late = [
        f"{p.controller} at {p.n}"
        for p in points
        if p.result is not None and any(x.cpu_realtime_margin > 1 for x in p.result.compute.layers)
    ]
    if not parts:
        return ""
    return (
        "Real time, the longest solve over its period (worst layer), at the largest size each "
        "ran to the end: "
        + ", ".join(parts)
        + (
            "; longer than the period (not real time): " + ", ".join(late) + "."
            if late
            else "; no solve took longer than its period."
        )
    )


def section(
    points: Sequence[Point], controllers: Sequence[str], image: str, about: dict[str, Any]
) -> list[str]:
    """The page's section "The saving curve", without its heading."""
    others = [c for c in controllers if c != REFERENCE]
    lines = [
        "BLC against SL-AC on generated crossing traffic (`python benchmarks/saving.py`, "
        f"seed {about['seed']}): n aircraft enter a square sector at t = 0 at points of its "
        "boundary drawn at random, each bound for a point of the opposite side, entries and "
        "exits at least 5 nm apart, all at 200 m/s (the head-on example's layers fix the "
        "speed). The side is 300 km up to 20 aircraft and grows with √n beyond (the same "
        "aircraft per area). The layers and controllers are examples/head_on.atc's: blc's "
        "local layers are decentralised (scenario 7), blc-sep's keep separation and so plan "
        "all aircraft together (scenario 8), SL-AC is N = 24 at 10 s. Each point is one "
        f"`atcctl run` (the traffic files are in `{about['files']}`), stopped when over "
        f"{about['budget_s']:.0f} s; compute is CPU time of the solving thread, eq. 29 on it; "
        "max solve / period is each layer's longest solve (CPU time) over its period, the "
        "real-time margin; LoS counts every interval below 5 nm on the continuous path, however "
        "shallow (closest says how deep); a point's wall time, of all its runs, includes about "
        f"a second of each process's start. A point that ran in under {REPEAT_BELOW_S:.0f} s "
        + (
            f"was run {about['repeats']} times: its compute is the median, with the runs' range. "
            if about["repeats"] != 1
            else "was run once. "
        )
        + f"Measured at commit {about['commit']}, {about['date']}, {about['machine']}; the "
        f"points took {about['seconds']:.0f} s in all.",
        "",
        *markdown_table(points),
        *(
            [
                "",
                f"Not run: {_aircraft(missing)} (`--max-n`; without it, all run).",
            ]
            if (missing := [n for n in COUNTS if n not in {p.n for p in points}])
            else []
        ),
        "",
        f"![The saving curve]({image})",
        "",
        f"Thesis: BLC {100 * THESIS_BAND[0]:.0f}–{100 * THESIS_BAND[1]:.0f} % below SL-AC "
        "(scenarios 1–6, MATLAB fmincon). Here:",
        "",
        *(f"- {verdict(points, c)}" for c in others),
        *(f"- {text}" for text in [realtime(points, controllers)] if text),
    ]
    return lines


# --- the whole curve ---------------------------------------------------------------------------


# what saving.json says of the whole run, beside its points
ABOUT = ("seed", "budget_s", "repeats", "commit", "date", "machine", "seconds", "files")


def write_traffic(n: int, seed: int, directory: Path) -> Path:
    path = directory / f"traffic-{n}.atc"
    path.write_text(crossing_traffic(n, seed).source(), encoding="utf-8")
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--max-n", type=int, default=max(COUNTS), help="up to this many aircraft")
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLERS),
        help="comma-separated (default: %(default)s)",
    )
    parser.add_argument(
        "--budget", type=float, default=BUDGET_S, help="seconds per point (default %(default)g)"
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=REPEATS,
        help=f"runs of a point under {REPEAT_BELOW_S:g} s, for medians (default %(default)s)",
    )
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="where everything goes (default examples/results)"
    )
    parser.add_argument(
        "--render",
        action="store_true",
        help="only rewrite saving.md and saving.png from the --out directory's saving.json",
    )
    args = parser.parse_args(argv)
    if args.render:
        return render(args.out)
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = sorted(set(controllers) - set(CONTROLLERS))
    if unknown or not controllers:
        parser.error(f"--controllers: choose from {', '.join(CONTROLLERS)}")
    # SL-AC first at each n, so that every other point's row has its eq. 29
    order = sorted(controllers, key=lambda c: c != REFERENCE)
    counts = [n for n in COUNTS if n <= args.max_n]
    out: Path = args.out
    files = out / "saving"
    files.mkdir(parents=True, exist_ok=True)
    commit = describe(ROOT, ("atcctl", "benchmarks/saving.py"))
    started = time.perf_counter()
    points: list[Point] = []
    print(" | ".join(COLUMNS), flush=True)
    try:
        for n in counts:
            path = write_traffic(n, args.seed, files)
            at_n = []
            for c in order:
                p = Point(n, c, path, files / f"traffic-{n}.{c}.mcap")
                points.append(p)
                at_n.append(p)
                print(f"[saving] {n} aircraft, {c} …", file=sys.stderr, flush=True)
                run_repeats(p, args.budget, args.repeat)
                add_point_reductions(at_n)
                print(" | ".join(row(p)), flush=True)
    except KeyboardInterrupt:
        print("[saving] interrupted: writing what ran", file=sys.stderr, flush=True)
    seconds = time.perf_counter() - started
    points.sort(key=lambda p: (p.n, controllers.index(p.controller)))
    about = {
        "seed": args.seed,
        "budget_s": args.budget,
        "repeats": args.repeat,
        "commit": commit,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()})",
        "seconds": seconds,
        "files": str(
            files.resolve().relative_to(ROOT) if files.resolve().is_relative_to(ROOT) else files
        ),
    }
    document = {
        **about,
        "counts": counts,
        "controllers": controllers,
        "sectors_km": {str(n): sector_side_m(n) / KM for n in counts},
        "thesis_band": list(THESIS_BAND),
        "points": [p.to_json() for p in points],
    }
    # non-finite figures (a CPU time not measured) as null, as in the log
    text = json.dumps(jsonable(document), indent=1, allow_nan=False)
    (out / "saving.json").write_text(text + "\n", encoding="utf-8")
    write_page(points, controllers, about, out)
    for c in controllers:
        if c != REFERENCE:
            print(verdict(points, c))
    print(f"[saving] wrote {out / 'saving.json'} and the page's section in {seconds:.0f} s")
    return 0


def write_page(
    points: Sequence[Point], controllers: Sequence[str], about: dict[str, Any], out: Path
) -> None:
    """``out``/saving.md, the page's section, and ``out``/saving.png, its picture."""
    png = out / "saving.png"
    fragment = section(points, controllers, os.path.relpath(png, EXAMPLES), about)
    (out / "saving.md").write_text("\n".join(fragment) + "\n", encoding="utf-8")
    plot_curve(points, png, controllers)


def render(out: Path) -> int:
    """The section and the picture again from ``out``/saving.json, running nothing."""
    document = json.loads((out / "saving.json").read_text(encoding="utf-8"))
    points = [Point.from_json(p) for p in document["points"]]
    about = {key: document[key] for key in ABOUT}
    write_page(points, list(document["controllers"]), about, out)
    print(f"[saving] wrote {out / 'saving.md'} and {out / 'saving.png'} from {out / 'saving.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
