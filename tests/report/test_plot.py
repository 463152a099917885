"""``atcctl.report.plot`` and ``atcctl plot``: every kind writes a picture that is not blank,
several logs are overlaid, and the command's exit codes; ``compare --plots``."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.lines import Line2D
from numpy.typing import NDArray
from typer.testing import CliRunner, Result

import atcctl
from atcctl.cli import PlotKind, app
from atcctl.io.mcap_log import LoggedRun, read_log
from atcctl.lang.compile import compile_source
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import Scenario
from atcctl.report import plot
from atcctl.sim.run import run

KM = 1000.0

# head_on.atc shortened to 6 minutes (it is resolved by then) and cut to its bi-level controller
HEAD_ON = """
scenario "Short head-on" { duration 6 min  step 5 s  separation 5 nm }
aircraft AC1 { position (0, 0) km    heading 90 deg   speed 200 m/s  destination (100, 0) km }
aircraft AC2 { position (100, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
layer rough {
    period 30 s;  horizon 8
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
    separation on
}
layer detailed extends rough { period 10 s;  horizon 6;  separation off }
controller blc { global rough  local detailed  setpoints { count 2  radius 2 km } }
"""

# one aircraft and a forbidden area across its direct path
OBSTACLE = """
scenario "Short obstacle" { duration 8 min  step 5 s }
aircraft AC1 { position (0, 0) km  heading 90 deg  speed 250 m/s  destination (150, 0) km }
forbidden wall { center (60, 5) km  radius 15 km }
layer rough {
    period 60 s;  horizon 4
    speed 250 m/s;  accel 0 m/s2;  turn ±1 deg/s
    weights { destination 1e-4 }
}
layer detailed extends rough { period 20 s;  horizon 6 }
controller blc { global rough  local detailed  setpoints { count 2  every 60 s  radius 3 km } }
"""

runner = CliRunner()


def compiled(source: str, name: str) -> Scenario:
    result = compile_source(source, name)
    assert result.scenario is not None, [d.message for d in result.diagnostics]
    return result.scenario


def logged(scenario: Scenario, controller: str, directory: Path) -> Path:
    spec = derive_controller(scenario, controller)
    assert spec is not None
    path = directory / f"{Path(scenario.path).stem}.{controller}.mcap"
    run(scenario, spec, path)
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Logs of the head-on (blc, sl-ac) and the obstacle (blc, sl-rc) cases."""
    directory = tmp_path_factory.mktemp("logs")
    head_on = compiled(HEAD_ON, "head_on.atc")
    obstacle = compiled(OBSTACLE, "obstacle.atc")
    return {
        "head_on.blc": logged(head_on, "blc", directory),
        "head_on.sl-ac": logged(head_on, "sl-ac", directory),
        "obstacle.blc": logged(obstacle, "blc", directory),
        "obstacle.sl-rc": logged(obstacle, "sl-rc", directory),
    }


@pytest.fixture(scope="module")
def runs(logs: dict[str, Path]) -> dict[str, LoggedRun]:
    return {name: read_log(path) for name, path in logs.items()}


def check_picture(path: Path, min_width: int = 600, min_height: int = 400) -> None:
    """A PNG of some size that is not one flat colour."""
    image = imread(path)
    height, width = image.shape[:2]
    assert width >= min_width and height >= min_height, (width, height)
    assert float(np.var(image[..., :3])) > 0


def check_svg(path: Path) -> None:
    text = path.read_text()
    assert text.startswith("<?xml") and "<svg" in text and text.rstrip().endswith("</svg>")
    assert len(text) > 5000


def gids(fig: Figure, prefix: str) -> list[str]:
    """The gids of the lines and collections drawn whose gid starts with ``prefix``: plant
    paths are path:LOG:AIRCRAFT, setpoint circles setpoints:LOG:AIRCRAFT, global plans
    plan:LOG:AIRCRAFT and the forbidden areas forbidden."""
    artists = [a for ax in fig.axes for a in [*ax.get_lines(), *ax.collections]]
    return [str(a.get_gid()) for a in artists if str(a.get_gid()).startswith(prefix)]


def legend(fig: Figure) -> list[str]:
    return [t.get_text() for t in fig.legends[0].get_texts()]


def labelled(fig: Figure, start: str) -> list[Line2D]:
    return [x for x in fig.axes[0].get_lines() if str(x.get_label()).startswith(start)]


def ydata(line: Line2D) -> NDArray[np.float64]:
    return np.asarray(line.get_ydata(), dtype=np.float64)


# --------------------------------------------------------------------------------------------
# Every kind


@pytest.mark.parametrize("kind", list(plot.KINDS))
def test_every_kind_draws_two_aircraft_and_two_logs(
    kind: str, runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    both = [runs["head_on.blc"], runs["head_on.sl-ac"]]
    png, svg = tmp_path / f"{kind}.png", tmp_path / f"{kind}.svg"
    fig = plot.plot(kind, both, png)
    assert isinstance(fig, Figure)
    check_picture(png, min_height=300 if kind == "clearance" else 400)
    plot.plot(kind, both, svg)
    check_svg(svg)
    title = fig.get_suptitle()
    assert "Short head-on" in title and "blc" in title and "sl-ac" in title


@pytest.mark.parametrize("kind", [k for k in plot.KINDS if k != "separation"])
def test_every_kind_but_separation_draws_one_aircraft(
    kind: str, runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    png = tmp_path / f"{kind}.png"
    plot.plot(kind, runs["obstacle.blc"], png)
    check_picture(png)


def test_a_trajectory_of_two_logs_has_a_path_per_log_and_aircraft(
    runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    fig = plot.trajectory([runs["obstacle.blc"], runs["obstacle.sl-rc"]], tmp_path / "t.png")
    assert gids(fig, "path:") == ["path:0:AC1", "path:1:AC1"]
    assert len(labelled(fig, "blc: AC1 path")) == len(labelled(fig, "sl-rc: AC1 path")) == 1
    assert legend(fig)[:2] == ["blc", "sl-rc"]
    assert {"forbidden area", "start", "destination"} <= set(legend(fig))
    fig = plot.trajectory([runs["head_on.blc"], runs["head_on.sl-ac"]], tmp_path / "h.png")
    assert gids(fig, "path:") == ["path:0:AC1", "path:0:AC2", "path:1:AC1", "path:1:AC2"]


def test_two_logs_of_one_controller_are_numbered(
    runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    r = runs["obstacle.blc"]
    fig = plot.trajectory([r, r], tmp_path / "t.png")
    assert legend(fig)[:2] == ["blc (1)", "blc (2)"]
    fig = plot.trajectory([r, r], tmp_path / "t.png", labels=["old", "new"])
    assert legend(fig)[:2] == ["old", "new"]


def test_the_same_log_gives_the_same_bytes(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    for suffix in (".png", ".svg"):
        a, b = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
        plot.trajectory(runs["head_on.blc"], a)
        plot.trajectory(runs["head_on.blc"], b)
        assert a.read_bytes() == b.read_bytes()


def test_a_trajectory_is_to_scale_in_km(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    fig = plot.trajectory(runs["obstacle.blc"], tmp_path / "t.png")
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    assert "km" in ax.get_xlabel() and "km" in ax.get_ylabel()
    (path,) = labelled(fig, "blc: AC1 path")
    x = np.asarray(path.get_xdata(), dtype=np.float64)
    assert x[0] == 0.0 and 100 < np.nanmax(x) < 150  # km: 250 m/s for 8 minutes is 120 km
    (areas,) = [c for c in ax.collections if c.get_gid() == "forbidden"]
    (wall,) = areas.get_paths()
    box = wall.get_extents()
    assert (box.x0, box.x1, box.y0, box.y1) == pytest.approx((45, 75, -10, 20), abs=1e-6)


def test_a_bilevel_trajectory_shows_setpoints_and_the_global_plan(
    runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    fig = plot.trajectory(runs["obstacle.blc"], tmp_path / "t.png")
    assert gids(fig, "setpoints:") == ["setpoints:0:AC1"]
    assert 1 < len(gids(fig, "plan:0:AC1")) <= plot.GLOBAL_PLAN_INSTANTS
    assert "setpoint circles" in legend(fig)
    assert any(t.startswith("global plan") for t in legend(fig))
    fig = plot.trajectory(runs["obstacle.sl-rc"], tmp_path / "t.png")
    assert gids(fig, "setpoints:") == gids(fig, "plan:") == []
    assert not any(t.startswith(("setpoint", "global plan")) for t in legend(fig))


def test_many_setpoint_updates_are_thinned(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    r = runs["obstacle.blc"]
    many = dataclasses.replace(r, setpoints=r.setpoints * 10)
    assert len(many.setpoints) > plot.MAX_SETPOINT_UPDATES
    fig = plot.trajectory(many, tmp_path / "t.png")
    k = -(-len(many.setpoints) // plot.MAX_SETPOINT_UPDATES)
    assert f"setpoint circles (every {k}th update)" in legend(fig)
    (circles,) = [c for c in fig.axes[0].collections if c.get_gid() == "setpoints:0:AC1"]
    points = len(many.setpoints[0].times_ms)
    assert len(circles.get_paths()) == len(many.setpoints[::k]) * points


def test_clearance_is_negative_inside_an_area(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    r = runs["obstacle.sl-rc"]
    # put the aircraft 2 km deep into the wall (centre (60, 5) km, radius 15 km) at one step
    states = r.states.copy()
    states[3, 0, :2] = (60 * KM, 5 * KM - 13 * KM)
    fig = plot.clearance(dataclasses.replace(r, states=states), tmp_path / "c.png")
    (line,) = labelled(fig, "AC1")
    y = ydata(line)
    assert y[3] == pytest.approx(-2.0)
    assert y[0] == pytest.approx(np.hypot(60, 5) - 15)
    assert str(line.get_label()) == "AC1 (min -2.00 km)"
    (zero,) = labelled(fig, "area boundary")
    assert list(ydata(zero)) == [0.0, 0.0]


def test_clearance_without_areas_says_so(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    fig = plot.clearance(runs["head_on.blc"], tmp_path / "c.png")
    assert "no forbidden areas" in fig.get_suptitle()
    check_picture(tmp_path / "c.png", min_height=300)


def test_separation_draws_the_minimum(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    fig = plot.separation(runs["head_on.blc"], tmp_path / "s.png")
    (minimum,) = labelled(fig, "separation minimum 9.26 km")
    assert ydata(minimum)[0] == pytest.approx(9.26)
    (pair,) = labelled(fig, "AC1–AC2")
    assert ydata(pair)[0] == pytest.approx(100.0)
    (closest,) = labelled(fig, "closest ")
    assert ydata(closest)[0] == pytest.approx(np.nanmin(ydata(pair)))


def test_separation_needs_two_aircraft(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="separation needs two aircraft"):
        plot.separation(runs["obstacle.blc"], tmp_path / "s.png")
    assert not (tmp_path / "s.png").exists()


def test_compute_has_a_period_line_per_layer(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    fig = plot.compute(runs["head_on.blc"], tmp_path / "c.png")
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    notes = sorted(t.get_text() for t in ax.texts)
    assert notes == ["period 10 s: detailed", "period 30 s: rough"]
    solves = runs["head_on.blc"].solves
    n_rough = sum(s.layer == "rough" for s in solves)
    assert f"rough (global): {n_rough} solves" in legend(fig)
    assert f"detailed (local): {len(solves) - n_rough} solves" in legend(fig)


def test_importing_the_package_does_not_import_matplotlib() -> None:
    """The command line imports atcctl.report.plot; matplotlib loads only when a kind draws."""
    code = "import sys, atcctl.report.plot; print('matplotlib' in sys.modules)"
    here = str(Path(atcctl.__file__).parents[1])  # this tree's atcctl, not an installed one
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert result.stdout.strip() == "False"


def test_an_unknown_suffix_is_a_value_error(runs: dict[str, LoggedRun], tmp_path: Path) -> None:
    for name in ("t.jpg", "t"):
        with pytest.raises(ValueError, match=r"must end in \.png or \.svg"):
            plot.trajectory(runs["obstacle.blc"], tmp_path / name)
    with pytest.raises(ValueError, match="unknown plot kind 'map'"):
        plot.plot("map", runs["obstacle.blc"], tmp_path / "t.png")


# --------------------------------------------------------------------------------------------
# The command line


def invoke(*args: str) -> Result:
    return runner.invoke(app, list(args))


def test_the_cli_kinds_are_the_library_kinds() -> None:
    assert [k.value for k in PlotKind] == list(plot.KINDS)


def test_plot_writes_the_file_and_says_where(logs: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "new" / "h.svg"
    result = invoke("plot", str(logs["head_on.blc"]), str(logs["head_on.sl-ac"]), "-o", str(out))
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == f"plot: {out}"
    check_svg(out)
    out = tmp_path / "c.png"
    result = invoke("plot", str(logs["head_on.blc"]), "-o", str(out), "--kind", "controls")
    assert result.exit_code == 0, result.output
    check_picture(out)


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (("missing.mcap", "-o", "x.png"), 2, "cannot read 'missing.mcap'"),
        (("{blc}", "-o", "x.jpg"), 2, "must end in .png or .svg (found '.jpg')"),
        (("{blc}", "-o", "x.png", "--kind", "map"), 2, "Invalid value for '--kind'"),
        (("{blc}", "-o", "x.png", "--kind", "separation"), 2, "separation needs two aircraft"),
        (("{text}", "-o", "x.png"), 1, "is not an MCAP file"),
    ],
    ids=["missing log", "bad suffix", "wrong kind", "one aircraft", "not a log"],
)
def test_plot_exit_codes(
    args: tuple[str, ...], code: int, message: str, logs: dict[str, Path], tmp_path: Path
) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a log")
    values = {"blc": str(logs["obstacle.blc"]), "text": str(text)}
    argv = [a.format(**values) if a.startswith("{") else a for a in args]
    argv = [str(tmp_path / a) if a.startswith("x.") else a for a in argv]
    result = invoke("plot", *argv)
    assert result.exit_code == code, result.output
    assert message in result.stderr
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.jpg").exists()


@pytest.mark.parametrize(
    ("source", "kinds"),
    [
        # no forbidden area: no clearance plot (it was an empty one)
        (HEAD_ON, ("trajectory", "separation", "compute")),
        (OBSTACLE, ("trajectory", "clearance", "compute")),
    ],
    ids=["two aircraft, no area", "one aircraft, an area"],
)
def test_compare_plots(source: str, kinds: tuple[str, ...], tmp_path: Path) -> None:
    scenario = tmp_path / "case.atc"
    scenario.write_text(source)
    plots = tmp_path / "plots"
    result = invoke(
        "compare",
        str(scenario),
        "--controllers",
        "blc,sl-rc",
        "--out",
        str(tmp_path / "logs"),
        "--plots",
        str(plots),
    )
    assert result.exit_code == 0, result.output
    expected = [plots / f"case.{kind}.png" for kind in kinds]
    assert sorted(plots.iterdir()) == sorted(expected)
    for path in expected:
        assert f"plot: {path}" in result.stdout
        check_picture(path, min_height=300)


def test_plot_output_that_cannot_be_written_is_a_usage_error(
    logs: dict[str, Path], tmp_path: Path
) -> None:
    (tmp_path / "afile").write_text("")
    (tmp_path / "adir.png").mkdir()
    blc = str(logs["obstacle.blc"])
    under_a_file = invoke("plot", blc, "-o", str(tmp_path / "afile" / "x.png"))
    assert under_a_file.exit_code == 2, under_a_file.output
    assert "the picture's directory" in under_a_file.stderr and "cannot be a directory" in (
        under_a_file.stderr
    )
    a_directory = invoke("plot", blc, "-o", str(tmp_path / "adir.png"))
    assert a_directory.exit_code == 2, a_directory.output
    assert "is a directory; give a file name" in a_directory.stderr
    assert "Traceback" not in under_a_file.output + a_directory.output


def test_controls_overlay_the_global_plans_first_inputs(
    runs: dict[str, LoggedRun], tmp_path: Path
) -> None:
    """Thesis Figs. 21–22: a bi-level log's controls plot draws each global solve's first input,
    held over the global period, beside the applied one; a single-level log has none."""
    blc, sl_ac = runs["head_on.blc"], runs["head_on.sl-ac"]
    fig = plot.controls([blc, sl_ac], tmp_path / "c.png", ["blc", "sl-ac"])
    assert gids(fig, "global-input:accel:") == [
        "global-input:accel:0:AC1",
        "global-input:accel:0:AC2",
    ]
    assert len(gids(fig, "global-input:turn:")) == 2
    # the dotted steps are the logged plans' first turn rates, from each solve to the next
    plans = [p for p in blc.plans if p.role == "global"]
    (line,) = [a for a in fig.axes[3].get_lines() if a.get_gid() == "global-input:turn:0:AC1"]
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    assert len(x) == len(plans) + 1
    np.testing.assert_allclose(y[:-1], [np.degrees(p.inputs[0, 0, 1]) for p in plans])
    assert "blc · AC1 · global plan" in legend(fig)
    assert "global plans' first inputs" in fig.get_suptitle()
    single = plot.controls([sl_ac], tmp_path / "s.png")
    assert gids(single, "global-input:") == []
    assert "global plan" not in single.get_suptitle()


def test_compare_plots_that_cannot_be_written_stop_before_running(tmp_path: Path) -> None:
    scenario = tmp_path / "case.atc"
    scenario.write_text(OBSTACLE)
    plots = tmp_path / "plots"
    (plots / "case.trajectory.png").mkdir(parents=True)
    result = invoke(
        "compare", str(scenario), "--controllers", "blc,sl-rc", "--out", str(tmp_path / "logs"),
        "--plots", str(plots),
    )  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "case.trajectory.png' is a directory" in result.stderr
    assert not (tmp_path / "logs").exists() or not list((tmp_path / "logs").iterdir())
