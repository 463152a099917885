"""The summary of a run as rich tables, drawn from its :class:`ResultDocument`.

``run`` and ``report`` both draw from that record, so a summary rebuilt from a log is the same
as the one printed when the run ended.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.measure import Measurement
from rich.table import Table
from rich.text import Text

from atcctl.model.resolve import BUILT_IN
from atcctl.model.results import Compute, ResultDocument, RunMetrics

__all__ = ["compare_table", "run_summary"]


def _km(m: float | None) -> str:
    return "—" if m is None or math.isnan(m) else f"{m / 1000:.3f} km"


def _s(s: float | None) -> str:
    if s is None or math.isnan(s):  # NaN: not measured (a log from before CPU time was)
        return "—"
    return f"{s * 1000:.1f} ms" if s < 1 else f"{s:.2f} s"


def _extra(m: float | None, direct: float | None) -> str:
    """Extra path: km and the percentage of the direct flight."""
    if m is None or direct is None:
        return "—"
    share = f" ({100 * m / direct:+.1f} %)" if direct > 0 else ""
    return f"{m / 1000:.3f} km{share}"


def _delay(s: float | None) -> str:
    return "—" if s is None else f"{s:+.0f} s"


def _summed(values: Sequence[float | None]) -> float | None:
    """The sum over the aircraft that have the figure (arrived), None when none has."""
    known = [v for v in values if v is not None]
    return sum(known) if known else None


def _conflicts(m: RunMetrics) -> str:
    return "—" if m.conflicts is None else str(len(m.conflicts))


def _s_spread(doc: ResultDocument, figure: Callable[[Compute], float]) -> str:
    """A compute figure: the repeats' median with their range, or the one run's."""
    text = _s(figure(doc.compute))
    spread = doc.spread(figure)
    return text if spread is None else f"{text} ({_s(spread[0])}–{_s(spread[1])})"


def _percent(value: float | None) -> str:
    return "—" if value is None else f"{value:.1%}"


def _reduction(doc: ResultDocument) -> str:
    """Eq. 29 (CPU), with the range of the repeats' own reductions when there are some."""
    text = _percent(doc.reduction_vs_sl_ac)
    known = [r for r in doc.reduction_runs if r is not None]
    if doc.reduction_vs_sl_ac is None or len(known) < 2:
        return text
    return f"{text} ({_percent(min(known))}–{_percent(max(known))})"


def _real_time(compute: Compute) -> str:
    """Each layer's real-time ratio, its longest solve's CPU time over its period (a line of
    its own: the compute table is as wide as a piped summary may be)."""
    ratios = ", ".join(
        f"{x.layer} {'—' if math.isnan(x.cpu_realtime_margin) else f'{x.cpu_realtime_margin:.2%}'}"
        for x in compute.layers
    )
    verdict = {
        True: "keeps up in real time",
        False: "does not keep up in real time",
        None: "not measured",
    }[compute.keeps_up]
    return f"real-time ratio (longest CPU solve / period): {ratios}; {verdict}"


def _yes_no(value: bool | None) -> str:
    """Whether every layer's longest solve took less CPU time than its period."""
    return "—" if value is None else ("yes" if value else "no")


def _time(s: float | None) -> str:
    if s is None:
        return "not arrived"
    return f"{s:.0f} s ({s / 60:.1f} min)"


def _built_in(doc: ResultDocument) -> bool:
    """A built-in reactive controller (mvp, none), not defined in the file: derived only in
    that it flies within the bounds of a controller of the file."""
    return doc.derived and doc.controller in BUILT_IN


@dataclass(frozen=True)
class Fitted:
    """A table drawn whole where it fits the width, else as tables of its columns in
    ``groups`` (each with the first ``left`` columns, left-justified, again): a table squeezed
    below its width cuts its numbers ("29…"), as an 80-column terminal did to the compute
    table's 13 columns."""

    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[str]]
    groups: Sequence[Sequence[int]]
    left: int = 1

    def table(self, picked: Sequence[int], title: str | None) -> Table:
        table = Table(title=title, title_justify="left")
        for k in picked:
            table.add_column(self.columns[k], justify="left" if k < self.left else "right")
        for row in self.rows:
            table.add_row(*(row[k] for k in picked))
        return table

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        whole = self.table(range(len(self.columns)), self.title)
        unbounded = options.update(max_width=10_000)  # Measurement.get clamps to the width
        if Measurement.get(console, unbounded, whole).maximum <= options.max_width:
            yield whole
            return
        for n, group in enumerate(self.groups):
            keys = [*range(self.left), *(k for k in group if k >= self.left)]
            yield self.table(keys, self.title if n == 0 else None)


