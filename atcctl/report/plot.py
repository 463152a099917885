"""Figures of run logs, drawn with matplotlib without a screen (thesis figs. 7–41).

Each kind is a function of one or more :class:`~atcctl.io.mcap_log.LoggedRun` and an output file
(``.png`` or ``.svg``, by suffix). It writes the figure and returns it, so that a caller can look
at what was drawn. Several logs are overlaid: one colour per log, and a legend naming each log's
controller.

    trajectory   plant paths (km, equal scale), forbidden areas, starts and destinations, setpoint
                 circles and the global plan where the log has them (figs. 7, 10, 12, 31, 34)
    clearance    signed distance to the nearest forbidden-area boundary, negative inside (fig. 9)
    separation   distance of every pair, with the separation minimum (figs. 38, 41)
    controls     speed, heading and the applied inputs α and β (figs. 13, 24)
    compute      solve time of every solve per layer, with the layer's period (fig. 33)

Where the whole range of a clearance or separation plot would hide what happens at the boundary
or at the minimum, a second panel below shows it close up.

Figures are built on :class:`matplotlib.figure.Figure` directly: no pyplot, no global state, no
backend to select. The same log gives the same PNG and SVG bytes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import numpy as np
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from numpy.typing import NDArray

from atcctl.io.mcap_log import LoggedRun

__all__ = [
    "KINDS",
    "SUFFIXES",
    "check_output",
    "clearance",
    "compute",
    "controls",
    "plot",
    "separation",
    "trajectory",
]

SUFFIXES: Final = (".png", ".svg")
DPI: Final = 150
MAX_SETPOINT_UPDATES: Final = 12  # setpoint updates drawn per figure: every k-th one beyond
GLOBAL_PLAN_INSTANTS: Final = 5  # global plans drawn per log and aircraft
SECONDS_UP_TO_S: Final = 20 * 60  # time axes in s up to 20 min of simulated time, else in min

# matplotlib's tab10, and line styles for the second dimension of a set of series
_COLOURS: Final = (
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
_LINESTYLES: Final = ("-", "--", ":", "-.")
# six pairs of four aircraft: dash patterns that stay apart
_PAIR_LINESTYLES: Final = ("-", "--", ":", "-.", (0, (6, 2, 1, 2, 1, 2)), (0, (1, 4)))
_MARKERS: Final = ("o", "^", "s", "D", "v", "P")
_AREA_COLOUR: Final = "#c0392b"
_KM: Final = 1000.0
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

Runs = LoggedRun | Sequence[LoggedRun]
FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Shared pieces


def check_output(out: Path) -> str:
    """The image format of ``out`` ("png" or "svg"), from its suffix; ValueError otherwise."""
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        found = f"'{out.suffix}'" if out.suffix else "no suffix"
        raise ValueError(
            f"cannot write a plot to '{out}': the file name must end in .png or .svg "
            f"(found {found})"
        )
    return suffix[1:]


def _as_list(runs: Runs) -> list[LoggedRun]:
    out = [runs] if isinstance(runs, LoggedRun) else list(runs)
    if not out:
        raise ValueError("a plot needs at least one log")
    return out


def _labels(runs: Sequence[LoggedRun], labels: Sequence[str] | None) -> list[str]:
    """One legend label per log: the given ones, else the controllers' names, numbered where
    two logs ran the same controller."""
    if labels is not None:
        if len(labels) != len(runs):
            raise ValueError(f"expected {len(runs)} labels, one per log, found {len(labels)}")
        return list(labels)
    names = [r.controller or "?" for r in runs]
    return [
        f"{n} ({names[:i].count(n) + 1})" if names.count(n) > 1 else n for i, n in enumerate(names)
    ]


def _scenario_title(runs: Sequence[LoggedRun]) -> str:
    titles: list[str] = []
    for r in runs:
        settings = r.model.get("settings", {})
        title = settings.get("title") or r.path or "unnamed scenario"
        if title not in titles:
            titles.append(title)
    return " / ".join(titles)


def _title(fig: Figure, runs: Sequence[LoggedRun], labels: Sequence[str], what: str) -> None:
    fig.suptitle(
        f"{_scenario_title(runs)}: {what}\ncontroller{'s' * (len(labels) > 1)} "
        + ", ".join(labels),
        fontsize=11,
    )


@dataclass(frozen=True)
class _Style:
    colour: str
    linestyle: str
    label: str


def _series_styles(
    runs: Sequence[LoggedRun], labels: Sequence[str]
) -> dict[tuple[int, str], _Style]:
    """The look of each (log, aircraft) series: one log, a colour per aircraft; several, a
    colour per log and a line style per aircraft."""
    several_aircraft = any(len(r.names) > 1 for r in runs)
    out: dict[tuple[int, str], _Style] = {}
    for i, r in enumerate(runs):
        for j, name in enumerate(r.names):
            if len(runs) == 1:
                out[i, name] = _Style(_COLOURS[j % len(_COLOURS)], "-", name)
            else:
                label = f"{labels[i]} · {name}" if several_aircraft else labels[i]
                out[i, name] = _Style(
                    _COLOURS[i % len(_COLOURS)], _LINESTYLES[j % len(_LINESTYLES)], label
                )
    return out


@dataclass(frozen=True)
class _TimeAxis:
    per_ms: float
    label: str

    def of(self, t_ms: Any) -> FloatArray:
        return np.asarray(t_ms, dtype=np.float64) / self.per_ms


def _time_axis(runs: Sequence[LoggedRun]) -> _TimeAxis:
    end_ms = max((int(r.plant_times_ms[-1]) for r in runs if len(r.plant_times_ms)), default=0)
    if end_ms <= SECONDS_UP_TO_S * 1000:
        return _TimeAxis(1000.0, "simulated time (s)")
    return _TimeAxis(60_000.0, "simulated time (min)")


def _areas(runs: Sequence[LoggedRun]) -> list[tuple[str, float, float, float]]:
    """The forbidden areas of all the logs' scenarios, each once: (name, x, y, radius) in m."""
    out: list[tuple[str, float, float, float]] = []
    for r in runs:
        for a in r.model.get("forbidden", []):
            area = (
                str(a["name"]),
                float(a["center"]["x"]),
                float(a["center"]["y"]),
                float(a["radius_m"]),
            )
            if area not in out:
                out.append(area)
    return out


