"""Re-run every thesis case study and write examples/RESULTS.md: our figures beside the thesis's,
the plots, and per scenario whether the thesis's finding holds here, computed from the runs.

    python benchmarks/results.py            # everything (about two minutes on 2 cores)
    python benchmarks/results.py --only head_on scenario1_static

The page says how long the whole run took, on which machine, and from which commit. The saving
curve's section is benchmarks/saving.py's (examples/results/saving.md), and the experiment plan's
benchmarks/traffic.py's (examples/results/traffic.md), included as they were last written: those
benchmarks run far longer than this page, and say their own commits.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from checkout import describe
from traffic import TITLE as TRAFFIC_TITLE

from atcctl.check import check_file
from atcctl.io.mcap_log import LoggedRun, read_log
from atcctl.lint.common import intrusion_bound
from atcctl.model.comparison import add_reductions
from atcctl.model.grid import parse_axis
from atcctl.model.resolve import derive_controller
from atcctl.model.results import ResultDocument
from atcctl.model.scenario import BiLevel, Scenario
from atcctl.report import plot
from atcctl.report.measures import (
    bow,
    farthest_from_setpoints,
    level_disagreement,
    turn_reversals,
    turning_deg,
    y_at_x,
)
from atcctl.report.sweep_plot import sweep_plot
from atcctl.sim.run import run
from atcctl.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
OUT = EXAMPLES / "results"
PAGE = EXAMPLES / "RESULTS.md"
# run-to-run spread of a run's total compute on this shared machine (measured on wall time;
# eq. 29 is now on CPU time, whose spread is smaller: a conservative bound)
NOISE = 0.2
SWEEP_REPEATS = 3


@dataclass
class Case:
    """One scenario's runs: result documents and logs by controller."""

    name: str
    scenario: Scenario
    docs: dict[str, dict[str, Any]] = field(default_factory=dict)
    logs: dict[str, LoggedRun] = field(default_factory=dict)
    seconds: float = 0.0

    def doc(self, controller: str) -> dict[str, Any]:
        return self.docs[controller]

    def path_km(self, controller: str) -> float:
        return float(sum(a["path_length_m"] for a in self.doc(controller)["aircraft"])) / 1000

    def intrusion_km(self, controller: str) -> float:
        value: float = self.doc(controller)["max_intrusion_m"]
        return value / 1000

    def los(self, controller: str) -> int:
        return len(self.doc(controller)["los_events"])

    def min_sep_km(self, controller: str) -> float:
        value = self.doc(controller)["min_separation_m"]
        return math.inf if value is None else float(value) / 1000


def run_case(name: str, controllers: Sequence[str]) -> Case:
    path = EXAMPLES / f"{name}.atc"
    report = check_file(path)
    assert report.scenario is not None, f"{path} does not compile"
    case = Case(name, report.scenario)
    start = time.perf_counter()
    results: list[ResultDocument] = []
    for c in controllers:
        spec = derive_controller(report.scenario, c)
        assert spec is not None, f"{name}: no controller {c}"
        log = OUT / f"{name}.{c}.mcap"
        outcome = run(report.scenario, spec, log)
        results.append(
            ResultDocument(
                spec.name, spec.derived_from, str(log.relative_to(ROOT)), outcome.metrics
            )
        )
        case.logs[c] = read_log(log)
        print(f"  {name} {c}: {outcome.metrics.compute.total_s:.2f} s compute", flush=True)
    # the page reads the results as the --json document has them
    case.docs = {r.controller: r.to_json() for r in add_reductions(results)}
    case.seconds = time.perf_counter() - start
    return case


def plots(case: Case, controllers: Sequence[str], kinds: Sequence[str]) -> list[str]:
    written = []
    runs = [case.logs[c] for c in controllers]
    makers: dict[str, Callable[..., Any]] = {
        "trajectory": plot.trajectory,
        "clearance": plot.clearance,
        "separation": plot.separation,
        "controls": plot.controls,
        "compute": plot.compute,
    }
    for kind in kinds:
        target = OUT / f"{case.name}.{kind}.png"
        makers[kind](runs, target, list(controllers))
        written.append(target.name)
    return written


# --- the page ----------------------------------------------------------------------------------


@dataclass
class Section:
    title: str
    lines: list[str]


