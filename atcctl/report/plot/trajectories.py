"""The trajectory picture (thesis figs. 7, 10, 12, 31, 34): the plant paths in km at equal
scale, the forbidden areas, each aircraft's start and destination, and where a log has them its
setpoint circles and a few of its global plans. It owns the framing too: the figure takes the
shape of what it shows, and the axes are widened to fill their box at equal scale.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from atcctl.io.mcap_log import LoggedRun
from atcctl.report.plot import GLOBAL_PLAN_INSTANTS, MAX_SETPOINT_UPDATES
from atcctl.report.plot.figure import (
    AREA_COLOUR,
    KM,
    Styles,
    colour,
    legend,
    series_styles,
    title,
)
from atcctl.report.plot.runlog import (
    Area,
    FloatArray,
    SetpointUpdate,
    aircraft_ends,
    forbidden_areas,
    global_plans,
    setpoint_updates,
)

# inches around a trajectory's axes: the title and labels, and a legend of up to three rows
_AROUND: Final = (1.3, 2.4)
_START: Final[Mapping[str, Any]] = MappingProxyType(
    {
        "marker": "o",
        "markersize": 6,
        "markeredgecolor": "white",
        "color": "black",
    }
)
_DESTINATION: Final[Mapping[str, Any]] = MappingProxyType(
    {
        "marker": "*",
        "markersize": 14,
        "markerfacecolor": "none",
        "color": "black",
    }
)


@dataclass(frozen=True)
class _Extent:
    """What a trajectory frames, km: the paths, the areas, the starts and destinations (not the
    plans, which near a destination can reach far beyond it)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @classmethod
    def of(cls, runs: Sequence[LoggedRun]) -> _Extent | None:
        xs: list[FloatArray] = []
        ys: list[FloatArray] = []
        for r in runs:
            xs.append(r.states[..., 0].ravel())
            ys.append(r.states[..., 1].ravel())
            for a in aircraft_ends(r):
                for x, y in (a.start, a.destination):
                    xs.append(np.array([x], dtype=np.float64))
                    ys.append(np.array([y], dtype=np.float64))
        for area in forbidden_areas(runs):
            xs.append(np.array([area.x - area.radius, area.x + area.radius]))
            ys.append(np.array([area.y - area.radius, area.y + area.radius]))
        if not xs:
            return None
        x_all, y_all = np.concatenate(xs) / KM, np.concatenate(ys) / KM
        finite = np.isfinite(x_all) & np.isfinite(y_all)
        if not finite.any():
            return None
        px, py = x_all[finite], y_all[finite]
        # 4 % of the larger side around everything, and never a degenerate box
        pad = max(0.04 * max(float(np.ptp(px)), float(np.ptp(py))), 1.0)
        return cls(
            float(px.min()) - pad,
            float(px.max()) + pad,
            float(py.min()) - pad,
            float(py.max()) + pad,
        )

    def figure_size(self) -> tuple[float, float]:
        """A figure whose axes box has about the data's aspect ratio, within bounds (inches)."""
        aspect = (self.y1 - self.y0) / (self.x1 - self.x0)
        if aspect <= 1:
            width = 14.0 if aspect < 0.3 else 10.0  # a long flat strip gets more room
            box = (width - _AROUND[0], min(max((width - _AROUND[0]) * aspect, 2.6), 7.5))
        else:
            box = (min(max(7.5 / aspect, 4.5), 8.5), 7.5)
        return box[0] + _AROUND[0], box[1] + _AROUND[1]

    def framed(self, aspect: float) -> _Extent:
        """The extent widened about its centre to ``aspect`` (height / width), so that equal
        scale fills an axes box of that shape."""
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        cx, cy = (self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2
        if dy / dx < aspect:
            dy = dx * aspect
        else:
            dx = dy / aspect
        return _Extent(cx - dx / 2, cx + dx / 2, cy - dy / 2, cy + dy / 2)


def _ordinal(k: int) -> str:
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def trajectory_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    extent = _Extent.of(runs)
    size = extent.figure_size() if extent else (10.0, 6.0)
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    styles = series_styles(runs, labels)
    paths: list[Any] = []  # legend entries: the paths first, then what else is drawn
    handles = _draw_areas(ax, forbidden_areas(runs))

    setpoint_note: int | None = None
    plan_note = 0
    updates = [setpoint_updates(r) for r in runs]
    # the circles of several logs share one budget: overlaid, they would hide the paths
    budget = max(3, MAX_SETPOINT_UPDATES // max(1, sum(bool(u) for u in updates)))
    for i, r in enumerate(runs):
        width = max(2.6 - 0.7 * i, 0.9)  # later logs thinner: coinciding paths stay visible
        for j, name in enumerate(r.names):
            (line,) = ax.plot(
                r.states[:, j, 0] / KM,
                r.states[:, j, 1] / KM,
                color=styles[i, name].colour,
                linewidth=width,
                label=f"{labels[i]}: {name} path",
                zorder=4,
                solid_capstyle="round",
            )
            line.set_gid(f"path:{i}:{name}")
        if len(runs) > 1:
            paths.append(Line2D([], [], color=colour(i), linewidth=width, label=labels[i]))
        k = _draw_setpoints(ax, updates[i], i, styles, budget)
        if k is not None:
            setpoint_note = max(k, setpoint_note or 1)
        shown = _draw_global_plans(ax, r, i, styles)
        if shown:
            plan_note = shown
    if len(runs) == 1:
        paths = [
            Line2D([], [], color=styles[0, n].colour, linewidth=2.6, label=f"{n} path")
            for n in runs[0].names
        ]

    _draw_ends(ax, runs)
    handles += _legend_entries(setpoint_note, plan_note)
    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    title(fig, runs, labels, "trajectories")
    legend(fig, ax, paths + handles)
    if extent is not None:
        # the box the layout gives the axes once the title, labels and legend have their room:
        # the frame takes its shape, so that equal scale fills it
        fig.draw_without_rendering()
        box = ax.get_position(original=True)
        frame = extent.framed((box.height * size[1]) / (box.width * size[0]))
        ax.set_xlim(frame.x0, frame.x1)
        ax.set_ylim(frame.y0, frame.y1)
    ax.set_aspect("equal", adjustable="box")
    return fig


def _draw_areas(ax: Axes, areas: Sequence[Area]) -> list[Any]:
    """The forbidden areas to scale, each named; the legend entry, if any."""
    if not areas:
        return []
    drawn = ax.add_collection(
        PatchCollection(
            [Circle((a.x / KM, a.y / KM), a.radius / KM) for a in areas],
            facecolor=AREA_COLOUR,
            edgecolor=AREA_COLOUR,
            alpha=0.25,
            linewidth=1.0,
            zorder=1,
        )
    )
    drawn.set_gid("forbidden")
    for a in areas:
        ax.annotate(
            a.name,
            (a.x / KM, a.y / KM),
            ha="center",
            va="center",
            fontsize=7,
            color="#7b241c",
            zorder=2,
        )
    return [Patch(facecolor=AREA_COLOUR, alpha=0.25, label="forbidden area")]


def _legend_entries(setpoint_note: int | None, plan_note: int) -> list[Any]:
    """The legend's entries after the paths and areas: start, destination, and the setpoint
    circles (every k-th update) and global plans (at n instants) where they were drawn."""
    out: list[Any] = [
        Line2D([], [], linestyle="", label="start", **_START),
        Line2D([], [], linestyle="", label="destination", **_DESTINATION),
    ]
    if setpoint_note is not None:
        what = "setpoint circles" + (
            f" (every {_ordinal(setpoint_note)} update)" if setpoint_note > 1 else ""
        )
        out.append(
            Line2D(
                [], [], color="grey", marker="o", markerfacecolor="none", linestyle="", label=what
            )
        )
    if plan_note:
        out.append(
            Line2D(
                [],
                [],
                color="grey",
                linestyle="--",
                linewidth=0.9,
                marker=".",
                label=f"global plan (at {plan_note} instants)",
            )
        )
    return out


def _draw_ends(ax: Axes, runs: Sequence[LoggedRun]) -> None:
    """Start (filled, above) and destination (hollow, so that a start on it shows) of each
    aircraft, once per scenario, each named."""
    seen: set[tuple[str, float, float, float, float]] = set()
    for r in runs:
        for a in aircraft_ends(r):
            key = (a.name, *a.start, *a.destination)
            if key in seen:
                continue
            seen.add(key)
            start = (a.start[0] / KM, a.start[1] / KM)
            end = (a.destination[0] / KM, a.destination[1] / KM)
            ax.plot(*start, linestyle="", zorder=7, **_START)
            ax.plot(*end, linestyle="", zorder=6, **_DESTINATION)
            ax.annotate(
                a.name, start, xytext=(6, 5), textcoords="offset points", fontsize=8, zorder=8
            )
            ax.annotate(
                f"{a.name} destination",
                end,
                xytext=(6, -11),
                textcoords="offset points",
                fontsize=7,
                color="#444444",
                zorder=8,
            )


def _draw_setpoints(
    ax: Axes, updates: Sequence[SetpointUpdate], i: int, styles: Styles, most: int
) -> int | None:
    """The setpoint circles of every k-th update, at most ``most`` updates; k, or None when
    the log has none."""
    if not updates:
        return None
    k = max(1, math.ceil(len(updates) / most))
    circles: dict[str, list[Circle]] = {}
    for update in updates[::k]:
        radius = update.radius_m / KM
        if not math.isfinite(radius):
            continue
        for name, points in update.positions.items():
            for x, y in points:
                if math.isfinite(x) and math.isfinite(y):
                    circles.setdefault(name, []).append(Circle((x / KM, y / KM), radius))
    for name, patches in circles.items():
        style = styles.get((i, name))
        drawn = ax.add_collection(
            PatchCollection(
                patches,
                facecolor="none",
                edgecolor=style.colour if style else "grey",
                linewidth=0.6,
                alpha=0.8,
                zorder=3,
            )
        )
        drawn.set_gid(f"setpoints:{i}:{name}")
    return k


def _draw_global_plans(ax: Axes, r: LoggedRun, i: int, styles: Styles) -> int:
    """The global layer's plan at a few instants, evenly spread over the run: how many."""
    shown = 0
    for name, plans in global_plans(r).by_aircraft.items():
        picks = sorted(
            set(np.linspace(0, len(plans.states) - 1, GLOBAL_PLAN_INSTANTS).round().astype(int))
        )
        style = styles.get((i, name))
        for p in picks:
            (line,) = ax.plot(
                plans.states[p][:, 0] / KM,
                plans.states[p][:, 1] / KM,
                linestyle="--",
                marker=".",
                markersize=3,
                linewidth=0.8,
                color=style.colour if style else "grey",
                alpha=0.9,
                zorder=5,
            )
            line.set_gid(f"plan:{i}:{name}")
        shown = max(shown, len(picks))
    return shown
