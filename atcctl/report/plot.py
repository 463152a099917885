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

Figures are built on :class:`matplotlib.figure.Figure` directly: no pyplot, no global state, no
backend to select.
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
MAX_SETPOINT_UPDATES: Final = 12  # setpoint updates drawn per log: every k-th one beyond this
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
_MARKERS: Final = ("o", "^", "s", "D", "v", "P")
_AREA_COLOUR: Final = "#c0392b"
_KM: Final = 1000.0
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
    # no date in SVGs: the same log always gives the same file
    metadata = {"Date": None} if fmt == "svg" else None
    fig.savefig(out, format=fmt, dpi=DPI, metadata=metadata)
    return fig


# --------------------------------------------------------------------------------------------
# trajectory


def _trajectory_size(runs: Sequence[LoggedRun]) -> tuple[float, float]:
    """A figure size whose axes box has roughly the data's aspect ratio, within bounds."""
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    for r in runs:
        xs.append(r.states[..., 0].ravel())
        ys.append(r.states[..., 1].ravel())
        for a in r.model.get("aircraft", []):
            for p in (a["position"], a["destination"]):
                xs.append(np.array([p["x"]]))
                ys.append(np.array([p["y"]]))
    for _, x, y, radius in _areas(runs):
        xs.append(np.array([x - radius, x + radius]))
        ys.append(np.array([y - radius, y + radius]))
    x_all, y_all = np.concatenate(xs), np.concatenate(ys)
    finite = np.isfinite(x_all) & np.isfinite(y_all)
    if not finite.any():
        return 10.0, 6.0
    dx = max(float(np.ptp(x_all[finite])), 1.0)
    dy = max(float(np.ptp(y_all[finite])), 1.0)
    aspect = dy / dx
    if aspect <= 1:
        return 10.0, min(max(8.5 * aspect, 3.0), 7.5) + 2.2
    return min(max(7.5 / aspect, 4.5), 8.5) + 1.5, 9.7


def _ordinal(k: int) -> str:
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def _every(n: int, most: int) -> int:
    return max(1, math.ceil(n / most))


def _trajectory_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=_trajectory_size(runs), layout="constrained")
    ax = fig.add_subplot()
    styles = _series_styles(runs, labels)
    paths: list[Any] = []  # legend entries: the paths first, then what else is drawn
    handles: list[Any] = []

    areas = _areas(runs)
    if areas:
        ax.add_collection(
            PatchCollection(
                [Circle((x / _KM, y / _KM), radius / _KM) for _, x, y, radius in areas],
                facecolor=_AREA_COLOUR,
                edgecolor=_AREA_COLOUR,
                alpha=0.25,
                linewidth=1.0,
                zorder=1,
            )
        )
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
        k = _draw_setpoints(ax, r, i, styles)
        if k is not None:
            setpoint_note = k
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

    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x, east (km)")
    ax.set_ylabel("y, north (km)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    _title(fig, runs, labels, "trajectories")
    _legend(fig, ax, paths + handles)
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
    ax: Axes, r: LoggedRun, i: int, styles: Mapping[tuple[int, str], _Style]
) -> int | None:
    """The setpoint circles of every k-th update; k, or None when the log has none."""
    if not r.setpoints:
        return None
    k = _every(len(r.setpoints), MAX_SETPOINT_UPDATES)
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
        ax.add_collection(
            PatchCollection(
                patches,
                facecolor="none",
                edgecolor=style.colour if style else "grey",
                linewidth=0.6,
                alpha=0.8,
                zorder=3,
            )
        )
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
            ax.plot(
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
    result: FloatArray = np.min(np.hypot(offsets[..., 0], offsets[..., 1]) - radii, axis=2)
    return result


def _clearance_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=(10, 5.5), layout="constrained")
    ax = fig.add_subplot()
    areas = _areas(runs)
    time = _time_axis(runs)
    ax.set_xlabel(time.label)
    ax.set_ylabel("distance to nearest forbidden area (km)")
    if not areas:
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
    styles = _series_styles(runs, labels)
    for i, r in enumerate(runs):
        d = _clearance_m(r, [a for a in areas if a in _areas([r])]) / _KM
        for j, name in enumerate(r.names):
            style = styles[i, name]
            ax.plot(
                time.of(r.plant_times_ms),
                d[:, j],
                color=style.colour,
                linestyle=style.linestyle,
                linewidth=1.4,
                label=style.label,
            )
    ax.axhline(0.0, color="black", linewidth=1.0, label="area boundary")
    low = ax.get_ylim()[0]
    if low < 0:
        ax.axhspan(low, 0.0, color=_AREA_COLOUR, alpha=0.12, linewidth=0, label="inside an area")
        ax.set_ylim(bottom=low)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    _title(fig, runs, labels, "clearance from forbidden areas (negative: inside)")
    _legend(fig, ax)
    return fig


