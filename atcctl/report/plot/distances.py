"""The two distance pictures over time: clearance, each aircraft's signed distance to the
nearest forbidden-area boundary, negative inside (thesis fig. 9); and separation, the distance
of every pair of aircraft with the separation minimum and each log's closest approach (figs.
38, 41).

Where the whole range would hide what happens at the boundary or at the minimum, a second
panel below shows it close up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any, Final

import numpy as np
from matplotlib.figure import Figure

from atcctl.io.mcap_log import LoggedRun
from atcctl.report.plot.figure import (
    AREA_COLOUR,
    KM,
    Style,
    TimeAxis,
    colour,
    legend,
    panels,
    series_styles,
    time_axis,
    title,
)
from atcctl.report.plot.runlog import Area, FloatArray, forbidden_areas, separation_minimum_m

# six pairs of four aircraft: dash patterns that stay apart
_PAIR_LINESTYLES: Final = ("-", "--", ":", "-.", (0, (6, 2, 1, 2, 1, 2)), (0, (1, 4)))


# --------------------------------------------------------------------------------------------
# clearance


def _clearance_m(r: LoggedRun, areas: Sequence[Area]) -> FloatArray:
    """(T, n): the signed distance of each aircraft to the nearest area boundary, m."""
    centres = np.array([(a.x, a.y) for a in areas], dtype=np.float64)
    radii = np.array([a.radius for a in areas], dtype=np.float64)
    offsets = r.states[:, :, None, :2] - centres[None, None, :, :]
    # overlapping areas: the deepest intrusion into any one of them, as the metrics count it
    result: FloatArray = np.min(np.hypot(offsets[..., 0], offsets[..., 1]) - radii, axis=2)
    return result


def _near_boundary(closest_km: float) -> tuple[float, float]:
    """The y range of the zoom onto the boundary: the deepest intrusion, or the closest pass,
    with some room on both sides."""
    if closest_km < 0:
        return 1.3 * closest_km, max(2.0, -3.0 * closest_km)
    high = max(2.0, 2.0 * closest_km)
    return -0.25 * high, high


def _no_areas_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    """A low figure whose title and text say there is nothing to keep clear of."""
    time = time_axis(runs)
    fig = Figure(figsize=(10, 3.5), layout="constrained")
    ax = fig.add_subplot()
    ends = [time.of(r.plant_times_ms[-1]) for r in runs if len(r.plant_times_ms)]
    ax.set_xlim(0.0, float(max(ends, default=1.0)) or 1.0)
    ax.set_yticks([])
    ax.set_xlabel(time.label)
    title(fig, runs, labels, "clearance — no forbidden areas in this scenario")
    ax.text(
        0.5,
        0.5,
        "no forbidden areas: nothing to keep clear of",
        ha="center",
        va="center",
        transform=ax.transAxes,
        color="grey",
    )
    return fig


def clearance_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    if not forbidden_areas(runs):
        return _no_areas_figure(runs, labels)
    time = time_axis(runs)
    series: list[tuple[FloatArray, FloatArray, Style]] = []
    styles = series_styles(runs, labels)
    for i, r in enumerate(runs):
        own = forbidden_areas([r])
        if not own:
            continue
        d = _clearance_m(r, own) / KM
        for j, name in enumerate(r.names):
            series.append((time.of(r.plant_times_ms), d[:, j], styles[i, name]))
    finite = [float(np.nanmin(d)) for _, d, _ in series if np.isfinite(d).any()]
    closest = min(finite, default=0.0)
    low, high = _near_boundary(closest)
    top = max((float(np.nanmax(d)) for _, d, _ in series if np.isfinite(d).any()), default=high)
    zoom = top > 3 * high  # the whole range hides what happens at the boundary
    fig, axes = panels(10, zoom)
    for k, ax in enumerate(axes):
        for t, d, style in series:
            deepest = f" (min {np.nanmin(d):+.2f} km)" if np.isfinite(d).any() else ""
            ax.plot(
                t,
                d,
                color=style.colour,
                linestyle=style.linestyle,
                linewidth=1.4,
                label=style.label + deepest if k == 0 else None,
            )
        ax.axhline(0.0, color="black", linewidth=1.0, label="area boundary" if k == 0 else None)
        bottom = low if k == 1 or not zoom else min(ax.get_ylim()[0], low)
        ax.axhspan(
            bottom,
            0.0,
            color=AREA_COLOUR,
            alpha=0.12,
            linewidth=0,
            label="inside an area" if k == 0 else None,
        )
        ax.set_ylim(bottom, high if k == 1 else None)
        ax.set_ylabel(
            "distance to nearest\nforbidden area (km)" if k == 0 else "near the boundary (km)"
        )
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(time.label)
    title(fig, runs, labels, "clearance from forbidden areas (negative: inside)")
    legend(fig, axes[0])
    return fig


# --------------------------------------------------------------------------------------------
# separation


@dataclass(frozen=True)
class _Curve:
    t: FloatArray
    y: FloatArray
    colour: str
    linestyle: Any
    label: str


def _pair_curves(
    runs: Sequence[LoggedRun], labels: Sequence[str], time: TimeAxis
) -> tuple[list[_Curve], list[_Curve]]:
    """The distance of every pair of every log, km, and each log's closest approach (one
    point)."""
    pairs_max = max(len(r.names) * (len(r.names) - 1) // 2 for r in runs)
    curves: list[_Curve] = []
    closest: list[_Curve] = []
    for i, r in enumerate(runs):
        t = time.of(r.plant_times_ms)
        nearest: tuple[float, float] | None = None
        for p, (a, b) in enumerate(combinations(range(len(r.names)), 2)):
            d = np.hypot(*(r.states[:, a, :2] - r.states[:, b, :2]).T) / KM
            pair = f"{r.names[a]}–{r.names[b]}"
            if len(runs) == 1:
                curves.append(_Curve(t, d, colour(p), "-", pair))
            else:
                label = f"{labels[i]} · {pair}" if pairs_max > 1 else labels[i]
                style = _PAIR_LINESTYLES[p % len(_PAIR_LINESTYLES)]
                curves.append(_Curve(t, d, colour(i), style, label))
            if np.isfinite(d).any():
                k = int(np.nanargmin(d))
                if nearest is None or d[k] < nearest[1]:
                    nearest = (float(t[k]), float(d[k]))
        if nearest is not None:
            prefix = f"{labels[i]}: " if len(runs) > 1 else ""
            closest.append(
                _Curve(
                    np.array([nearest[0]]),
                    np.array([nearest[1]]),
                    colour(i) if len(runs) > 1 else "black",
                    "",
                    f"{prefix}closest {nearest[1]:.2f} km",
                )
            )
    return curves, closest


def separation_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    if max(len(r.names) for r in runs) < 2:
        raise ValueError("separation needs two aircraft")
    time = time_axis(runs)
    curves, closest = _pair_curves(runs, labels, time)
    minima = sorted({m for r in runs if (m := separation_minimum_m(r)) is not None})
    lowest = min((c.y[0] for c in closest), default=0.0)
    high = max(3.0 * max(minima, default=0.0) / KM, 1.5 * lowest, 1.0)
    top = max((float(np.nanmax(c.y)) for c in curves if np.isfinite(c.y).any()), default=high)
    fig, axes = panels(10, top > 3 * high)
    for k, ax in enumerate(axes):
        first = k == 0
        for c in curves:
            ax.plot(
                c.t,
                c.y,
                color=c.colour,
                linestyle=c.linestyle,
                linewidth=1.4,
                label=c.label if first else None,
            )
        for c in closest:
            ax.plot(
                c.t,
                c.y,
                "v",
                color=c.colour,
                markersize=8,
                zorder=5,
                label=c.label if first else None,
            )
        for m in minima:
            ax.axhline(
                m / KM,
                color=AREA_COLOUR,
                linewidth=1.2,
                linestyle="--",
                label=f"separation minimum {m / KM:.2f} km" if first else None,
            )
        if minima:
            ax.axhspan(
                0.0,
                max(minima) / KM,
                color=AREA_COLOUR,
                alpha=0.08,
                linewidth=0,
                label="loss of separation" if first else None,
            )
        ax.set_ylim(0.0, high if k == 1 else None)
        ax.set_ylabel("distance between\naircraft (km)" if first else "near the minimum (km)")
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(time.label)
    title(fig, runs, labels, "pairwise separation")
    legend(fig, axes[0])
    return fig
