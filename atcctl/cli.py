"""The ``atcctl`` command line. Only this module prints or chooses exit codes."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markdown import Markdown
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from atcctl import __version__
from atcctl.check import FileReport, all_codes, check_file
from atcctl.cli_common import (
    EXIT_ERRORS,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    check_file_target,
    check_picture,
    consoles,
    ensure_directory,
    fail,
    no_such_controller,
)
from atcctl.cli_sweep import sweep_command
from atcctl.diagnostics import did_you_mean, summary_line
from atcctl.io.mcap_log import LogError, LoggedRun, read_log
from atcctl.lang.compile import Override, compile_source
from atcctl.model.records import ResultDocument, add_reductions
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import Controller, Scenario
from atcctl.report.render import render
from atcctl.report.summary import compare_table, run_summary
from atcctl.sim.replay import metrics_from_log
from atcctl.sim.run import Progress as RunProgress
from atcctl.sim.run import RunResult, run

MAX_RENDERED = 100  # diagnostics drawn per file; a garbage file must not print megabytes

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Air-traffic-control research with bi-level model predictive control.",
    rich_markup_mode=None,
)


class OutputFormat(StrEnum):
    TEXT = "text"
    JSON = "json"


class PlotKind(StrEnum):
    """The kinds of atcctl.report.plot.KINDS (kept here so that matplotlib loads only when a
    command draws: it would double the start-up time of every command)."""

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


def _explain(code: str, out: Console, err: Console) -> int:
    codes = all_codes()
    info = codes.get(code.upper())
    if info is None:
        guess = did_you_mean(code.upper(), codes)
        err.print(
            f"error: unknown diagnostic code '{code}'"
            + (f"; did you mean {guess}?" if guess else "")
        )
        err.print("known codes: " + ", ".join(sorted(codes)))
        return EXIT_USAGE
    out.print(f"[bold]{info.code}[/bold] ({info.name}, {info.severity}): {info.summary}\n")
    out.print(Markdown(info.explanation))
    return EXIT_OK


@app.command()
def lint(
    files: Annotated[
        list[Path] | None,
        typer.Argument(help="Scenario files (.atc) to check.", show_default=False),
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
    errors such as a missing file.
    """
    # soft_wrap: a diagnostic's source line and caret must never be re-wrapped by the terminal width
    out = Console(highlight=False, soft_wrap=True)
    err = Console(stderr=True, highlight=False, soft_wrap=True)
    if explain is not None:
        raise typer.Exit(_explain(explain, out, err))
    if not files:
        err.print("error: give one or more .atc files to check (or --explain CODE)")
        raise typer.Exit(EXIT_USAGE)
    reports: list[FileReport] = []
    unreadable: list[tuple[str, str]] = []
    for path in files:
        try:
            reports.append(check_file(path))
        except OSError as e:
            unreadable.append((str(path), e.strerror or str(e)))
    for name, why in unreadable:
        err.print(f"[bold red]error[/bold red]: cannot read '{name}': {why}")
    if output_format is OutputFormat.JSON:
        out.print_json(
            json.dumps(
                {
                    "files": [
                        {
                            "path": r.path,
                            "errors": r.errors,
                            "warnings": r.warnings,
                            "diagnostics": [d.to_dict() for d in r.diagnostics],
                        }
                        for r in reports
                    ],
                    "unreadable": [{"path": p, "reason": why} for p, why in unreadable],
                    "errors": sum(r.errors for r in reports),
                    "warnings": sum(r.warnings for r in reports),
                }
            )
        )
    else:
        for r in reports:
            for d in r.diagnostics[:MAX_RENDERED]:
                out.print(render(d, {r.path: r.source}))
            if len(r.diagnostics) > MAX_RENDERED:
                out.print(
                    f"{r.path}: {len(r.diagnostics) - MAX_RENDERED} more diagnostics not "
                    "shown (--format json lists them all)\n"
                )
        all_diags = [d for r in reports for d in r.diagnostics]
        checked = f"{len(reports)} file{'s' * (len(reports) != 1)} checked"
        out.print(f"{checked}: {summary_line(all_diags)}")
    if unreadable:
        raise typer.Exit(EXIT_USAGE)
    raise typer.Exit(EXIT_ERRORS if any(r.errors for r in reports) else EXIT_OK)


# --- run, compare, report -------------------------------------------------------------------


