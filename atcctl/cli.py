"""The ``atcctl`` command line: the commands, their options and their help, and nothing else.

Each command hands its work to the module that does it (cli_lint, cli_run, cli_sweep,
cli_expand, cli_scn), imported only when the command runs: ``atcctl --help`` and ``atcctl lint``
never load numpy, scipy, the QP stack or matplotlib (docs/architecture.md, "Start-up"). Only the cli
modules print or choose exit codes.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from atcctl import __version__
from atcctl.cli_common import EXIT_OK

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Air-traffic-control research with bi-level model predictive control.",
    rich_markup_mode=None,
)


class OutputFormat(StrEnum):
    TEXT = "text"
    JSON = "json"


WORKERS_HELP = (
    "Processes that solve each period's independent problems at once (a layer with separation "
    "off has one per aircraft; one with separation on, one per conflict cluster); 1 solves "
    "them in this process. The results are the same bit for bit whatever N is, but for the "
    "measured times (and the delays they decide, with `delay measured`)."
)
# run's and compare's --workers (sweep's has its own default: its points run at once already)
CoresWorkers = Annotated[
    int | None,
    typer.Option(
        "--workers",
        metavar="N",
        help=f"{WORKERS_HELP} Default: the cores this process may use.",
        show_default=False,
    ),
]


class PlotKind(StrEnum):
    """The kinds of atcctl.report.plot.KINDS (kept here: the command's options are read before
    anything draws, and tests/report/test_plot.py checks the two agree)."""

    TRAJECTORY = "trajectory"
    CLEARANCE = "clearance"
    SEPARATION = "separation"
    CONTROLS = "controls"
    COMPUTE = "compute"


def _version(value: bool) -> None:
    if value:
        typer.echo(f"atcctl {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """atcctl: compile, check, run and compare air-traffic scenarios (.atc files)."""


@app.command()
def lint(
    files: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Scenario files (.atc) to check; - reads one from standard input.",
            show_default=False,
        ),
    ] = None,
    output_format: Annotated[
        OutputFormat, typer.Option("--format", help="text (rendered) or json.")
    ] = OutputFormat.TEXT,
    explain: Annotated[
        str | None,
        typer.Option("--explain", metavar="CODE", help="Explain a diagnostic code and exit."),
    ] = None,
) -> None:
    """Check scenario files: syntax, units, names and the thesis's design rules.

    Exit status: 0 when no file has errors (warnings are allowed), 1 when any has, 2 for usage
    errors such as a missing file, 3 for an internal error (a bug: please report it).
    """
    from atcctl.cli_lint import lint_files

    lint_files(files or [], output_format is OutputFormat.JSON, explain)


@app.command("run")
def run_command(
    file: Annotated[Path, typer.Argument(help="The scenario (.atc) to run.")],
    controller: Annotated[
        str | None, typer.Option("--controller", "-c", help="Default: blc, else the only one.")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="The MCAP log (default runs/FILE.NAME.mcap).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
    workers: CoresWorkers = None,
) -> None:
    """Run a scenario with one controller, log it to MCAP and print a summary.

    Ctrl-C stops the run cleanly: the summary of what ran and a valid, finished log.
    """
    from atcctl.cli_run import run_one

    run_one(file, controller, out, as_json, workers)


@app.command()
def compare(
    file: Annotated[Path, typer.Argument(help="The scenario (.atc) to run.")],
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated, e.g. blc,sl-ac,sl-rc,sl-dc.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Directory for the logs.")] = Path(
        "runs"
    ),
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
    plots: Annotated[
        Path | None,
        typer.Option(
            "--plots",
            metavar="DIR",
            help="Also write the trajectory, clearance (with forbidden areas), separation (with "
            "more than one aircraft) and compute plots of all the runs, as DIR/FILE.KIND.png.",
        ),
    ] = None,
    repeat: Annotated[
        int,
        typer.Option(
            "--repeat",
            metavar="N",
            help="Run each controller N times and report each compute figure as the median, with "
            "its range (the trajectories are checked to be the same each time).",
        ),
    ] = 1,
    workers: CoresWorkers = None,
) -> None:
    """Run several controllers on one scenario and compare them side by side (eq. 29's reduction
    against SL-AC when SL-AC is among them). One MCAP log per controller."""
    from atcctl.cli_run import compare_runs

    compare_runs(file, controllers, out, as_json, plots, repeat, workers)


@app.command()
def report(
    log: Annotated[Path, typer.Argument(help="An MCAP log written by run or compare.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
) -> None:
    """The summary of a run, rebuilt from its log alone."""
    from atcctl.cli_run import report_log

    report_log(log, as_json)


@app.command("sweep")
def sweep_command(
    file: Annotated[Path, typer.Argument(help="The scenario (.atc) to sweep.")],
    controller: Annotated[str, typer.Option("--controller", "-c", help="The controller to run.")],
    settings: Annotated[
        list[str],
        typer.Option(
            "--set",
            help="NAME.KEY=V1,V2,… (repeatable; the grid is every combination). A bare number "
            "for a quantity is SI: s, m, m/s, m/s2, rad, rad/s; or write the unit: 60s, 5km.",
        ),
    ],
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Points run at once.")] = 2,
    out: Annotated[Path, typer.Option("--out", "-o", help="Directory for the logs.")] = Path(
        "runs"
    ),
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
    plots: Annotated[
        Path | None, typer.Option("--plots", help="Write the sweep's plot into this directory.")
    ] = None,
    repeat: Annotated[
        int,
        typer.Option(
            "--repeat",
            metavar="N",
            help="Run each grid point (and SL-AC) N times and report each compute figure as "
            "the median, with its range (the trajectories are checked to be the same each time).",
        ),
    ] = 1,
    workers: Annotated[
        int,
        typer.Option(
            "--workers",
            metavar="N",
            help=f"{WORKERS_HELP} Per point: the points already run --jobs at once, so the "
            "default is 1.",
        ),
    ] = 1,
    executor: Annotated[
        str,
        typer.Option(
            "--executor",
            metavar="local|dask|dask://HOST:PORT",
            help="Who runs the points: local processes (the default); dask, a Dask LocalCluster "
            "of --jobs workers on this machine; dask://HOST:PORT, the Dask scheduler there and "
            "as many points at once as its workers have threads. The results and logs are the "
            "same, compute aside (pip install 'atcctl[dask]').",
        ),
    ] = "local",
) -> None:
    """Run one controller over a grid of settings, each point in its own process, and tabulate
    every point's metrics and compute against SL-AC's (eq. 29)."""
    from atcctl.cli_sweep import sweep_grid

    sweep_grid(file, controller, settings, jobs, out, as_json, plots, repeat, workers, executor)


@app.command("expand")
def expand_command(
    file: Annotated[Path, typer.Argument(help="The scenario (.atc) to expand.")],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write it here (default: print it).")
    ] = None,
    settings: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="NAME.KEY=VALUE",
            help="NAME.KEY=VALUE of a generator block, as for sweep but one value (repeatable): "
            "freezes one point of a sweep, e.g. --set sector.seed=3.",
        ),
    ] = None,
) -> None:
    """Print the scenario with its generator blocks (encounter, circle, traffic) replaced by the
    plain aircraft and forbidden blocks they make, each number exact: the expanded file runs
    as the original does, and can be frozen and shared.

    Exit status: 0 when it is written, 1 when the file has errors, 2 for usage errors.
    """
    from atcctl.cli_expand import expand_file

    expand_file(file, out, settings or [])


ORIGIN_HELP = (
    "LAT,LON in degrees: where atcctl's (0, 0) lies. Positions are projected about it "
    "(equirectangular: true to scale along its latitude; the default, the equator, keeps the "
    "east-west scale within 1 % up to 900 km north or south)."
)


@app.command("export-scn")
def export_scn_command(
    file: Annotated[Path, typer.Argument(help="The scenario (.atc) to export.")],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write it here (default: print it).")
    ] = None,
    log: Annotated[
        Path | None,
        typer.Option(
            "--log",
            metavar="RUN.mcap",
            help="A run of FILE: add the commands that replay it (HDG, SPD, BANK where its "
            "inputs change, DEL at arrival).",
        ),
    ] = None,
    origin: Annotated[str, typer.Option("--origin", metavar="LAT,LON", help=ORIGIN_HELP)] = "0,0",
) -> None:
    """Write the scenario as a BlueSky scenario (.scn): each aircraft created at its start
    (CRE, a B744 at FL300, the CAS whose TAS is its speed) with its destination as a waypoint
    (ADDWPT), each forbidden area as a CIRCLE.

    Exit status: 0 when it is written, 1 when the file has errors or cannot be written for
    BlueSky (the message says why), 2 for usage errors.
    """
    from atcctl.cli_scn import export_file

    export_file(file, out, log, origin)


@app.command("import-scn")
def import_scn_command(
    file: Annotated[Path, typer.Argument(help="The BlueSky scenario (.scn) to import.")],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write it here (default: print it).")
    ] = None,
    origin: Annotated[str, typer.Option("--origin", metavar="LAT,LON", help=ORIGIN_HELP)] = "0,0",
) -> None:
    """Read a BlueSky scenario's aircraft (CRE at 00:00:00, with their DEST or last ADDWPT) and
    areas (CIRCLE) into an .atc file, with BlueSky's MVP as its controller. Every other line
    and command is skipped, each with a warning that says why.

    Exit status: 0 when it is written, 1 when a command it reads has errors (nothing is
    written) or there is no aircraft, 2 for usage errors.
    """
    from atcctl.cli_scn import import_file

    import_file(file, out, origin)


@app.command("plot")
def plot_command(
    logs: Annotated[
        list[Path], typer.Argument(help="MCAP logs written by run or compare, overlaid.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The picture: FILE.png or FILE.svg.")],
    kind: Annotated[PlotKind, typer.Option("--kind", help="What to draw.")] = PlotKind.TRAJECTORY,
) -> None:
    """Draw one or more run logs: trajectories, clearance from forbidden areas, separation,
    states and inputs, or compute.

    Exit status: 0 when the picture is written, 1 when a log cannot be read as a run log, 2 for
    usage errors (a missing log, a suffix other than .png or .svg, a kind that does not apply).
    """
    from atcctl.cli_run import draw

    draw(logs, out, str(kind))


def main() -> None:
    app()
