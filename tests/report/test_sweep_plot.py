"""The sweep's picture: reductions against the swept value, medians of repeats with their range."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.container import ErrorbarContainer
from matplotlib.figure import Figure

from atcctl.model.grid import PointResult, SweepResult, grid, parse_axis
from atcctl.model.results import LayerCompute
from atcctl.report.sweep_plot import si_unit, sweep_plot
from atcctl.sweep import sweep
from tests.conftest import made_up_result
from tests.test_sweep import SMALL


@pytest.fixture(scope="module")
def repeats(tmp_path_factory: pytest.TempPathFactory) -> list[SweepResult]:
    out = tmp_path_factory.mktemp("sweeps")
    axis = [parse_axis("rough.period=60,120")]
    results = []
    for k in range(3):
        (out / str(k)).mkdir()
        results.append(sweep(SMALL, "small.atc", "blc", axis, 2, out / str(k)))
    return results


def reductions_of(result: SweepResult) -> list[float]:
    values = []
    for r in result.points:
        assert r.result is not None
        assert r.result.reduction_vs_sl_ac is not None
        values.append(100 * r.result.reduction_vs_sl_ac)
    return values


def test_repeats_plot_their_median_with_their_range(
    repeats: list[SweepResult], tmp_path: Path
) -> None:
    fig = sweep_plot(repeats, tmp_path / "s.png", "small")
    top, bottom = fig.axes
    (bars,) = [c for c in top.containers if isinstance(c, ErrorbarContainer)]
    line, _, _ = bars.lines
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    per_point = np.array([reductions_of(r) for r in repeats])  # repeats × points
    np.testing.assert_array_equal(x, [60.0, 120.0])
    np.testing.assert_allclose(y, np.median(per_point, axis=0))
    (segments,) = bars.lines[2]
    spans = [tuple(sorted(s[:, 1])) for s in segments.get_segments()]
    for (low, high), column in zip(spans, per_point.T, strict=True):
        assert (low, high) == pytest.approx((column.min(), column.max()))
    legend = top.get_legend()
    assert legend is not None and "median of 3" in legend.get_texts()[0].get_text()
    assert bottom.get_xlabel() == "rough.period (s)"
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_one_sweep_plots_its_own_values(repeats: list[SweepResult], tmp_path: Path) -> None:
    fig = sweep_plot(repeats[0], tmp_path / "one.png", "small")
    (bars,) = [c for c in fig.axes[0].containers if isinstance(c, ErrorbarContainer)]
    _, y = bars.lines[0].get_data()
    np.testing.assert_allclose(np.asarray(y, dtype=float), reductions_of(repeats[0]))
    assert not bars.has_yerr


@pytest.mark.parametrize(
    ("text", "unit"),
    [
        ("rough.period=60", "s"),
        ("blc.setpoints.radius=5km", "m"),
        ("AC1.speed=200", "m/s"),
        ("rough.turn=0.01", "rad/s"),
        ("rough.horizon=8", None),
    ],
)
def test_the_axis_unit_is_the_settings_si_unit(text: str, unit: str | None) -> None:
    assert si_unit(parse_axis(text)) == unit


def made_up(reductions: dict[int, float | None]) -> SweepResult:
    """A sweep of rough.period=60,90,120 whose points (by index) have these reductions."""
    axis = parse_axis("rough.period=60,90,120")
    points = {p.index: p for p in grid([axis])}
    layer = LayerCompute("rough", "global", 60.0, 4, 1, 1, 0.01, 0.01, 0.02, 0, 0, 0.02 / 60)
    return SweepResult(
        [axis],
        [
            PointResult(points[k], made_up_result(reduction=r, layers=(layer,)))
            for k, r in reductions.items()
        ],
        {},
    )


def plotted(fig: Figure) -> tuple[list[float], list[float]]:
    (bars,) = [c for c in fig.axes[0].containers if isinstance(c, ErrorbarContainer)]
    x, y = bars.lines[0].get_data()
    return list(np.asarray(x, dtype=float)), list(np.asarray(y, dtype=float))


def test_repeats_are_matched_by_grid_point_and_stopped_runs_left_out(tmp_path: Path) -> None:
    whole = made_up({0: 0.1, 1: 0.2, 2: 0.3})
    stopped_early = made_up({0: 0.1, 2: 0.3})  # point 1 never ran
    with_a_stopped_run = made_up({0: 0.1, 1: None, 2: 0.5})  # point 1 stopped: no reduction
    fig = sweep_plot([whole, stopped_early, with_a_stopped_run], tmp_path / "m.png", "made up")
    x, y = plotted(fig)
    assert x == [60.0, 90.0, 120.0]
    assert y == pytest.approx([10.0, 20.0, 30.0])  # 90: the one run that has it, not 25
    only_stopped = made_up({0: 0.1, 1: None, 2: 0.3})
    x, y = plotted(sweep_plot(only_stopped, tmp_path / "s.png", "made up"))
    assert x == [60.0, 120.0] and y == pytest.approx([10.0, 30.0])
