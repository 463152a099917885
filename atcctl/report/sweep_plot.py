"""The sweep's picture (thesis figs. 27, 30): eq. 29's reduction and each layer's mean and max
solve time against the swept value."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from atcctl.sweep import SweepResult


def _number(text: str) -> float | None:
    """A bare number (the sweep's SI value); None for a value written with its unit."""
    try:
        return float(text)
    except ValueError:
        return None


def sweep_plot(result: SweepResult, path: Path, title: str) -> Figure:
    """Against the first axis's values (the other axes, if any, as separate lines)."""
    axis = result.axes[0]
    # Bare numbers are plotted at their value; values written with units at their position in
    # the grid, labelled as written (60s and 2min must not plot at 60 and 2).
    numeric = all(_number(v) is not None for v in axis.values)
    position = {v: _number(v) or 0.0 if numeric else float(k) for k, v in enumerate(axis.values)}
    fig = Figure(figsize=(8, 6), constrained_layout=True)
    top, bottom = fig.subplots(2, 1, sharex=True)
    groups: dict[tuple[tuple[str, str], ...], list[tuple[float, dict[str, Any]]]] = {}
    for r in result.points:
        x = position[r.point.settings[0][1]]
        if r.result is None:
            continue
        groups.setdefault(r.point.settings[1:], []).append((x, r.result))
    for rest, rows in groups.items():
        rows.sort(key=lambda row: row[0])
        label = ", ".join(f"{k}={v}" for k, v in rest)
        xs = [x for x, _ in rows]
        reductions = [doc["reduction_vs_sl_ac"] for _, doc in rows]
        if all(isinstance(v, float) for v in reductions):
            top.plot(xs, [100 * v for v in reductions], "o-", label=label or "reduction")
        for role in ("global", "local", "single"):
            means, maxes, have = [], [], []
            for x, doc in rows:
                layer = next((y for y in doc["compute"]["layers"] if y["role"] == role), None)
                if layer is not None:
                    have.append(x)
                    means.append(1000 * layer["mean_s"])
                    maxes.append(1000 * layer["max_s"])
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
    bottom.set_ylabel("solve time per solve, ms")
    bottom.set_yscale("log")
    bottom.yaxis.set_major_formatter(ScalarFormatter())
    bottom.set_xlabel(f"{axis.label} (SI units)" if numeric else axis.label)
    if not numeric:
        bottom.set_xticks(list(position.values()), list(position.keys()))
    bottom.grid(True, which="both", alpha=0.3)
    if bottom.get_legend_handles_labels()[0]:
        bottom.legend(fontsize="small")
    fig.suptitle(title)
    fig.savefig(path, dpi=120)
    return fig