def _load(path: Path, err: Console) -> Scenario:
    """The compiled scenario, or the file's diagnostics and exit 1 (2 when unreadable)."""
    try:
        report = check_file(path)
    except OSError as e:
        raise fail(err, f"cannot read '{path}': {e.strerror or e}") from None
    if report.scenario is None:
        for d in report.diagnostics:
            err.print(render(d, {report.path: report.source}))
        err.print(
            f"{report.path}: {summary_line(list(report.diagnostics))}; fix the errors first "
            f"(atcctl lint {report.path})"
        )
        raise typer.Exit(EXIT_ERRORS)
    return report.scenario


def _controller(scenario: Scenario, name: str | None, err: Console) -> Controller:
    if name is None:
        found = scenario.default_controller()
        if found is None:
            err.print(
                "error: the file defines several controllers and none is called 'blc'; "
                "choose one with --controller: " + ", ".join(c.name for c in scenario.controllers)
            )
            raise typer.Exit(EXIT_USAGE)
        return found
    spec = derive_controller(scenario, name)
    if spec is None:
        err.print(f"error: {no_such_controller(scenario, name)}")
        raise typer.Exit(EXIT_USAGE)
    return spec


def _writable(path: Path, err: Console) -> None:
    """Make sure the log ``path`` can be written before the run starts, not after it."""
    check_file_target(path, err, f"--out '{path}'", "runs/x.mcap", "the log's directory")
    try:
        with path.open("ab"):
            pass
    except OSError as e:
        raise fail(err, f"cannot write the log '{path}': {e.strerror or e}") from None


def _run_one(
    scenario: Scenario, spec: Controller, out: Path | None, err: Console, label: str
) -> RunResult:
    end_s = scenario.settings.duration_cap_ms / 1000.0
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=not err.is_terminal,
    ) as bar:
        task = bar.add_task(label, total=end_s, info="")
        last = [0.0]

        def progress(p: RunProgress) -> None:
            t = p.t_ms / 1000.0
            if t - last[0] >= end_s / 500 or p.active == 0:
                last[0] = t
                bar.update(
                    task,
                    completed=t,
                    info=f"t {t:,.0f}/{end_s:,.0f} s  "
                    f"{p.solves} solves  worst solve/period {p.worst_margin:.1%}  "
                    f"{p.active} flying",
                )

        return run(scenario, spec, out, progress)


def _default_log(directory: Path, scenario_path: Path, controller: str) -> Path:
    return directory / f"{scenario_path.stem}.{controller}.mcap"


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
) -> None:
    """Run a scenario with one controller, log it to MCAP and print a summary.

    Ctrl-C stops the run cleanly: the summary of what ran and a valid, finished log.
    """
    stdout, err = consoles()
    scenario = _load(file, err)
    spec = _controller(scenario, controller, err)
    log = out or _default_log(Path("runs"), file, spec.name)
    _writable(log, err)
    result = _run_one(scenario, spec, log, err, f"{file.name} · {spec.name}")
    doc = ResultDocument(spec.name, spec.derived_from, str(log), result.metrics)
    if as_json:
        stdout.print_json(
            json.dumps({"file": str(file), "scenario": scenario.title, "results": [doc.to_json()]})
        )
    else:
        stdout.print(run_summary(doc, scenario.title or file.name))
    raise typer.Exit(EXIT_INTERRUPTED if result.interrupted else EXIT_OK)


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
            help="Also write the trajectory, clearance, separation (with more than one "
            "aircraft) and compute plots of all the runs, as DIR/FILE.KIND.png.",
        ),
    ] = None,
) -> None:
    """Run several controllers on one scenario and compare them side by side (eq. 29's reduction
    against SL-AC when SL-AC is among them). One MCAP log per controller."""
    stdout, err = consoles()
    scenario = _load(file, err)
    names = [n.strip() for n in controllers.split(",") if n.strip()]
    if not names:
        err.print("error: --controllers needs at least one name")
        raise typer.Exit(EXIT_USAGE)
    specs = [_controller(scenario, n, err) for n in names]
    if len({spec.name for spec in specs}) < len(specs):
        err.print("error: --controllers names a controller twice; each gets one log")
        raise typer.Exit(EXIT_USAGE)
    ensure_directory(out, "--out", err)
    if plots is not None:
        ensure_directory(plots, "--plots", err)
        for kind in _compare_kinds(len(scenario.aircraft)):
            check_picture(plots / f"{file.stem}.{kind}.png", err)
    results: list[ResultDocument] = []
    logs: list[Path] = []
    interrupted = False
    for spec in specs:
        log = _default_log(out, file, spec.name)
        logs.append(log)
        result = _run_one(scenario, spec, log, err, f"{file.name} · {spec.name}")
        results.append(ResultDocument(spec.name, spec.derived_from, str(log), result.metrics))
        if result.interrupted:
            interrupted = True
            skipped = [s.name for s in specs[len(results) :]]
            if skipped:
                err.print(f"[yellow]interrupted[/yellow]: not run: {', '.join(skipped)}")
            break
    results = add_reductions(results)
    written: list[Path] = []
    plot_error = None
    if plots is not None:
        try:
            written = _compare_plots(logs, file, len(scenario.aircraft), plots)
        except OSError as e:  # the results and logs are kept; only the pictures are lost
            plot_error = f"cannot write the plots in '{plots}': {e.strerror or e}"
    if as_json:
        document = {
            "file": str(file),
            "scenario": scenario.title,
            "results": [r.to_json() for r in results],
        }
        if plots is not None:
            document["plots"] = [str(p) for p in written]
        stdout.print_json(json.dumps(document))
    else:
        stdout.print(compare_table(results, scenario.title or file.name))
        for r in results:
            stdout.print(f"[dim]{r.controller}: {r.log}[/dim]")
        for p in written:
            stdout.print(f"plot: {p}")
    if plot_error is not None:
        raise fail(err, plot_error)
    raise typer.Exit(EXIT_INTERRUPTED if interrupted else EXIT_OK)