def verdict(holds: bool) -> str:
    return "**holds**" if holds else "**does not hold**"


def reduction_text(case: Case, controller: str = "blc") -> str:
    r = case.doc(controller)["reduction_vs_sl_ac"]
    return "—" if r is None else f"{100 * r:.0f} %"


def compute_table(case: Case, controllers: Sequence[str]) -> list[str]:
    rows = [
        "| controller | largest intrusion | smallest separation | LoS intervals | path | "
        "arrived | solves | compute total | CPU total | max solve | reduction vs SL-AC (CPU) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in controllers:
        d = case.doc(c)
        layers = d["compute"]["layers"]
        arrived = sum(a["arrival_time_s"] is not None for a in d["aircraft"])
        sep = case.min_sep_km(c)
        rows.append(
            f"| {c}{' *' if d['derived'] else ''} | {case.intrusion_km(c):.3f} km | "
            f"{'—' if math.isinf(sep) else f'{sep:.2f} km'} | {case.los(c)} | "
            f"{case.path_km(c):.1f} km | {arrived}/{len(d['aircraft'])} | "
            f"{sum(x['solves'] for x in layers)} | {d['compute']['total_s']:.2f} s | "
            f"{d['compute']['cpu_total_s']:.2f} s | "
            f"{1000 * max(x['max_s'] for x in layers):.1f} ms | {reduction_text(case, c)} |"
        )
    return rows


def images(names: Sequence[str]) -> list[str]:
    return [f"![{n}](results/{n})" for n in names]


def scenario1() -> Section:
    cs = ["blc", "sl-ac", "sl-rc", "sl-dc"]
    case = run_case("scenario1_static", cs)
    bound_60, bound_240 = (
        intrusion_bound(50e3, 250, 60) / 1000,
        intrusion_bound(50e3, 250, 240) / 1000,
    )
    rc = case.intrusion_km("sl-rc")
    holds_rc = bound_60 < rc <= bound_240
    holds_fine = case.intrusion_km("blc") <= bound_60 and case.intrusion_km("sl-ac") <= bound_60
    holds_path = case.path_km("blc") < case.path_km("sl-dc")
    lines = [
        *compute_table(case, cs),
        "",
        f"Eq. 28 (R = 50 km, 250 m/s): {bound_240:.2f} km at 240 s, {bound_60:.2f} km at 60 s "
        "(thesis: 10 km and 0.56 km).",
        "",
        f"- SL-RC cuts into the areas between its 240 s samples: {rc:.2f} km "
        f"({verdict(holds_rc)}: more than the 60 s bound, at most the 240 s one).",
        f"- BLC and SL-AC stay within the 60 s bound: {case.intrusion_km('blc'):.3f} and "
        f"{case.intrusion_km('sl-ac'):.3f} km ({verdict(holds_fine)}).",
        f"- BLC's path is shorter than SL-DC's: {case.path_km('blc'):.1f} against "
        f"{case.path_km('sl-dc'):.1f} km, SL-AC {case.path_km('sl-ac'):.1f} km "
        f"({verdict(holds_path)}).",
        f"- Compute: thesis 85 % less for BLC than SL-AC; here {reduction_text(case)}. "
        + _compute_sentence(case),
        "",
        *images(plots(case, cs, ["trajectory", "clearance", "compute"])),
    ]
    return Section("Scenario 1 — static obstacle avoidance", lines)


def _solve_costs(case: Case) -> str:
    """SL-AC's and BLC's mean solve times and SQP iterations per solve, by layer, from the runs."""

    def layer_text(x: dict[str, Any]) -> str:
        return (
            f"{x['role']} N = {x['horizon']}: {1000 * x['mean_s']:.1f} ms, "
            f"{x['sqp_iterations'] / max(x['solves'], 1):.1f} SQP iterations"
        )

    blc = case.doc("blc")["compute"]["layers"]
    sl_ac = case.doc("sl-ac")["compute"]["layers"]
    return (
        "Mean solve: SL-AC "
        + "; ".join(layer_text(x) for x in sl_ac)
        + " — BLC "
        + "; ".join(layer_text(x) for x in blc)
        + "."
    )


def _compute_sentence(case: Case) -> str:
    r = case.doc("blc")["reduction_vs_sl_ac"]
    if r is not None and r >= NOISE:
        return "BLC is cheaper, as in the thesis, but by less. " + _solve_costs(case)
    if r is not None and r > -NOISE:
        return (
            f"BLC and SL-AC cost about the same: the difference is within this machine's "
            f"run-to-run noise (±{100 * NOISE:.0f} %). " + _solve_costs(case)
        )
    return (
        "BLC is not cheaper here. "
        + _solve_costs(case)
        + " In these closed loops the plant flies the plans undisturbed, so each warm start is "
        "nearly optimal and a solve costs a few ms, mostly fixed overhead, whatever the "
        "horizon: BLC's extra solves are not paid back. The thesis's saving came from MATLAB "
        "fmincon, whose cost grows steeply with the horizon; see the last section for where "
        "the saving does appear with our solver."
    )


def scenario2() -> Section:
    cs = ["blc", "blc-wf", "sl-ac", "sl-rc", "sl-dc"]
    case = run_case("scenario2_weights", cs)
    effort, wf = turn_reversals(case.logs["blc"]), turn_reversals(case.logs["blc-wf"])
    areas = len(case.scenario.forbidden)
    spec = derive_controller(case.scenario, "blc")
    assert isinstance(spec, BiLevel)
    radius, farthest = spec.setpoints.radius_m, farthest_from_setpoints(case.logs["blc"])
    # without oscillation: turn away from an area and back, at most twice per area
    holds = effort <= 2 * areas and farthest <= radius + 1.0
    lines = [
        *compute_table(case, cs),
        "",
        f"- BL-DC with W_f = 0 and effort weights (blc) follows the global plan without "
        f"oscillation: the plant is never more than {farthest / 1000:.2f} km from a setpoint at "
        f"its time (r_s = {radius / 1000:.0f} km), and its applied turn rate reverses {effort} "
        f"times for {areas} areas (at most two each: away and back), against {wf} for the same "
        f"BLC pulling toward the destination (blc-wf) ({verdict(holds)}); total turning "
        f"{turning_deg(case.logs['blc']):.0f}° against {turning_deg(case.logs['blc-wf']):.0f}°.",
        f"- Compute: thesis 98 %; here {reduction_text(case)}. " + _compute_sentence(case),
        "",
        *images(plots(case, ["blc", "blc-wf", "sl-ac"], ["trajectory", "controls"])),
    ]
    return Section("Scenario 2 — different local and global weights", lines)


def scenario3() -> Section:
    cs = ["blc", "blc-feedback", "blc-open", "blc-wide", "blc-open-wide", "sl-ac"]
    case = run_case("scenario3_feedback", cs)
    (wide, wide_asked), (narrow, narrow_asked) = (
        level_disagreement(case.logs["blc-wide"]),
        level_disagreement(case.logs["blc"]),
    )
    periods = len([p for p in case.logs["blc"].plans if p.role == "global"]) - 1
    holds_wide = wide_asked > 0 and wide >= wide_asked / 2 and narrow == 0
    curve_final, curve_next = turning_deg(case.logs["blc-feedback"]), turning_deg(case.logs["blc"])
    # between area1 (passed at about 950 s) and area2 (reached at 2700 s): a straight shortest path
    bow_final, asked_final = bow(case.logs["blc-feedback"], 1_200_000, 2_700_000)
    bow_next, asked_next = bow(case.logs["blc"], 1_200_000, 2_700_000)
    holds_next = bow_next <= asked_next and bow_final > asked_final + 1000.0
    lines = [
        *compute_table(case, cs),
        "",
        f"- Feedback with a wider local speed bound makes the levels disagree: blc-wide's local "
        f"layer flies above the global bound and feeds that state back, so the global plan asks "
        f"to slow down; in {wide} of its {wide_asked} global periods that asked for a speed "
        f"change the local layer did not follow (its mean acceleration over the period less than "
        f"half the planned one, or the other way). With equal bounds (blc) the global plan asked "
        f"in {narrow_asked} of {periods} periods"
        + (f" and was not followed in {narrow}" if narrow_asked else "")
        + f" ({verdict(holds_wide)}; the controls plot shows the global plans' first inputs "
        "dotted against the applied ones).",
        f"- `target next` removes the curvature: between the first two areas, where the shortest "
        f"path is straight (1200–2700 s), blc-feedback (target final) bows "
        f"{bow_final / 1000:.1f} km off the straight line, further than any of its setpoints "
        f"({asked_final / 1000:.1f} km): "
        f"the local layer's own curve. blc (target next) bows {bow_next / 1000:.1f} km, no further "
        f"than its setpoints ({asked_next / 1000:.1f} km): what remains is the global plan's "
        f"rounding, re-planned from the measured state at 300 s samples ({verdict(holds_next)}). "
        f"Total turning {curve_next:.0f}° against {curve_final:.0f}°; paths "
        f"{case.path_km('blc'):.1f} and {case.path_km('blc-feedback'):.1f} km.",
        f"- Compute: thesis > 93 %; here {reduction_text(case)}. " + _compute_sentence(case),
        "",
        *images(plots(case, ["blc", "blc-feedback", "blc-wide"], ["trajectory"])),
        *images(plots(case, ["blc", "blc-wide"], ["controls"])),
    ]
    return Section("Scenario 3 — measurement feedback", lines)


def scenario4() -> Section:
    name = "scenario4_compute"
    path = EXAMPLES / f"{name}.atc"
    start = time.perf_counter()
    # Three sweeps: one run's eq. 29 moves by ±20 % on this shared machine, so the verdict is
    # taken on each point's median reduction over the three.
    sweeps = [
        sweep(
            path.read_text(),
            str(path),
            "blc",
            [parse_axis("rough.period=60,90,120,150,180,300")],
            2,
            OUT,
        )
        for _ in range(SWEEP_REPEATS)
    ]
    result = sweeps[-1]
    seconds = time.perf_counter() - start

    if any(sw.interrupted for sw in sweeps):
        raise SystemExit("scenario 4's sweep was interrupted: the page needs whole sweeps")

    def repeats_of(k: int) -> list[float]:
        """The reductions of grid point k in every sweep (matched by the point's index)."""
        index = result.points[k].point.index
        return [
            doc.reduction_vs_sl_ac
            for sw in sweeps
            for r in sw.points
            if r.point.index == index
            and (doc := r.result) is not None
            and doc.reduction_vs_sl_ac is not None
        ]

    def median_reduction(k: int) -> float:
        values = repeats_of(k)
        return float(np.median(values)) if values else math.nan

    def spread(k: int) -> float:
        """How far the repeats' reductions at point k lie apart: this run's noise there."""
        values = repeats_of(k)
        return float(np.ptp(values)) if values else math.nan

    medians = [median_reduction(k) for k in range(len(result.points))]
    spreads = [spread(k) for k in range(len(result.points))]
    sweep_plot(sweeps, OUT / f"{name}.sweep.png", "Scenario 4: BLC against SL-AC over c_r")
    rows = [
        "| c_r | N_r | N_d | BLC total | global mean / max | local mean / max | reduction "
        f"(median of {SWEEP_REPEATS}) |",
        "|---|---|---|---|---|---|---|",
    ]
    reductions: list[float] = []
    n_r: list[int] = []
    n_d: list[int] = []
    for r in result.points:
        d = r.result
        assert d is not None, r.errors
        by = {x.role: x for x in d.metrics.compute.layers}
        g, loc = by["global"], by["local"]
        red = medians[len(reductions)]
        reductions.append(red)
        n_r.append(g.horizon)
        n_d.append(loc.horizon)
        rows.append(
            f"| {r.point.settings[0][1]} s | {g.horizon} | {loc.horizon} | "
            f"{d.metrics.compute.total_s:.2f} s | {1000 * g.mean_s:.1f} / {1000 * g.max_s:.1f}"
            f" ms | {1000 * loc.mean_s:.1f} / {1000 * loc.max_s:.1f} ms | "
            f"{100 * red:.0f} % |"
        )
    (ref,) = [r.result for r in result.references.values() if r.result is not None]
    layers = ref.metrics.compute.layers
    best = int(np.nanargmax(reductions))
    # an interior best that stands out from both ends by more than the repeats' spread there
    # (and than the machine's typical noise)
    ends = (0, len(reductions) - 1)
    margin = min(reductions[best] - reductions[e] for e in ends) if best not in ends else 0.0
    noise = max(NOISE, *(max(spreads[best], spreads[e]) for e in ends))
    u_shape = best not in ends and margin > noise
    lines = [
        *rows,
        "",
        f"SL-AC (N = 60, c = 30 s): max {1000 * ref.metrics.compute.max_s:.1f} ms, mean "
        f"{1000 * layers[0].mean_s:.1f} ms, total {ref.metrics.compute.total_s:.2f} s over "
        f"{layers[0].solves} solves (thesis, MATLAB fmincon: max 42.4 s, mean 2.6 s, total "
        "306.3 s; the thesis's run was about 1 h of flight, ours flies to arrival).",
        "",
        f"- Table VI's horizons (N_r 30/20/15/12/10/6, N_d 4/6/8/10/12/20) from "
        f"`lookahead 30 min` and the automatic local horizon alone: here N_r "
        f"{'/'.join(map(str, n_r))}, N_d {'/'.join(map(str, n_d))} "
        f"({verdict(n_r == [30, 20, 15, 12, 10, 6] and n_d == [4, 6, 8, 10, 12, 20])}).",
        f"- The U-shaped compute curve of fig. 27: the largest reduction is at c_r = "
        f"{result.points[best].point.settings[0][1]} s ({verdict(u_shape)}: "
        + (
            f"an interior minimum of BLC's compute, {100 * margin:.0f} points above both ends, "
            f"more than the {100 * noise:.0f} points the repeats spread)."
            if u_shape
            else (
                "the best is at an end of the range, not inside it"
                if best in ends
                else f"the best stands only {100 * margin:.0f} points above the ends"
            )
            + f"; the reductions span {100 * (np.nanmax(reductions) - np.nanmin(reductions)):.0f}"
            f" percentage points where the repeats spread by up to {100 * noise:.0f}: about this "
            "machine's noise. Our per-solve cost barely grows with the horizon, so neither the "
            "long global horizon at small c_r nor the long local one at large c_r costs much "
            "more)."
        ),
        f"- Thesis: SL-AC needed up to 42.4 s for a 30 s period; ours needs "
        f"{1000 * ref.metrics.compute.max_s:.1f} ms, about "
        f"{42.4 / max(ref.metrics.compute.max_s, 1e-9):,.0f}× less. The sweep took "
        f"{seconds:.0f} s ({SWEEP_REPEATS} sweeps; the other columns are the last one's; the plot "
        "shows the medians, with the repeats' range).",
        "",
        f"![sweep](results/{name}.sweep.png)",
    ]
    return Section("Scenario 4 — relative computation time (Table VI)", lines)


def scenario5() -> Section:
    cs = ["blc", "sl-ac", "sl-rc", "sl-dc"]
    case = run_case("scenario5_two_aircraft", cs)
    no_los = case.los("blc") == 0 and case.los("sl-ac") == 0
    dc_loses = case.los("sl-dc") > 0 and case.los("sl-rc") == 0  # SL-DC alone

    def y_at_70km(c: str) -> list[float | None]:
        return [y_at_x(case.logs[c], j, 70e3) for j in range(2)]

    def one_goes_around(ys: list[float | None]) -> bool:
        # going around, the path hugs the far side of an area: |y| reaches its 61 km extent
        return sum(y is not None and abs(y) > 61e3 - 100 for y in ys) == 1

    ys = y_at_70km("blc")
    holds_around = one_goes_around(ys) and one_goes_around(y_at_70km("sl-ac"))
    lines = [
        *compute_table(case, cs),
        "",
        f"- No loss of separation for BLC and SL-AC: {case.los('blc')} and {case.los('sl-ac')} "
        f"intervals, smallest {case.min_sep_km('blc'):.2f} and {case.min_sep_km('sl-ac'):.2f} km "
        f"({verdict(no_los)}).",
        f"- One aircraft goes around the areas, the other through the 2 km gap: y at x = 70 km "
        f"is {', '.join('—' if y is None else f'{y / 1000:.1f} km' for y in ys)} for BLC, "
        "likewise for SL-AC "
        f"({verdict(holds_around)}).",
        f"- SL-DC alone loses separation: {case.los('sl-dc')} intervals, smallest "
        f"{case.min_sep_km('sl-dc'):.2f} km; SL-RC {case.los('sl-rc')} "
        f"({verdict(dc_loses)}).",
        f"- Compute: thesis > 90 %; here {reduction_text(case)}. " + _compute_sentence(case),
        "",
        *images(plots(case, cs, ["trajectory", "separation"])),
    ]
    return Section("Scenario 5 — two aircraft, a narrow gap", lines)


def bound_of(case: Case) -> float:
    """Scenario 6's eq. 28 bound, km: 30 s at 200 m/s into the 25 km area."""
    return intrusion_bound(25e3, 200, 30) / 1000


def scenario6() -> Section:
    cs = ["blc", "sl-ac", "sl-rc", "sl-dc", "blc-margin", "sl-ac-margin", "blc-cpa", "sl-ac-cpa"]
    case = run_case("scenario6_four_aircraft", cs)
    bound = bound_of(case)

    def holds(pair: tuple[str, str]) -> bool:
        return all(case.los(c) == 0 and case.intrusion_km(c) <= bound for c in pair)

    def measured(pair: tuple[str, str]) -> str:
        a, b = pair
        return (
            f"LoS {case.los(a)} / {case.los(b)}, smallest {case.min_sep_km(a):.2f} / "
            f"{case.min_sep_km(b):.2f} km, intrusion {case.intrusion_km(a):.3f} / "
            f"{case.intrusion_km(b):.3f} km"
        )

    def compute(pair: tuple[str, str]) -> str:
        a, b = pair
        return (
            f"{case.doc(a)['compute']['total_s']:.2f} s against "
            f"{case.doc(b)['compute']['total_s']:.2f} s"
        )

    thesis, margin, cpa = ("blc", "sl-ac"), ("blc-margin", "sl-ac-margin"), ("blc-cpa", "sl-ac-cpa")
    lines = [
        *compute_table(case, cs),
        "",
        f"- Four aircraft, no loss of separation and no intrusion beyond eq. 28's {bound:.2f} km "
        f"(30 s at 200 m/s into 25 km) for BLC and SL-AC, with a 5 nm constraint as Table A.12 "
        f"has it (blc, sl-ac): {measured(thesis)} "
        f"({verdict(holds(thesis))})"
        + (
            "."
            if holds(thesis)
            else ": the losses happen between samples, as the thesis's own analysis predicts "
            "(its scenario 7): BLC's global plan at 120 s samples can pass a head-on pair "
            "through each other (v·c_r = 24 km > δ: eq. 32 has no real δ_r) and its "
            "decentralised local layers may use their 3.5 km setpoint circles (eq. 33, lint "
            "W231); SL-AC's 30 s period exceeds eq. 31's 23 s (lint W230). Lint computes the "
            "margins below."
        ),
        f"- The same with the thesis's own remedy, eq. 34's margins kept at the samples "
        f"(`separation LENGTH`; blc-margin: the decentralised BLC, its global layer at 29 km, its "
        f"local layers without separation; sl-ac-margin: 11.37 km, with the arcs' bow): "
        f"{measured(margin)} "
        f"({verdict(holds(margin))}). Compute {compute(margin)}.",
        f"- With separation kept also at each interval's closest point of approach "
        f"(`closest_approach on`, not a thesis setting; blc-cpa's local layer plans the four "
        f"aircraft together): {measured(cpa)} ({verdict(holds(cpa))}). Compute {compute(cpa)}.",
        f"- Compute: thesis 98 %; here {reduction_text(case)}. " + _compute_sentence(case),
        "",
        *images(plots(case, ["blc", "blc-margin", "sl-ac-margin"], ["trajectory", "separation"])),
    ]
    return Section("Scenario 6 — four aircraft", lines)


def head_on() -> Section:
    cs = ["blc", "blc-margin", "blc-sep", "blc-sep-margin", "blc-sep-cpa", "sl-ac", "sl-ac-margin"]
    case = run_case("head_on", cs)

    def turns_right(log: LoggedRun) -> bool:
        """AC1 (flying east) never north of the line and AC2 never south, and at their closest
        each is more than 1 km to its right: mirror images of one another."""
        y = log.states[:, :, 1]
        gap = np.linalg.norm(log.states[:, 0, :2] - log.states[:, 1, :2], axis=1)
        k = int(np.nanargmin(gap))
        return bool(
            np.nanmax(y[:, 0]) <= 1.0
            and np.nanmin(y[:, 1]) >= -1.0
            and y[k, 0] < -1000.0
            and y[k, 1] > 1000.0
        )

    right = all(turns_right(case.logs[c]) for c in cs)

    def kept(c: str) -> str:
        return (
            f"smallest {case.min_sep_km(c):.3f} km, {case.los(c)} LoS intervals "
            f"({verdict(case.los(c) == 0)}); compute {case.doc(c)['compute']['total_s']:.2f} s"
        )

    lines = [
        *compute_table(case, cs),
        "",
        f"- Scenario 7: BLC without local separation loses it: smallest separation "
        f"{case.min_sep_km('blc'):.2f} km (thesis eq. 33: ~3.05 km) "
        f"({verdict(case.los('blc') > 0)}).",
        f"- Scenario 7 with the thesis's first remedy, eq. 34's margin on the global layer "
        f"(blc-margin: √((δ + 2·r_s)² + (v·c_r)²) = 14.55 km, `separation 14.6 km`; the local "
        f"layers stay decentralised): {kept('blc-margin')}.",
        f"- Scenario 8: with a 5 nm constraint on both levels it is kept: smallest "
        f"{case.min_sep_km('blc-sep'):.3f} km against the 9.26 km minimum "
        f"({verdict(case.los('blc-sep') == 0)})"
        + (
            "."
            if case.los("blc-sep") == 0
            else ": constraints at the 10 s samples leave a small dip between samples (eq. 31 "
            "is met, but eq. 32 allows √(δ² − (v·c)²) = 9.04 km between them)."
        ),
        f"- Scenario 8 with eq. 34's margin on the local layer (blc-sep-margin: √(δ² + (v·c_d)²) "
        f"= 9.47 km, widened by the arcs' bow to 9.52 km, `separation 9.52 km`): "
        f"{kept('blc-sep-margin')}, against blc-sep's "
        f"{case.doc('blc-sep')['compute']['total_s']:.2f} s.",
        f"- Scenario 8 with the local layer keeping δ also at each interval's closest point of "
        f"approach (blc-sep-cpa, `closest_approach on`, not a thesis setting): "
        f"{kept('blc-sep-cpa')}.",
        f"- The baseline SL-AC likewise: {case.min_sep_km('sl-ac'):.3f} km with 5 nm at its 10 s "
        f"samples; with 9.52 km (sl-ac-margin) {kept('sl-ac-margin')}.",
        f"- The exactly symmetric start resolves by both turning right (AC1 south, AC2 north), "
        f"for every controller above ({verdict(right)}).",
        "",
        *images(plots(case, ["blc", "blc-margin", "blc-sep-margin"], ["trajectory", "separation"])),
    ]
    return Section("Scenarios 7 and 8 — head-on", lines)


def where_saving() -> Section:
    """Median solve times of the SQP benchmark's converging-traffic OCPs (benchmarks/sqp.py),
    combined as BLC and SL-AC would spend them over one global period."""
    spec = importlib.util.spec_from_file_location("sqp_bench", ROOT / "benchmarks" / "sqp.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    sys.modules["sqp_bench"] = bench
    spec.loader.exec_module(bench)
    options = bench.sqp.SqpOptions()
    c_r, c_d = 120, 30
    ratio = c_r // c_d

    def median_ms(n: int, horizon: int, solves: int = 6) -> float:
        loop = bench.receding(
            bench.converging(n, horizon=horizon), solves, options, wind=(10.0, -5.0)
        )
        return 1000 * float(np.median([r.total_time for r in loop.results]))

    rows = [
        "| aircraft | SL-AC solve (N = 60, all) | BLC global (N = 15, all) | BLC local "
        "(N = 8, one aircraft) | SL-AC per 120 s | BLC per 120 s | reduction |",
        "|---|---|---|---|---|---|---|",
    ]
    local = median_ms(1, 8)
    reductions: list[float] = []
    for n in (1, 2, 10):
        t_ac, t_g = median_ms(n, 60), median_ms(n, 15)
        sl_ac, blc = ratio * t_ac, t_g + ratio * n * local
        reductions.append((sl_ac - blc) / sl_ac)
        rows.append(
            f"| {n} | {t_ac:.1f} ms | {t_g:.1f} ms | {local:.1f} ms | {sl_ac:.0f} ms | "
            f"{blc:.0f} ms | {100 * reductions[-1]:.0f} % |"
        )
    grows = reductions[-1] - reductions[0] > NOISE  # from 1 to 10 aircraft, beyond the noise
    return Section(
        "Where BLC's saving appears with our solver",
        [
            "Median warm solve times of centralized OCPs of converging traffic (the SQP "
            "benchmark's cases, with a 10/−5 m/s wind the controllers do not know, so that warm "
            "starts are not already optimal), combined per 120 s global period with c_d = 30 s: "
            "SL-AC solves N = 60 for all aircraft 4 times; BLC solves the global N = 15 once and "
            "each aircraft's local N = 8 four times.",
            "",
            *rows,
            "",
            (
                "The saving grows with the number of aircraft coupled in SL-AC's long-horizon "
                f"problem ({100 * reductions[0]:.0f} % with 1, {100 * reductions[-1]:.0f} % with "
                "10), the thesis's point about centralized control, more than with the horizon "
                "alone."
                if grows
                else f"The saving does not grow beyond the noise from 1 to 10 aircraft in this "
                f"run ({100 * reductions[0]:.0f} % against {100 * reductions[-1]:.0f} %)."
            )
            + " These are open-loop solve times with a disturbance, so each solve does real work; "
            "in the closed-loop scenarios above there is none, SL-AC's warm starts are nearly "
            "optimal and its long horizon costs little more than BLC's short ones (their mean "
            "solve times are in each scenario's compute sentence), which is why the one-aircraft "
            "row's saving does not appear in scenarios 1 to 4.",
        ],
    )


def saving_curve() -> Section | None:
    """benchmarks/saving.py's section, as that wrote it (it runs for an hour or more: it is not
    re-run here); None when it has not been run."""
    fragment = OUT / "saving.md"
    if not fragment.is_file():
        return None
    return Section("The saving curve", fragment.read_text(encoding="utf-8").splitlines())


def traffic_plan() -> Section | None:
    """benchmarks/traffic.py's section, as that wrote it (the experiment plan runs for an hour or
    more: it is not re-run here); None when it has not been run."""
    fragment = OUT / "traffic.md"
    if not fragment.is_file():
        return None
    return Section(TRAFFIC_TITLE, fragment.read_text(encoding="utf-8").splitlines())


SECTIONS: dict[str, Callable[[], Section | None]] = {
    "scenario1_static": scenario1,
    "scenario2_weights": scenario2,
    "scenario3_feedback": scenario3,
    "scenario4_compute": scenario4,
    "scenario5_two_aircraft": scenario5,
    "scenario6_four_aircraft": scenario6,
    "head_on": head_on,
    "saving": where_saving,
    "saving_curve": saving_curve,
    "traffic": traffic_plan,
}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--only", nargs="+", choices=list(SECTIONS), help="these scenarios")
    args = parser.parse_args(argv)
    # before anything is written: the checkout as it was
    commit = describe(ROOT, clean=", a clean checkout")
    OUT.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    sections = []
    for key, make in SECTIONS.items():
        if args.only and key not in args.only:
            continue
        print(f"{key} …", flush=True)
        made = make()
        if made is not None:
            sections.append(made)
    total = time.perf_counter() - start
    head = [
        "# Results: the thesis's case studies, re-run",
        "",
        "Generated by `python benchmarks/results.py` — do not edit by hand. "
        f"The whole run took {total:.0f} s on {os.cpu_count()} cores "
        f"({platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}), commit {commit}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "Compute is the time of our SQP (Python, piqp through qpsolvers) on this shared "
        "machine: totals and solve times are wall time, with the CPU time of the solving thread "
        "beside them; the reductions (eq. 29) are taken on CPU time, which other processes on "
        "the machine do not inflate. The thesis's is MATLAB fmincon. Compare ratios (eq. 29), "
        "not absolute times. Derived controllers are marked *. Intrusion and separation are "
        "measured on the continuous plant path between samples.",
        "",
    ]
    body = []
    for s in sections:
        body += [f"## {s.title}", "", *s.lines, ""]
    PAGE.write_text("\n".join(head + body), encoding="utf-8")
    print(f"wrote {PAGE} in {total:.0f} s")


if __name__ == "__main__":
    main()
