"""Figures of run logs, drawn with matplotlib without a screen (thesis figs. 7–41): the public
entry points, one function per kind, and :data:`KINDS` and :func:`plot` to pick one by name.

Each kind is a function of one or more :class:`~atcctl.io.mcap_log.LoggedRun` and an output file
(``.png`` or ``.svg``, by suffix). It writes the figure and returns it, so that a caller can look
at what was drawn; with no file (``out=None``: the Python API's ``Result.plot``) it only returns
it. Several logs are overlaid: one colour per log, and a legend naming each log's controller.

    trajectory   plant paths (km, equal scale), forbidden areas, starts and destinations, setpoint
                 circles and the global plan where the log has them (figs. 7, 10, 12, 31, 34)
    clearance    signed distance to the nearest forbidden-area boundary, negative inside (fig. 9)
    separation   distance of every pair, with the separation minimum (figs. 38, 41)
    controls     speed, heading and the applied inputs α and β (figs. 13, 24)
    compute      solve time of every solve per layer, with the layer's period (fig. 33)

The package's modules:

    runlog         what the pictures read from a log, one small function per thing (numpy only)
    figure         what every figure shares: colours, series styles, time axis, title, legend,
                   panels, and saving (the same log gives the same PNG and SVG bytes)
    trajectories   the trajectory picture and its framing
    distances      clearance and separation
    states_inputs  controls
    solve_times    compute

Importing this package does not import matplotlib (the command line must start fast): each
entry point imports the module that draws its kind when it is called.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Final

from atcctl.io.mcap_log import LoggedRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "GLOBAL_PLAN_INSTANTS",
    "KINDS",
    "MAX_SETPOINT_UPDATES",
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
# how much a trajectory draws (read by trajectories.py)
MAX_SETPOINT_UPDATES: Final = 12  # setpoint updates drawn per figure: every k-th one beyond
GLOBAL_PLAN_INSTANTS: Final = 5  # global plans drawn per log and aircraft

Runs = LoggedRun | Sequence[LoggedRun]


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


FigureOf = Callable[[Sequence[LoggedRun], Sequence[str]], "Figure"]


def _draw(
    figure_of: FigureOf, runs: Runs, out: Path | None, labels: Sequence[str] | None
) -> Figure:
    """The figure of ``runs`` (after checking the file name and the labels), written to ``out``
    unless it is None."""
    from atcctl.report.plot.figure import save

    fmt = None if out is None else check_output(out)
    run_list = _as_list(runs)
    fig = figure_of(run_list, _labels(run_list, labels))
    return fig if out is None or fmt is None else save(fig, out, fmt)


def trajectory(runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None) -> Figure:
    """The plant paths of every aircraft, forbidden areas to scale, starts (●) and destinations
    (★), and where a log has them its setpoint circles and a few of its global plans."""
    from atcctl.report.plot.trajectories import trajectory_figure

    return _draw(trajectory_figure, runs, out, labels)


def clearance(runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None) -> Figure:
    """Each aircraft's distance to the nearest forbidden-area boundary over time, negative
    inside; with no areas, a figure whose title says so."""
    from atcctl.report.plot.distances import clearance_figure

    return _draw(clearance_figure, runs, out, labels)


def separation(runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None) -> Figure:
    """The distance of every pair of aircraft over time, with the separation minimum and each
    log's closest approach; ValueError when no log has two aircraft."""
    from atcctl.report.plot.distances import separation_figure

    return _draw(separation_figure, runs, out, labels)


def controls(runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None) -> Figure:
    """Speed, heading (deg) and the applied inputs α (m/s²) and β (deg/s) over time."""
    from atcctl.report.plot.states_inputs import controls_figure

    return _draw(controls_figure, runs, out, labels)


def compute(runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None) -> Figure:
    """The wall time of every solve per layer over simulated time (log scale), with each
    layer's period as a reference: a solve above its line did not finish in real time."""
    from atcctl.report.plot.solve_times import compute_figure

    return _draw(compute_figure, runs, out, labels)


KINDS: Final[Mapping[str, Callable[[Runs, Path | None, Sequence[str] | None], Figure]]] = {
    "trajectory": trajectory,
    "clearance": clearance,
    "separation": separation,
    "controls": controls,
    "compute": compute,
}


def plot(
    kind: str, runs: Runs, out: Path | None = None, labels: Sequence[str] | None = None
) -> Figure:
    """The plot ``kind`` (one of :data:`KINDS`) of ``runs``, written to ``out`` unless it is
    None."""
    draw = KINDS.get(kind)
    if draw is None:
        raise ValueError(f"unknown plot kind '{kind}': expected one of {', '.join(KINDS)}")
    return draw(runs, out, labels)