def clearance(runs: Runs, out: Path, labels: Sequence[str] | None = None) -> Figure:
    """Each aircraft's distance to the nearest forbidden-area boundary over time, negative
    inside; with no areas, a figure whose title says so."""
    fmt = check_output(out)
    run_list = _as_list(runs)
    return _save(_clearance_figure(run_list, _labels(run_list, labels)), out, fmt)


def _separation_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    if max(len(r.names) for r in runs) < 2:
        raise ValueError("separation needs two aircraft")
    fig = Figure(figsize=(10, 5.5), layout="constrained")
    ax = fig.add_subplot()
    time = _time_axis(runs)
    pairs_max = max(len(r.names) * (len(r.names) - 1) // 2 for r in runs)
    minima: list[float] = []
    for i, r in enumerate(runs):
        t = time.of(r.plant_times_ms)
        closest: tuple[float, float] | None = None
        for p, (a, b) in enumerate(combinations(range(len(r.names)), 2)):
            d = np.hypot(*(r.states[:, a, :2] - r.states[:, b, :2]).T) / _KM
            pair = f"{r.names[a]}–{r.names[b]}"
            if len(runs) == 1:
                colour, style, label = _COLOURS[p % len(_COLOURS)], "-", pair
            else:
                colour = _COLOURS[i % len(_COLOURS)]
                style = _LINESTYLES[p % len(_LINESTYLES)]
                label = f"{labels[i]} · {pair}" if pairs_max > 1 else labels[i]
            ax.plot(t, d, color=colour, linestyle=style, linewidth=1.4, label=label)
            if np.isfinite(d).any():
                k = int(np.nanargmin(d))
                if closest is None or d[k] < closest[1]:
                    closest = (float(t[k]), float(d[k]))
        if closest is not None:
            ax.plot(
                *closest,
                "v",
                color=_COLOURS[i % len(_COLOURS)] if len(runs) > 1 else "black",
                markersize=8,
                zorder=5,
                label=f"{labels[i] + ': ' if len(runs) > 1 else ''}closest {closest[1]:.2f} km",
            )
    for r in runs:
        minimum = r.model.get("settings", {}).get("separation_m")
        if minimum is not None and float(minimum) not in minima:
            minima.append(float(minimum))
            ax.axhline(
                float(minimum) / _KM,
                color=_AREA_COLOUR,
                linewidth=1.2,
                linestyle="--",
                label=f"separation minimum {float(minimum) / _KM:.2f} km",
            )
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel(time.label)
    ax.set_ylabel("distance between aircraft (km)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    _title(fig, runs, labels, "pairwise separation")
    _legend(fig, ax)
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
    axes[-1].set_xlabel(time.label)
    _title(fig, runs, labels, "states and applied inputs")
    _legend(fig, axes[0])
    return fig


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
    periods: dict[tuple[str, int], str] = {}  # one reference line per layer and period
    for i, r in enumerate(runs):
        prefix = f"{labels[i]} · " if several else ""
        for m, x in enumerate(r.layers):
            layer, role, period_ms = str(x["layer"]), str(x["role"]), int(x["period_ms"])
            colour = _COLOURS[(i if several else m) % len(_COLOURS)]
            periods.setdefault((layer, period_ms), "grey" if several else colour)
            solves = [s for s in r.solves if s["layer"] == layer and s["role"] == role]
            t = time.of([s["t_ms"] for s in solves])
            seconds = np.array([s.get("total_time_s", math.nan) for s in solves], dtype=float)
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
            failed = [k for k, s in enumerate(solves) if s.get("failed")]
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
    for (layer, period_ms), colour in periods.items():
        ax.axhline(
            period_ms / 1000.0,
            color=colour,
            linestyle="--",
            linewidth=1.0,
            label=f"period of {layer}: {period_ms / 1000:g} s",
        )
    ax.set_yscale("log")
    ax.set_xlabel(time.label)
    ax.set_ylabel("solve time, wall clock (s)")
    ax.grid(True, which="both", linewidth=0.4, alpha=0.4)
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