def run_summary(doc: ResultDocument, title: str) -> RenderableType:
    m = doc.metrics
    derived = f" (derived from {doc.derived_from})" if doc.derived else ""
    if doc.derived and _built_in(doc):
        derived = f" (built in, within the bounds of the layer that flies {doc.derived_from})"
    head = Text(f"{title}: controller {doc.controller}{derived}", style="bold")
    if doc.interrupted:
        head.append(f"  — interrupted at {m.simulated_s:.0f} s", style="bold yellow")
    aircraft = Fitted(
        "aircraft",
        (
            "aircraft",
            "path length",
            "extra path",
            "final distance",
            "arrival",
            "delay",
            "fuel",
        ),
        [
            (
                a.name,
                _km(a.path_length_m),
                _extra(a.extra_path_m, a.direct_m),
                _km(a.final_distance_m),
                _time(a.arrival_time_s),
                _delay(a.delay_s),
                f"{a.fuel_kg:,.0f} kg",
            )
            for a in m.aircraft
        ],
        ((1, 2, 3), (4, 5, 6)),
    )
    safety = Table(title="safety", title_justify="left", show_header=False)
    safety.add_column("what")
    safety.add_column("value", justify="right")
    safety.add_row("conflicts if nobody acted (pairs)", _conflicts(m))
    safety.add_row("largest intrusion into a forbidden area", _km(m.max_intrusion_m))
    safety.add_row("smallest separation", _km(m.min_separation_m))
    safety.add_row("loss-of-separation intervals", str(len(m.los_events)))
    for ev in m.los_events[:10]:
        safety.add_row(
            f"  {ev.pair[0]}–{ev.pair[1]} {ev.start_s:.0f}–{ev.end_s:.0f} s",
            f"min {_km(ev.min_m)}",
        )
    if len(m.los_events) > 10:
        safety.add_row(f"  … {len(m.los_events) - 10} more (--json lists them all)", "")
    # total / mean / max: wall time; CPU: the total as CPU time of the solving thread
    compute = Fitted(
        "compute per layer",
        (
            "layer",
            "role",
            "period",
            "N",
            "solves",
            "SQP it.",
            "total",
            "mean",
            "max",
            "CPU",
            "max/period",
            "elastic",
            "failed",
        ),
        [
            (
                layer.layer,
                layer.role,
                f"{layer.period_s:g} s",
                str(layer.horizon),
                str(layer.solves),
                str(layer.sqp_iterations),
                _s(layer.total_s),
                _s(layer.mean_s),
                _s(layer.max_s),
                _s(layer.cpu_total_s),
                f"{layer.realtime_margin:.2%}",
                str(layer.elastic),
                str(layer.failures),
            )
            for layer in m.compute.layers
        ],
        ((1, 2, 3, 4, 5, 11, 12), (6, 7, 8, 9, 10)),
        left=2,
    )
    parts: list[RenderableType] = [
        head,
        aircraft,
        safety,
        compute,
        Text(f"total compute {_s(m.compute.total_s)} wall, {_s(m.compute.cpu_total_s)} CPU"),
        Text(_real_time(m.compute)),
    ]
    if doc.log:
        parts.append(Text(f"log: {doc.log}", style="dim"))
    return Group(*parts)


def compare_table(results: Sequence[ResultDocument], title: str) -> Table:
    table = Table(title=title, title_justify="left")
    table.add_column("")
    for r in results:
        table.add_column(r.controller + (" *" if r.derived else ""), justify="right")
    metrics = [r.metrics for r in results]

    def row(label: str, values: Sequence[str]) -> None:
        table.add_row(label, *values)

    row("ran", ["interrupted" if r.interrupted else "to the end" for r in results])
    row("conflicts if nobody acted", [_conflicts(m) for m in metrics])
    row("largest intrusion", [_km(m.max_intrusion_m) for m in metrics])
    row("smallest separation", [_km(m.min_separation_m) for m in metrics])
    row("loss-of-separation intervals", [str(len(m.los_events)) for m in metrics])
    row("path length (sum)", [_km(sum(a.path_length_m for a in m.aircraft)) for m in metrics])
    row(
        "extra path (sum, arrived)",
        [
            _extra(
                _summed([a.extra_path_m for a in m.aircraft]),
                _summed([a.direct_m for a in m.aircraft if a.extra_path_m is not None]),
            )
            for m in metrics
        ],
    )
    row("delay (sum, arrived)", [_delay(_summed([a.delay_s for a in m.aircraft])) for m in metrics])
    row(
        "arrived",
        [
            f"{sum(a.arrival_time_s is not None for a in m.aircraft)}/{len(m.aircraft)}"
            for m in metrics
        ],
    )
    row(
        "last arrival",
        [
            _time(
                max(
                    (a.arrival_time_s for a in m.aircraft if a.arrival_time_s is not None),
                    default=None,
                )
            )
            for m in metrics
        ],
    )
    row("fuel (sum)", [f"{sum(a.fuel_kg for a in m.aircraft):,.0f} kg" for m in metrics])
    row("solves", [str(m.compute.solves) for m in metrics])
    row("total compute", [_s_spread(r, lambda c: c.total_s) for r in results])
    row("total compute (CPU)", [_s_spread(r, lambda c: c.cpu_total_s) for r in results])
    row("max solve", [_s_spread(r, lambda c: c.max_s) for r in results])
    row("max solve (CPU)", [_s_spread(r, lambda c: c.cpu_max_s) for r in results])
    row("keeps up in real time", [_yes_no(r.compute.keeps_up) for r in results])
    row(
        "elastic / failed",
        [
            f"{sum(x.elastic for x in m.compute.layers)} / "
            f"{sum(x.failures for x in m.compute.layers)}"
            for m in metrics
        ],
    )
    row("reduction vs SL-AC (eq. 29), CPU", [_reduction(r) for r in results])
    row("  on wall time", [_percent(r.reduction_vs_sl_ac_wall) for r in results])
    notes = []
    if any(r.repeats > 1 for r in results):
        n = max(r.repeats for r in results)
        notes.append(f"compute: median of {n} repeats (min–max)")
        odd = [r.controller for r in results if not r.repeats_identical]
        if odd:
            notes.append("repeats did not fly identically: " + ", ".join(odd))
    built = [r for r in results if r.derived and _built_in(r)]
    if any(r.derived and not _built_in(r) for r in results):
        notes.append("* derived from the file's bi-level controller (docs/language.md)")
    if built:
        sources = sorted({str(r.derived_from) for r in built})
        notes.append(
            f"* {', '.join(r.controller for r in built)}: built in, within the bounds of the "
            f"layer that flies {', '.join(sources)} (docs/language.md)"
        )
    if notes:
        table.caption = "; ".join(notes)
    return table
