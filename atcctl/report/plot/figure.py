"""What every figure of a run log shares: the colours and line styles, the look of each (log,
aircraft) series, the time axis, the title, the legend below the axes, the one-or-two-panel
layout of the distance plots, and saving the figure so that the same log gives the same bytes.

Figures are built on :class:`matplotlib.figure.Figure` directly: no pyplot, no global state, no
backend to select. This module imports matplotlib; the package's entry points import it, and
the module of their kind, only when a picture is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from atcctl.io.mcap_log import LoggedRun
from atcctl.report.plot.runlog import FloatArray, scenario_title

DPI: Final = 150
SECONDS_UP_TO_S: Final = 20 * 60  # time axes in s up to 20 min of simulated time, else in min
KM: Final = 1000.0

# matplotlib's tab10, and line styles for the second dimension of a set of series
COLOURS: Final = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
LINESTYLES: Final = ("-", "--", ":", "-.")
AREA_COLOUR: Final = "#c0392b"  # forbidden areas, and what is too close: the minimum, inside


def colour(k: int) -> str:
    """The ``k``-th colour, round again after the tenth."""
    return COLOURS[k % len(COLOURS)]


@dataclass(frozen=True)
class Style:
    colour: str
    linestyle: str
    label: str


Styles = Mapping[tuple[int, str], Style]


def series_styles(runs: Sequence[LoggedRun], labels: Sequence[str]) -> dict[tuple[int, str], Style]:
    """The look of each (log, aircraft) series: one log, a colour per aircraft; several, a
    colour per log and a line style per aircraft."""
    several_aircraft = any(len(r.names) > 1 for r in runs)
    out: dict[tuple[int, str], Style] = {}
    for i, r in enumerate(runs):
        for j, name in enumerate(r.names):
            if len(runs) == 1:
                out[i, name] = Style(colour(j), "-", name)
            else:
                label = f"{labels[i]} · {name}" if several_aircraft else labels[i]
                out[i, name] = Style(colour(i), LINESTYLES[j % len(LINESTYLES)], label)
    return out


@dataclass(frozen=True)
class TimeAxis:
    per_ms: float
    label: str

    def of(self, t_ms: Any) -> FloatArray:
        return np.asarray(t_ms, dtype=np.float64) / self.per_ms


def time_axis(runs: Sequence[LoggedRun]) -> TimeAxis:
    """Simulated time in s, or in min where a log runs longer than :data:`SECONDS_UP_TO_S`."""
    end_ms = max((int(r.plant_times_ms[-1]) for r in runs if len(r.plant_times_ms)), default=0)
    if end_ms <= SECONDS_UP_TO_S * 1000:
        return TimeAxis(1000.0, "simulated time (s)")
    return TimeAxis(60_000.0, "simulated time (min)")


def title(fig: Figure, runs: Sequence[LoggedRun], labels: Sequence[str], what: str) -> None:
    """The scenarios' titles, what is drawn and the controllers, above the figure."""
    titles: list[str] = []
    for r in runs:
        t = scenario_title(r)
        if t not in titles:
            titles.append(t)
    fig.suptitle(
        f"{' / '.join(titles)}: {what}\ncontroller{'s' * (len(labels) > 1)} " + ", ".join(labels),
        fontsize=11,
    )


def legend(fig: Figure, ax: Axes, handles: Sequence[Any] | None = None) -> None:
    """The legend below the axes, outside them: it never hides a curve."""
    if handles is None:
        handles, _ = ax.get_legend_handles_labels()
    if handles:
        fig.legend(
            handles=list(handles),
            loc="outside lower center",
            ncols=min(4, len(handles)),
            fontsize=8,
            frameon=False,
        )


def panels(fig_width: float, zoom: bool) -> tuple[Figure, list[Axes]]:
    """One panel, or with ``zoom`` the whole range above and a close-up below."""
    fig = Figure(figsize=(fig_width, 7.5 if zoom else 5.5), layout="constrained")
    if not zoom:
        return fig, [fig.add_subplot()]
    return fig, list(fig.subplots(2, 1, sharex=True, height_ratios=(1, 1.3)))


def save(fig: Figure, out: Path, fmt: str) -> Figure:
    """``fig`` written to ``out`` as ``fmt`` ("png" or "svg"), and returned."""
    if fmt == "svg":
        # no date and fixed element ids (a random salt otherwise): the same log always gives
        # the same file. rc_context restores the setting on the way out.
        with rc_context({"svg.hashsalt": "atcctl"}):
            fig.savefig(out, format=fmt, dpi=DPI, metadata={"Date": None})
    else:
        fig.savefig(out, format=fmt, dpi=DPI)
    return fig
