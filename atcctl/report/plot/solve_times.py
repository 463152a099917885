"""The compute picture (thesis fig. 33): the wall time of every solve per layer over simulated
time, on a log scale, with each layer's period as a dashed line; a solve above its line did not
finish in real time. Failed solves are crossed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from atcctl.io.mcap_log import LoggedRun
from atcctl.report.plot.figure import colour, legend, time_axis, title
from atcctl.report.plot.runlog import layers, solves

_MARKERS: Final = ("o", "^", "s", "D", "v", "P")


def compute_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=(10, 5.5), layout="constrained")
    ax = fig.add_subplot()
    time = time_axis(runs)
    several = len(runs) > 1
    periods: dict[int, tuple[list[str], str]] = {}  # period → its layers, the line's colour
    for i, r in enumerate(runs):
        prefix = f"{labels[i]} · " if several else ""
        for m, layer in enumerate(layers(r)):
            line_colour = colour(i if several else m)
            names, _ = periods.setdefault(layer.period_ms, ([], "grey" if several else line_colour))
            if layer.name not in names:
                names.append(layer.name)
            mine = solves(r, layer)
            t = time.of([s.t_ms for s in mine])
            seconds = np.array([s.seconds for s in mine], dtype=float)
            ax.plot(
                t,
                seconds,
                linestyle="",
                marker=_MARKERS[m % len(_MARKERS)],
                markersize=4,
                markeredgewidth=0,
                color=line_colour,
                alpha=0.75,
                label=f"{prefix}{layer.name} ({layer.role}): {len(mine)} solves",
            )
            failed = [k for k, s in enumerate(mine) if s.failed]
            if failed:
                ax.plot(
                    t[failed],
                    seconds[failed],
                    linestyle="",
                    marker="x",
                    color="black",
                    markersize=7,
                    label=f"{prefix}{layer.name}: failed solves",
                )
    _draw_periods(ax, periods)
    ax.set_yscale("log")
    ax.set_xlabel(time.label)
    ax.set_ylabel("solve time, wall clock (s)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    title(fig, runs, labels, "solve time per solve and layer (dashed: the layer's period)")
    legend(fig, ax)
    return fig


def _draw_periods(ax: Axes, periods: dict[int, tuple[list[str], str]]) -> None:
    """A dashed line at each period, named on the line itself: several layers can share one."""
    for period_ms, (names, line_colour) in periods.items():
        ax.axhline(period_ms / 1000.0, color=line_colour, linestyle="--", linewidth=1.0)
        ax.annotate(
            f"period {period_ms / 1000:g} s: {', '.join(names)}",
            (0.995, period_ms / 1000.0),
            xycoords=("axes fraction", "data"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="right",
            va="bottom",
            fontsize=8,
            color=line_colour if line_colour != "grey" else "#555555",
        )