def _compare_kinds(n_aircraft: int) -> list[PlotKind]:
    kinds = [PlotKind.TRAJECTORY, PlotKind.CLEARANCE]
    if n_aircraft > 1:
        kinds.append(PlotKind.SEPARATION)
    return [*kinds, PlotKind.COMPUTE]


def _compare_plots(logs: list[Path], file: Path, n_aircraft: int, directory: Path) -> list[Path]:
    """The comparison's plots, all its logs overlaid, as DIR/STEM.KIND.png."""
    from atcctl.report.plot import plot

    directory.mkdir(parents=True, exist_ok=True)
    runs = [read_log(log) for log in logs]
    written = []
    for kind in _compare_kinds(n_aircraft):
        target = directory / f"{file.stem}.{kind}.png"
        plot(kind, runs, target)
        written.append(target)
    return written


def _read(log: Path, err: Console) -> LoggedRun:
    """A run log, or the reason it cannot be one and the exit status (2 unreadable, 1 not a
    run log); a log a killed run left is read with a note."""
    try:
        logged = read_log(log)
    except OSError as e:
        raise fail(err, f"cannot read '{log}': {e.strerror or e}") from None
    except LogError as e:
        raise fail(err, str(e), EXIT_ERRORS) from None
    if not logged.model:
        raise fail(
            err,
            f"{log} holds no run record: the run was killed before it logged anything, or this "
            "is not an atcctl log",
            EXIT_ERRORS,
        )
    if not logged.complete:
        err.print(
            f"[yellow]note[/yellow]: {log} ends early (the run was killed); this is what it "
            "had logged"
        )
    return logged


@app.command()
def report(
    log: Annotated[Path, typer.Argument(help="An MCAP log written by run or compare.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the results as JSON.")] = False,
) -> None:
    """The summary of a run, rebuilt from its log alone."""
    stdout, err = consoles()
    logged = _read(log, err)
    overrides = [Override(o["name"], tuple(o["keys"]), o["value"]) for o in logged.overrides]
    compiled = compile_source(logged.source, logged.path, overrides)
    if compiled.scenario is None:
        err.print(f"error: the scenario stored in {log} no longer compiles")
        raise typer.Exit(EXIT_ERRORS)
    scenario = compiled.scenario
    metrics = metrics_from_log(logged, scenario)
    doc = ResultDocument(logged.controller, logged.derived_from, str(log), metrics)
    if as_json:
        stdout.print_json(
            json.dumps(
                {"file": logged.path, "scenario": scenario.title, "results": [doc.to_json()]}
            )
        )
    else:
        stdout.print(run_summary(doc, scenario.title or logged.path))


app.command("sweep")(sweep_command)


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
    from atcctl.report.plot import check_output, plot

    stdout, err = consoles()
    try:
        check_output(out)
    except ValueError as e:
        raise fail(err, str(e)) from None
    check_picture(out, err)
    runs = []
    for log in logs:
        runs.append(_read(log, err))
    # the controllers name the logs; where two logs ran the same one, their files tell them apart
    names = [r.controller for r in runs]
    labels = [
        f"{r.controller} ({log.name})" if names.count(r.controller) > 1 else r.controller
        for r, log in zip(runs, logs, strict=True)
    ]
    try:
        plot(kind, runs, out, labels)
    except ValueError as e:
        raise fail(err, f"cannot draw a {kind} plot: {e}") from None
    except OSError as e:
        raise fail(err, f"cannot write '{out}': {e.strerror or e}") from None
    stdout.print(f"plot: {out}")


def main() -> None:
    app()