def _legend(fig: Figure, ax: Axes, handles: Sequence[Any] | None = None) -> None:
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


def _save(fig: Figure, out: Path, fmt: str) -> Figure:
    if fmt == "svg":
        # no date and fixed element ids (a random salt otherwise): the same log always gives
        # the same file. rc_context restores the setting on the way out.
        with rc_context({"svg.hashsalt": "atcctl"}):
            fig.savefig(out, format=fmt, dpi=DPI, metadata={"Date": None})
    else:
        fig.savefig(out, format=fmt, dpi=DPI)
    return fig


# --------------------------------------------------------------------------------------------
# trajectory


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
            for a in r.model.get("aircraft", []):
                for p in (a["position"], a["destination"]):
                    xs.append(np.array([p["x"]], dtype=np.float64))
                    ys.append(np.array([p["y"]], dtype=np.float64))
        for _, x, y, radius in _areas(runs):
            xs.append(np.array([x - radius, x + radius]))
            ys.append(np.array([y - radius, y + radius]))
        if not xs:
            return None
        x_all, y_all = np.concatenate(xs) / _KM, np.concatenate(ys) / _KM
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


def _every(n: int, most: int) -> int:
    return max(1, math.ceil(n / most))


def _trajectory_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    extent = _Extent.of(runs)
    size = extent.figure_size() if extent else (10.0, 6.0)
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    styles = _series_styles(runs, labels)
    paths: list[Any] = []  # legend entries: the paths first, then what else is drawn
    handles: list[Any] = []

    areas = _areas(runs)
    if areas:
        drawn = ax.add_collection(
            PatchCollection(
                [Circle((x / _KM, y / _KM), radius / _KM) for _, x, y, radius in areas],
                facecolor=_AREA_COLOUR,
                edgecolor=_AREA_COLOUR,
                alpha=0.25,
                linewidth=1.0,
                zorder=1,
            )
        )
        drawn.set_gid("forbidden")
        for name, x, y, _ in areas:
            ax.annotate(
                name,
                (x / _KM, y / _KM),
                ha="center",
                va="center",
                fontsize=7,
                color="#7b241c",
                zorder=2,
            )
        handles.append(Patch(facecolor=_AREA_COLOUR, alpha=0.25, label="forbidden area"))

    setpoint_note: int | None = None
    plan_note = 0
    # the circles of several logs share one budget: overlaid, they would hide the paths
    budget = max(3, MAX_SETPOINT_UPDATES // max(1, sum(bool(r.setpoints) for r in runs)))
    for i, r in enumerate(runs):
        width = max(2.6 - 0.7 * i, 0.9)  # later logs thinner: coinciding paths stay visible
        for j, name in enumerate(r.names):
            style = styles[i, name]
            (line,) = ax.plot(
                r.states[:, j, 0] / _KM,
                r.states[:, j, 1] / _KM,
                color=style.colour,
                linewidth=width,
                label=f"{labels[i]}: {name} path",
                zorder=4,
                solid_capstyle="round",
            )
            line.set_gid(f"path:{i}:{name}")
        if len(runs) > 1:
            paths.append(
                Line2D([], [], color=_COLOURS[i % len(_COLOURS)], linewidth=width, label=labels[i])
            )
        k = _draw_setpoints(ax, r, i, styles, budget)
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
    handles.append(Line2D([], [], linestyle="", label="start", **_START))
    handles.append(Line2D([], [], linestyle="", label="destination", **_DESTINATION))
    if setpoint_note is not None:
        what = "setpoint circles" + (
            f" (every {_ordinal(setpoint_note)} update)" if setpoint_note > 1 else ""
        )
        handles.append(
            Line2D(
                [], [], color="grey", marker="o", markerfacecolor="none", linestyle="", label=what
            )
        )
    if plan_note:
        handles.append(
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

    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    _title(fig, runs, labels, "trajectories")
    _legend(fig, ax, paths + handles)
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


def _draw_ends(ax: Axes, runs: Sequence[LoggedRun]) -> None:
    """Start (filled, above) and destination (hollow, so that a start on it shows) of each
    aircraft, once per scenario, each named."""
    seen: set[tuple[str, float, float, float, float]] = set()
    for r in runs:
        for a in r.model.get("aircraft", []):
            name, p, d = str(a["name"]), a["position"], a["destination"]
            key = (name, p["x"], p["y"], d["x"], d["y"])
            if key in seen:
                continue
            seen.add(key)
            start, end = (p["x"] / _KM, p["y"] / _KM), (d["x"] / _KM, d["y"] / _KM)
            ax.plot(*start, linestyle="", zorder=7, **_START)
            ax.plot(*end, linestyle="", zorder=6, **_DESTINATION)
            ax.annotate(
                name, start, xytext=(6, 5), textcoords="offset points", fontsize=8, zorder=8
            )
            ax.annotate(
                f"{name} destination",
                end,
                xytext=(6, -11),
                textcoords="offset points",
                fontsize=7,
                color="#444444",
                zorder=8,
            )


def _draw_setpoints(
    ax: Axes, r: LoggedRun, i: int, styles: Mapping[tuple[int, str], _Style], most: int
) -> int | None:
    """The setpoint circles of every k-th update, at most ``most`` updates; k, or None when
    the log has none."""
    if not r.setpoints:
        return None
    k = _every(len(r.setpoints), most)
    circles: dict[str, list[Circle]] = {}
    for doc in r.setpoints[::k]:
        radius = float(doc["radius_m"]) / _KM
        if not math.isfinite(radius):
            continue
        for name, points in zip(doc["names"], doc["positions"], strict=True):
            for x, y in points:
                if math.isfinite(x) and math.isfinite(y):
                    circles.setdefault(name, []).append(Circle((x / _KM, y / _KM), radius))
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


def _draw_global_plans(
    ax: Axes, r: LoggedRun, i: int, styles: Mapping[tuple[int, str], _Style]
) -> int:
    """The global layer's plan at a few instants, evenly spread over the run: how many."""
    by_aircraft: dict[str, list[FloatArray]] = {}
    for doc in r.plans:
        if doc["role"] != "global":
            continue
        for name, states in zip(doc["names"], doc["states"], strict=True):
            by_aircraft.setdefault(name, []).append(np.asarray(states, dtype=np.float64))
    shown = 0
    for name, plans in by_aircraft.items():
        picks = sorted(
            set(np.linspace(0, len(plans) - 1, GLOBAL_PLAN_INSTANTS).round().astype(int))
        )
        style = styles.get((i, name))
        for p in picks:
            (line,) = ax.plot(
                plans[p][:, 0] / _KM,
                plans[p][:, 1] / _KM,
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


def trajectory(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """The plant paths of every aircraft, forbidden areas to scale, starts (●) and destinations
    (★), and where a log has them its setpoint circles and a few of its global plans."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_trajectory_figure(run_list, _labels(run_list, labels)), out, fmt)


# --------------------------------------------------------------------------------------------
# clearance, separation, controls


def _clearance_m(r: LoggedRun, areas: Sequence[tuple[str, float, float, float]]) -> FloatArray:
    """(T, n): the signed distance of each aircraft to the nearest area boundary, m."""
    centres = np.array([(x, y) for _, x, y, _ in areas], dtype=np.float64)
    radii = np.array([radius for *_, radius in areas], dtype=np.float64)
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


def _clearance_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    areas = _areas(runs)
    time = _time_axis(runs)
    ylabel = "distance to nearest\nforbidden area (km)"
    if not areas:
        fig = Figure(figsize=(10, 3.5), layout="constrained")
        ax = fig.add_subplot()
        ends = [time.of(r.plant_times_ms[-1]) for r in runs if len(r.plant_times_ms)]
        ax.set_xlim(0.0, float(max(ends, default=1.0)) or 1.0)
        ax.set_yticks([])
        ax.set_xlabel(time.label)
        _title(fig, runs, labels, "clearance — no forbidden areas in this scenario")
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
    series: list[tuple[FloatArray, FloatArray, _Style]] = []
    styles = _series_styles(runs, labels)
    for i, r in enumerate(runs):
        own = _areas([r])
        if not own:
            continue
        d = _clearance_m(r, own) / _KM
        for j, name in enumerate(r.names):
            series.append((time.of(r.plant_times_ms), d[:, j], styles[i, name]))
    finite = [float(np.nanmin(d)) for _, d, _ in series if np.isfinite(d).any()]
    closest = min(finite, default=0.0)
    low, high = _near_boundary(closest)
    top = max((float(np.nanmax(d)) for _, d, _ in series if np.isfinite(d).any()), default=high)
    zoom = top > 3 * high  # the whole range hides what happens at the boundary
    fig, axes = _panels(10, zoom)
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
            color=_AREA_COLOUR,
            alpha=0.12,
            linewidth=0,
            label="inside an area" if k == 0 else None,
        )
        ax.set_ylim(bottom, high if k == 1 else None)
        ax.set_ylabel(ylabel if k == 0 else "near the boundary (km)")
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(time.label)
    _title(fig, runs, labels, "clearance from forbidden areas (negative: inside)")
    _legend(fig, axes[0])
    return fig


def clearance(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """Each aircraft's distance to the nearest forbidden-area boundary over time, negative
    inside; with no areas, a figure whose title says so."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_clearance_figure(run_list, _labels(run_list, labels)), out, fmt)


@dataclass(frozen=True)
class _Curve:
    t: FloatArray
    y: FloatArray
    colour: str
    linestyle: Any
    label: str


def _panels(fig_width: float, zoom: bool) -> tuple[Figure, list[Axes]]:
    """One panel, or with ``zoom`` the whole range above and a close-up below."""
    fig = Figure(figsize=(fig_width, 7.5 if zoom else 5.5), layout="constrained")
    if not zoom:
        return fig, [fig.add_subplot()]
    return fig, list(fig.subplots(2, 1, sharex=True, height_ratios=(1, 1.3)))


def _separation_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    if max(len(r.names) for r in runs) < 2:
        raise ValueError("separation needs two aircraft")
    time = _time_axis(runs)
    pairs_max = max(len(r.names) * (len(r.names) - 1) // 2 for r in runs)
    curves: list[_Curve] = []
    closest: list[_Curve] = []
    for i, r in enumerate(runs):
        t = time.of(r.plant_times_ms)
        nearest: tuple[float, float] | None = None
        for p, (a, b) in enumerate(combinations(range(len(r.names)), 2)):
            d = np.hypot(*(r.states[:, a, :2] - r.states[:, b, :2]).T) / _KM
            pair = f"{r.names[a]}–{r.names[b]}"
            if len(runs) == 1:
                curves.append(_Curve(t, d, _COLOURS[p % len(_COLOURS)], "-", pair))
            else:
                label = f"{labels[i]} · {pair}" if pairs_max > 1 else labels[i]
                style = _PAIR_LINESTYLES[p % len(_PAIR_LINESTYLES)]
                curves.append(_Curve(t, d, _COLOURS[i % len(_COLOURS)], style, label))
            if np.isfinite(d).any():
                k = int(np.nanargmin(d))
                if nearest is None or d[k] < nearest[1]:
                    nearest = (float(t[k]), float(d[k]))
        if nearest is not None:
            colour = _COLOURS[i % len(_COLOURS)] if len(runs) > 1 else "black"
            prefix = f"{labels[i]}: " if len(runs) > 1 else ""
            closest.append(
                _Curve(
                    np.array([nearest[0]]),
                    np.array([nearest[1]]),
                    colour,
                    "",
                    f"{prefix}closest {nearest[1]:.2f} km",
                )
            )
    minima = sorted(
        {
            float(m)
            for r in runs
            if (m := r.model.get("settings", {}).get("separation_m")) is not None
        }
    )
    lowest = min((c.y[0] for c in closest), default=0.0)
    high = max(3.0 * max(minima, default=0.0) / _KM, 1.5 * lowest, 1.0)
    top = max((float(np.nanmax(c.y)) for c in curves if np.isfinite(c.y).any()), default=high)
    fig, axes = _panels(10, top > 3 * high)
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
                m / _KM,
                color=_AREA_COLOUR,
                linewidth=1.2,
                linestyle="--",
                label=f"separation minimum {m / _KM:.2f} km" if first else None,
            )
        if minima:
            ax.axhspan(
                0.0,
                max(minima) / _KM,
                color=_AREA_COLOUR,
                alpha=0.08,
                linewidth=0,
                label="loss of separation" if first else None,
            )
        ax.set_ylim(0.0, high if k == 1 else None)
        ax.set_ylabel("distance between\naircraft (km)" if first else "near the minimum (km)")
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(time.label)
    _title(fig, runs, labels, "pairwise separation")
    _legend(fig, axes[0])
    return fig


def separation(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """The distance of every pair of aircraft over time, with the separation minimum and each
    log's closest approach; ValueError when no log has two aircraft."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_separation_figure(run_list, _labels(run_list, labels)), out, fmt)


def _heading_deg(h: FloatArray) -> FloatArray:
    """Headings unwrapped (no jumps at north), starting within [0, 360) degrees."""
    out = np.full_like(h, np.nan)
    ok = np.isfinite(h)
    if ok.any():
        unwrapped = np.degrees(np.unwrap(h[ok]))
        out[ok] = unwrapped - 360.0 * math.floor(unwrapped[0] / 360.0)
    return out


def _controls_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    time = _time_axis(runs)
    styles = _series_styles(runs, labels)
    panels: list[tuple[str, Callable[[LoggedRun, int], FloatArray], bool]] = [
        ("speed (m/s)", lambda r, j: r.states[:, j, 2], False),
        ("heading (deg)", lambda r, j: _heading_deg(r.states[:, j, 3]), False),
        ("α, acceleration (m/s²)", lambda r, j: r.inputs[:, j, 0], True),
        ("β, turn rate (deg/s)", lambda r, j: np.degrees(r.inputs[:, j, 1]), True),
    ]
    for ax, (ylabel, values, held) in zip(axes, panels, strict=True):
        for i, r in enumerate(runs):
            t = time.of(r.plant_times_ms)
            for j, name in enumerate(r.names):
                style = styles[i, name]
                ax.plot(
                    t,
                    values(r, j),
                    color=style.colour,
                    linestyle=style.linestyle,
                    linewidth=1.3,
                    label=style.label,
                    # inputs are held from their instant to the next plant step
                    drawstyle="steps-post" if held else "default",
                )
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    planned = False
    for i, r in enumerate(runs):
        planned |= _draw_global_inputs(axes[2], axes[3], r, i, styles, time)
    axes[-1].set_xlabel(time.label)
    what = (
        "states, applied inputs and the global plans' first inputs"
        if planned
        else "states and applied inputs"
    )
    _title(fig, runs, labels, what)
    _legend(fig, axes[2] if planned else axes[0])
    return fig


def _draw_global_inputs(
    accel_ax: Axes,
    turn_ax: Axes,
    r: LoggedRun,
    i: int,
    styles: Mapping[tuple[int, str], _Style],
    time: _TimeAxis,
) -> bool:
    """The global layer's first planned input of each solve, held over its period (dotted):
    where it differs from the applied one, the two levels disagree (thesis Figs. 21–22)."""
    by_aircraft: dict[str, tuple[list[int], list[FloatArray]]] = {}
    period_ms = 0
    for doc in r.plans:
        if doc["role"] != "global":
            continue
        period_ms = int(doc["period_ms"])
        for name, inputs in zip(doc["names"], doc["inputs"], strict=True):
            times, first = by_aircraft.setdefault(name, ([], []))
            times.append(int(doc["t_ms"]))
            first.append(np.asarray(inputs[0], dtype=np.float64))
    for name, (times, first) in by_aircraft.items():
        style = styles.get((i, name))
        # held until the next solve; the last one until the end of the run at most
        end_ms = min(times[-1] + period_ms, int(r.plant_times_ms[-1]))
        t = time.of([*times, max(end_ms, times[-1])])
        u = np.vstack([*first, first[-1]])
        for ax, values, what in (
            (accel_ax, u[:, 0], "accel"),
            (turn_ax, np.degrees(u[:, 1]), "turn"),
        ):
            (line,) = ax.plot(
                t,
                values,
                color=style.colour if style else "grey",
                linestyle=":",
                linewidth=1.6,
                drawstyle="steps-post",
                label=f"{style.label if style else name} · global plan"
                if what == "accel"
                else None,
            )
            line.set_gid(f"global-input:{what}:{i}:{name}")
    return bool(by_aircraft)


def controls(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """Speed, heading (deg) and the applied inputs α (m/s²) and β (deg/s) over time."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_controls_figure(run_list, _labels(run_list, labels)), out, fmt)


# --------------------------------------------------------------------------------------------
# compute


def _compute_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=(10, 5.5), layout="constrained")
    ax = fig.add_subplot()
    time = _time_axis(runs)
    several = len(runs) > 1
    periods: dict[int, tuple[list[str], str]] = {}  # period → its layers, the line's colour
    for i, r in enumerate(runs):
        prefix = f"{labels[i]} · " if several else ""
        for m, x in enumerate(r.layers):
            layer, role, period_ms = x.layer, x.role, x.period_ms
            colour = _COLOURS[(i if several else m) % len(_COLOURS)]
            names, _ = periods.setdefault(period_ms, ([], "grey" if several else colour))
            if layer not in names:
                names.append(layer)
            solves = [s for s in r.solves if s.key == x.key]
            t = time.of([s.t_ms for s in solves])
            seconds = np.array([s.total_time_s for s in solves], dtype=float)
            ax.plot(
                t,
                seconds,
                linestyle="",
                marker=_MARKERS[m % len(_MARKERS)],
                markersize=4,
                markeredgewidth=0,
                color=colour,
                alpha=0.75,
                label=f"{prefix}{layer} ({role}): {len(solves)} solves",
            )
            failed = [k for k, s in enumerate(solves) if s.failed]
            if failed:
                ax.plot(
                    t[failed],
                    seconds[failed],
                    linestyle="",
                    marker="x",
                    color="black",
                    markersize=7,
                    label=f"{prefix}{layer}: failed solves",
                )
    for period_ms, (names, colour) in periods.items():
        ax.axhline(period_ms / 1000.0, color=colour, linestyle="--", linewidth=1.0)
        # named on the line itself: several layers can share a period
        ax.annotate(
            f"period {period_ms / 1000:g} s: {', '.join(names)}",
            (0.995, period_ms / 1000.0),
            xycoords=("axes fraction", "data"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="right",
            va="bottom",
            fontsize=8,
            color=colour if colour != "grey" else "#555555",
        )
    ax.set_yscale("log")
    ax.set_xlabel(time.label)
    ax.set_ylabel("solve time, wall clock (s)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    _title(fig, runs, labels, "solve time per solve and layer (dashed: the layer's period)")
    _legend(fig, ax)
    return fig


def compute(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """The wall time of every solve per layer over simulated time (log scale), with each
    layer's period as a reference: a solve above its line did not finish in real time."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_compute_figure(run_list, _labels(run_list, labels)), out, fmt)


# --------------------------------------------------------------------------------------------

KINDS: Final[Mapping[str, Callable[[Runs, Path, Sequence[str] | None], Figure]]] = {
    "trajectory": trajectory,
    "clearance": clearance,
    "separation": separation,
    "controls": controls,
    "compute": compute,
}


def plot(kind: str, runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """The plot ``kind`` (one of :data:`KINDS`) of ``runs``, written to ``out``."""
    draw = KINDS.get(kind)
    if draw is None:
        raise ValueError(f"unknown plot kind '{kind}': expected one of {', '.join(KINDS)}")
    return draw(runs, out, labels)
