"""The sweep's picture (thesis figs. 27, 30): eq. 29's reduction and each layer's mean and max
solve time against the swept value."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from atcctl.lang.schema import BLOCK_KINDS, setting_of
from atcctl.model.grid import Axis, Point, SweepResult
from atcctl.model.results import ResultDocument
from atcctl.units import SI_UNIT


def _number(text: str) -> float | None:
    """A bare number (the sweep's SI value); None for a value written with its unit."""
    try:
        return float(text)
    except ValueError:
        return None


def si_unit(axis: Axis) -> str | None:
    """The SI unit a bare number for ``axis`` is in (as --set reads it), if its setting has one
    dimension in whichever kind of block ``axis.name`` is."""
    found = {setting_of(kind, axis.keys) for kind in BLOCK_KINDS}
    dimensions = {spec.dimension for spec in found if spec is not None}
    return SI_UNIT.get(dimensions.pop()) if len(dimensions) == 1 else None


def _spread(values: Sequence[float]) -> tuple[float, float, float]:
    """(median, median − min, max − median)."""
    median = float(np.median(values))
    return median, median - min(values), max(values) - median


def sweep_plot(results: SweepResult | Sequence[SweepResult], path: Path, title: str) -> Figure:
    """Against the first axis's values (the other axes, if any, as separate lines). Given
    repeats of one sweep, each point is their median, with their range as error bars."""
    repeats = [results] if isinstance(results, SweepResult) else list(results)
    result = repeats[0]
    axis = result.axes[0]
    # Bare numbers are plotted at their value; values written with units at their position in
    # the grid, labelled as written (60s and 2min must not plot at 60 and 2).
    numeric = all(_number(v) is not None for v in axis.values)
    position = {v: _number(v) or 0.0 if numeric else float(k) for k, v in enumerate(axis.values)}
    fig = Figure(figsize=(8, 6), constrained_layout=True)
    top, bottom = fig.subplots(2, 1, sharex=True)
    groups: dict[tuple[tuple[str, str], ...], list[tuple[float, list[ResultDocument]]]] = {}
    # the repeats' runs of each grid point, matched by its index (a sweep stopped early lists
    # only the points that ran); failed runs are left out
    runs: dict[int, tuple[Point, list[ResultDocument]]] = {}
    for sw in repeats:
        for r in sw.points:
            _, docs = runs.setdefault(r.point.index, (r.point, []))
            if r.result is not None:
                docs.append(r.result)
    for index in sorted(runs):
        point, docs = runs[index]
        if docs:
            groups.setdefault(point.settings[1:], []).append((position[point.settings[0][1]], docs))
    several = len(repeats) > 1
    for rest, rows in groups.items():
        rows.sort(key=lambda row: row[0])
        label = ", ".join(f"{k}={v}" for k, v in rest)
        # reductions of runs stopped early (or without SL-AC) are None: those are left out
        reduced = [
            (x, [100 * v for doc in docs if isinstance(v := doc.reduction_vs_sl_ac, float)])
            for x, docs in rows
        ]
        reduced = [(x, values) for x, values in reduced if values]
        if reduced:
            spreads = np.array([_spread(values) for _, values in reduced])
            top.errorbar(
                [x for x, _ in reduced],
                spreads[:, 0],
                yerr=spreads[:, 1:].T if several else None,
                fmt="o-",
                capsize=3,
                label=(label or "reduction")
                + (f" (median of {len(repeats)}, range)" if several else ""),
            )
        for role in ("global", "local", "single"):
            means, maxes, have = [], [], []
            for x, docs in rows:
                layers = [
                    layer
                    for doc in docs
                    for layer in doc.compute.layers  # the repeats' medians
                    if layer.role == role
                ]
                if layers:
                    have.append(x)
                    means.append(1000 * float(np.median([y.mean_s for y in layers])))
                    maxes.append(1000 * max(y.max_s for y in layers))
            if have:
                line = bottom.plot(have, means, "o-", label=f"{role} mean {label}".strip())[0]
                bottom.plot(
                    have, maxes, "s--", color=line.get_color(), label=f"{role} max {label}".strip()
                )
    top.set_ylabel("reduction vs SL-AC (eq. 29), %")
    top.axhline(0.0, color="grey", linewidth=0.8)
    top.grid(True, alpha=0.3)
    if top.get_legend_handles_labels()[0]:
        top.legend()
    bottom.set_ylabel(
        "time per solve, ms" + ("\n(median of means; largest max)" if several else "")
    )
    bottom.set_yscale("log")
    bottom.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    bottom.yaxis.set_major_formatter(ScalarFormatter())
    bottom.yaxis.set_minor_formatter(NullFormatter())
    unit = si_unit(axis)
    bottom.set_xlabel(f"{axis.label} ({unit})" if numeric and unit else axis.label)
    bottom.xaxis.set_major_formatter(ScalarFormatter())
    if not numeric:
        bottom.set_xticks(list(position.values()), list(position.keys()))
    bottom.grid(True, which="both", alpha=0.3)
    if bottom.get_legend_handles_labels()[0]:
        bottom.legend(fontsize="small")
    fig.suptitle(title)
    fig.savefig(path, dpi=120)
    return fig
