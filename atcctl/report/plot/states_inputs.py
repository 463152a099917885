"""The controls picture (thesis figs. 13, 24): each aircraft's speed and heading, and the
applied inputs α (acceleration) and β (turn rate) over time; where a log has a global layer,
the first input of each of its plans beside the applied one (figs. 21–22).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from atcctl.io.mcap_log import LoggedRun
from atcctl.report.plot.figure import Styles, TimeAxis, legend, series_styles, time_axis, title
from atcctl.report.plot.runlog import FloatArray, global_plans


def _heading_deg(h: FloatArray) -> FloatArray:
    """Headings unwrapped (no jumps at north), starting within [0, 360) degrees."""
    out = np.full_like(h, np.nan)
    ok = np.isfinite(h)
    if ok.any():
        unwrapped = np.degrees(np.unwrap(h[ok]))
        out[ok] = unwrapped - 360.0 * math.floor(unwrapped[0] / 360.0)
    return out


def controls_figure(runs: Sequence[LoggedRun], labels: Sequence[str]) -> Figure:
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    time = time_axis(runs)
    styles = series_styles(runs, labels)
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
    title(fig, runs, labels, what)
    legend(fig, axes[2] if planned else axes[0])
    return fig


def _draw_global_inputs(
    accel_ax: Axes, turn_ax: Axes, r: LoggedRun, i: int, styles: Styles, time: TimeAxis
) -> bool:
    """The global layer's first planned input of each solve, held over its period (dotted):
    where it differs from the applied one, the two levels disagree (thesis Figs. 21–22)."""
    plans = global_plans(r)
    for name, mine in plans.by_aircraft.items():
        style = styles.get((i, name))
        times = mine.times_ms
        # held until the next solve; the last one until the end of the run at most
        end_ms = min(times[-1] + plans.period_ms, int(r.plant_times_ms[-1]))
        t = time.of([*times, max(end_ms, times[-1])])
        first = [u[0] for u in mine.inputs]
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
    return bool(plans.by_aircraft)
