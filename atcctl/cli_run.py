"""``atcctl run``, ``compare``, ``report`` and ``plot``: run controllers with a progress bar, print
their summaries, rebuild one from a log, draw logs. Part of the command line (registered by
atcctl.cli, which imports this only when one of these commands runs)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from atcctl.check import check_file
from atcctl.cli_common import (
    EXIT_ERRORS,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    check_file_target,
    check_picture,
    consoles,
    ensure_directory,
    fail,
    internal_error,
)
from atcctl.control.pool import usable_cores
from atcctl.diagnostics import Severity, summary_line
from atcctl.io.format import LogBusyError, LogWriteError
from atcctl.io.mcap_log import LogError, LoggedRun, read_log
from atcctl.lang.compile import compile_source
from atcctl.model.comparison import add_reductions, merge_repeats
from atcctl.model.resolve import NoSuchController, choose_controller
from atcctl.model.results import ResultDocument
from atcctl.model.scenario import Controller, Scenario
from atcctl.report.render import render
from atcctl.report.summary import compare_table, run_summary
from atcctl.sim.replay import metrics_from_log
from atcctl.sim.run import Progress as RunProgress
from atcctl.sim.run import RunResult, SolveOutOfMemory, SolverProcessLost, run


def _load(path: Path, err: Console) -> Scenario:
    """The compiled scenario, or the file's diagnostics and exit 1 (2 when unreadable, 3 when
    checking it failed: a bug)."""
    try:
        report = check_file(path)
    except OSError as e:
        raise fail(err, f"cannot read '{path}': {e.strerror or e}") from None
    except Exception as e:
        raise fail(err, internal_error(path, e), EXIT_INTERNAL) from None
    if report.scenario is None:
        for d in report.diagnostics:
            err.print(render(d, {report.path: report.source}))
        raise fail(
            err,
            f"{report.path}: {summary_line(list(report.diagnostics))}; fix the errors first "
            f"(atcctl lint {report.path})",
            EXIT_ERRORS,
        )
    warnings = sorted({d.code for d in report.diagnostics if d.severity is Severity.WARNING})
    if warnings:
        # a run goes on with warnings, but says so: W231 is a layer that may lose separation
        count = sum(d.severity is Severity.WARNING for d in report.diagnostics)
        err.print(
            f"{report.path}: {count} warning{'s' if count != 1 else ''} ({', '.join(warnings)}); "
            f"atcctl lint {report.path} explains them",
            highlight=False,
        )
    return report.scenario


def _controller(scenario: Scenario, name: str | None, err: Console) -> Controller:
    try:
        return choose_controller(scenario, name)
    except NoSuchController as e:
        raise fail(err, str(e)) from None


def _writable(path: Path, err: Console) -> None:
    """Make sure the log ``path`` can be written before the run starts, not after it."""
    check_file_target(path, err, f"--out '{path}'", "runs/x.mcap", "the log's directory")
    try:
        with path.open("ab"):
            pass
    except OSError as e:
        raise fail(err, f"cannot write the log '{path}': {e.strerror or e}") from None


def _workers(workers: int | None, err: Console) -> int:
    """``--workers``, checked; not given: the cores this process may use."""
    if workers is None:
        return usable_cores()
    if workers < 1:
        raise fail(err, f"--workers must be at least 1, found {workers}")
    return workers


def _run_one(
    scenario: Scenario,
    spec: Controller,
    out: Path | None,
    err: Console,
    label: str,
    workers: int,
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
        # no refresh thread when solver processes may be forked from this process: a worker
        # must not inherit the console's lock held by that thread (as in cli_sweep)
        auto_refresh=workers == 1,
    ) as bar:
        task = bar.add_task(label, total=end_s, info="")
        last = [0.0]

        plain = _plain_progress(err, label, end_s) if not err.is_terminal else None

        def progress(p: RunProgress) -> None:
            t = p.t_ms / 1000.0
            if plain is not None:
                plain(p)
            elif t - last[0] >= end_s / 500 or p.active == 0:
                last[0] = t
                bar.update(
                    task,
                    completed=t,
                    info=f"t {t:,.0f}/{end_s:,.0f} s  "
                    f"{p.solves} solves  worst solve/period {p.worst_margin:.1%}  "
                    f"{p.active} flying",
                    refresh=True,
                )

        try:
            return run(scenario, spec, out, progress, workers=workers)
        except LogBusyError as e:
            raise fail(err, str(e)) from None
        except LogWriteError as e:  # before the first step: nothing ran
            raise fail(err, f"{e}; nothing ran", EXIT_ERRORS) from None
        except (SolveOutOfMemory, SolverProcessLost) as e:  # the log is closed with what ran
            raise fail(err, str(e), EXIT_ERRORS) from None


PLAIN_EVERY_S = 10.0  # wall seconds between the progress lines of a run whose stderr is no terminal


def _plain_progress(err: Console, label: str, end_s: float) -> Callable[[RunProgress], None]:
    """Progress as plain lines on a stderr that is no terminal (a pipe, a CI log): one when
    the run starts, then one every PLAIN_EVERY_S of wall time; the bar would be hidden there,
    and a piped compare printed nothing for 30-45 s."""
    err.print(f"{label}: running (up to {end_s:,.0f} s simulated)", highlight=False)
    started = time.perf_counter()
    last = [started]

    def line(p: RunProgress) -> None:
        now = time.perf_counter()
        if now - last[0] >= PLAIN_EVERY_S:
            last[0] = now
            err.print(
                f"{label}: t {p.t_ms / 1000.0:,.0f}/{end_s:,.0f} s, {p.solves} solves, "
                f"{p.active} flying, {now - started:,.0f} s elapsed",
                highlight=False,
            )

    return line


def _log_failed(err: Console, result: RunResult) -> typer.Exit:
    """The exit of a run whose log could not be written to the end (its summary is printed)."""
    return fail(
        err,
        f"{result.log_error}; the run stopped at {result.metrics.simulated_s:.0f} s and the log "
        "keeps what was written before",
        EXIT_ERRORS,
    )


def _default_log(directory: Path, scenario_path: Path, controller: str, repeat: int = 1) -> Path:
    """The log of a run; a ``--repeat``'s second and later runs add ``.rK`` (the first keeps the
    name a single run has)."""
    again = f".r{repeat}" if repeat > 1 else ""
    return directory / f"{scenario_path.stem}.{controller}{again}.mcap"


def _documents(file: str, title: str, results: list[ResultDocument]) -> dict[str, object]:
    """The ``--json`` document of run, compare and report."""
    return {"file": file, "scenario": title, "results": [r.to_json() for r in results]}


def run_one(
    file: Path, controller: str | None, out: Path | None, as_json: bool, workers: int | None = None
) -> None:
    stdout, err = consoles()
    n_workers = _workers(workers, err)
    scenario = _load(file, err)
    spec = _controller(scenario, controller, err)
    log = out or _default_log(Path("runs"), file, spec.name)
    _writable(log, err)
    result = _run_one(scenario, spec, log, err, f"{file.name} · {spec.name}", n_workers)
    doc = ResultDocument(spec.name, spec.derived_from, str(log), result.metrics)
    if as_json:
        stdout.print_json(json.dumps(_documents(str(file), scenario.title, [doc])))
    else:
        stdout.print(run_summary(doc, scenario.title or file.name))
    if result.log_error is not None:
        raise _log_failed(err, result)
    raise typer.Exit(EXIT_INTERRUPTED if result.interrupted else EXIT_OK)


def compare_runs(
    file: Path,
    controllers: str,
    out: Path,
    as_json: bool,
    plots: Path | None,
    repeat: int = 1,
    workers: int | None = None,
) -> None:
    stdout, err = consoles()
    if repeat < 1:
        raise fail(err, f"--repeat must be at least 1, found {repeat}")
    n_workers = _workers(workers, err)
    scenario = _load(file, err)
    names = [n.strip() for n in controllers.split(",") if n.strip()]
    if not names:
        raise fail(err, "--controllers needs at least one name")
    specs = [_controller(scenario, n, err) for n in names]
    if len({spec.name for spec in specs}) < len(specs):
        raise fail(err, "--controllers names a controller twice; each gets one log")
    ensure_directory(out, "--out", err)
    if plots is not None:
        ensure_directory(plots, "--plots", err)
        for kind in _compare_kinds(scenario):
            check_picture(plots / f"{file.stem}.{kind}.png", err)
    runs: dict[str, list[ResultDocument]] = {spec.name: [] for spec in specs}
    logs: list[Path] = []  # the first repeat's, which the plots draw
    interrupted = False
    failed: RunResult | None = None
    # Repeats interleaved (every controller once, then again): a change of the machine's load
    # falls on every controller alike rather than on one controller's repeats.
    for k in range(1, repeat + 1):
        for i, spec in enumerate(specs):
            log = _default_log(out, file, spec.name, k)
            if k == 1:
                logs.append(log)
            again = f" · repeat {k}/{repeat}" if repeat > 1 else ""
            label = f"{file.name} · {spec.name}{again}"
            result = _run_one(scenario, spec, log, err, label, n_workers)
            runs[spec.name].append(
                ResultDocument(spec.name, spec.derived_from, str(log), result.metrics)
            )
            if result.interrupted:
                interrupted = True
                failed = result if result.log_error is not None else None
                skipped = [s.name for s in specs[i + 1 :]] if k == 1 else []
                if skipped:
                    err.print(f"[yellow]interrupted[/yellow]: not run: {', '.join(skipped)}")
                elif k > 1:
                    err.print(
                        f"[yellow]interrupted[/yellow] in repeat {k}: the figures are of the "
                        "repeats that ran to the end"
                    )
                break
        if interrupted:
            break
    results = [merge_repeats(runs[spec.name]) for spec in specs if runs[spec.name]]
    for r in results:
        if not r.repeats_identical:
            err.print(
                f"[yellow]warning[/yellow]: the repeats of {r.controller} did not fly identically "
                "(the runs should be deterministic: please report it)"
            )
    results = add_reductions(results)
    written: list[Path] = []
    plot_error = None
    if plots is not None:
        try:
            written = _compare_plots(logs, file, scenario, plots)
        except OSError as e:  # the results and logs are kept; only the pictures are lost
            plot_error = f"cannot write the plots in '{plots}': {e.strerror or e}"
    if as_json:
        document = _documents(str(file), scenario.title, results)
        if plots is not None:
            document["plots"] = [str(p) for p in written]
        stdout.print_json(json.dumps(document))
    else:
        stdout.print(compare_table(results, scenario.title or file.name))
        for r in results:
            stdout.print(f"[dim]{r.controller}: {r.log}[/dim]")
        for p in written:
            stdout.print(f"plot: {p}")
    if failed is not None:
        raise _log_failed(err, failed)
    if plot_error is not None:
        raise fail(err, plot_error)
    raise typer.Exit(EXIT_INTERRUPTED if interrupted else EXIT_OK)


def _compare_kinds(scenario: Scenario) -> list[str]:
    """The plots of a comparison: clearance only with forbidden areas (without, its plot was
    empty) and separation only with more than one aircraft."""
    kinds = ["trajectory"]
    if scenario.forbidden:
        kinds.append("clearance")
    if len(scenario.aircraft) > 1:
        kinds.append("separation")
    return [*kinds, "compute"]


def _compare_plots(logs: list[Path], file: Path, scenario: Scenario, directory: Path) -> list[Path]:
    """The comparison's plots, all its logs overlaid, as DIR/STEM.KIND.png."""
    from atcctl.report.plot import plot

    directory.mkdir(parents=True, exist_ok=True)
    runs = [read_log(log) for log in logs]
    written = []
    for kind in _compare_kinds(scenario):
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
            f"[yellow]note[/yellow]: {log} ends early (the run was killed, or its disk filled); "
            "this is what it had logged"
        )
    return logged


def report_log(log: Path, as_json: bool) -> None:
    stdout, err = consoles()
    logged = _read(log, err)
    compiled = compile_source(logged.source, logged.path, logged.overrides)
    if compiled.scenario is None:
        raise fail(err, f"the scenario stored in {log} no longer compiles", EXIT_ERRORS)
    scenario = compiled.scenario
    metrics = metrics_from_log(logged, scenario)
    doc = ResultDocument(logged.controller, logged.derived_from, str(log), metrics)
    # a sweep point's log holds the --set it ran with (issue 14's friction: report did not say)
    settings = [o.label for o in logged.overrides]
    if as_json:
        document = _documents(logged.path, scenario.title, [doc])
        if settings:
            document["set"] = settings
        stdout.print_json(json.dumps(document))
    else:
        stdout.print(run_summary(doc, scenario.title or logged.path))
        if settings:
            stdout.print(f"sweep point: {' '.join(settings)}", highlight=False)


def draw(logs: list[Path], out: Path, kind: str) -> None:
    from atcctl.report.plot import check_output, plot

    stdout, err = consoles()
    try:
        check_output(out)
    except ValueError as e:
        raise fail(err, str(e)) from None
    check_picture(out, err)
    runs = [_read(log, err) for log in logs]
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
