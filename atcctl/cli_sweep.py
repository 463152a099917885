"""``atcctl sweep``: part of the command line (atcctl.cli imports this when the command runs). It
prints and chooses exit codes like the rest of the CLI; what a grid may hold is checked by
atcctl.sweep."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from atcctl.check import FileReport, check_source
from atcctl.cli_common import (
    EXIT_ERRORS,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    consoles,
    ensure_directory,
    fail,
    internal_error,
    read_or_fail,
)
from atcctl.diagnostics import summary_line
from atcctl.model.grid import (
    REFERENCE,
    SweepError,
    SweepResult,
    check_names,
    grid,
    parse_axes,
)
from atcctl.model.resolve import derive_controller, no_such_controller
from atcctl.model.results import Compute, ResultDocument
from atcctl.report.render import render
from atcctl.sweep import ExecutorError, parse_executor, sweep

if TYPE_CHECKING:
    from rich.console import Console

    from atcctl.model.overrides import Override


def _check(source: str, file: Path, overrides: Sequence[Override], err: Console) -> FileReport:
    """The file checked with ``overrides``; exit 3 when checking it fails (a bug)."""
    try:
        return check_source(source, str(file), overrides)
    except Exception as e:
        raise fail(err, internal_error(file, e), EXIT_INTERNAL) from None


def sweep_grid(
    file: Path,
    controller: str,
    settings: list[str],
    jobs: int,
    out: Path,
    as_json: bool,
    plots: Path | None,
    repeat: int = 1,
    workers: int = 1,
    executor: str = "local",
) -> None:
    # a sweep's table has a column per layer, and with repeats a range under each figure
    stdout, err = consoles(width=160 if repeat <= 1 else 200)
    source = read_or_fail(file, err)
    try:
        axes = parse_axes(settings)
    except SweepError as e:
        raise fail(err, str(e)) from None
    if jobs < 1:
        raise fail(err, f"--jobs must be at least 1, found {jobs}")
    if repeat < 1:
        raise fail(err, f"--repeat must be at least 1, found {repeat}")
    if workers < 1:
        raise fail(err, f"--workers must be at least 1, found {workers}")
    try:
        address = parse_executor(executor)
    except ExecutorError as e:
        raise fail(err, str(e)) from None
    if address is not None:
        from atcctl.sweep_dask import INSTALL, dask_installed

        if not dask_installed():  # said before the grid is checked, which takes a while
            raise fail(err, f"--executor {executor} needs Dask, which is not installed: {INSTALL}")
    base = _check(source, file, (), err)
    if base.scenario is None:
        for d in base.diagnostics:
            err.print(render(d, {base.path: base.source}))
        raise fail(
            err, f"{file}: {summary_line(list(base.diagnostics))}; fix it first", EXIT_ERRORS
        )
    try:
        check_names(axes, base.scenario)
    except SweepError as e:
        raise fail(err, str(e)) from None
    if derive_controller(base.scenario, controller) is None:
        raise fail(err, no_such_controller(base.scenario, controller))
    # Every point is checked before any runs: a bad value is reported at once, with its place.
    bad = False
    for point in grid(axes):
        report = _check(source, file, point.overrides, err)
        errors = [d for d in report.diagnostics if d.is_error]
        if errors:
            bad = True
            shown = ", ".join(f"{label}={value}" for label, value in point.settings)
            err.print(f"[bold]point {shown}[/bold]:")
            sources = {report.path: report.source}
            sources |= {
                o.label: f"set {o.name} {{ {'.'.join(o.keys)} {o.value} }}" for o in point.overrides
            }
            for d in errors:
                err.print(render(d, sources))
    if bad:
        raise fail(err, "some points of the grid do not compile; nothing was run", EXIT_ERRORS)
    ensure_directory(out, "--out", err)
    if plots is not None:
        ensure_directory(plots, "--plots", err)
    n_points = len(grid(axes))
    with (
        ExitStack() as stack,
        Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=err,
            transient=True,
            disable=not err.is_terminal,
            # no refresh thread: the points are forked from this process, and a child must not
            # inherit the console's lock held by that thread
            auto_refresh=False,
        ) as bar,
    ):
        times = f" × {repeat}" if repeat > 1 else ""
        task = bar.add_task(
            f"{file.name} · {controller} · {n_points} points and SL-AC{times}", total=None
        )

        started = time.perf_counter()

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total, refresh=True)
            if not err.is_terminal and done > 0:
                # the bar is hidden on a stderr that is no terminal (a pipe, a CI log): a
                # plain line per run finished (issue 14's friction: a piped sweep was silent)
                err.print(
                    f"{file.name} · {controller}: {done}/{total} runs done, "
                    f"{time.perf_counter() - started:,.0f} s elapsed",
                    highlight=False,
                )

        runner = None
        if address is not None:
            from atcctl.sweep_dask import dask_executor

            try:
                runner = stack.enter_context(dask_executor(address, jobs))
            except ExecutorError as e:
                raise fail(err, str(e)) from None
        result = sweep(
            source, str(file), controller, axes, jobs, out, progress, repeat, workers, runner
        )
    if result.interrupted:
        err.print(
            f"[yellow]interrupted[/yellow]: {len(result.points)} of {n_points} points "
            + (
                "ran (runs stopped early are marked in their results); logs are in "
                if address is None
                else "ran (runs that had not finished were cancelled, and left no log); the "
                "finished runs' logs are in "
            )
            + f"{out}"
        )
    failed = [r for r in result.points if r.result is None]
    odd = [r for r in result.points if r.result is not None and not r.result.repeats_identical]
    for r in odd:
        err.print(
            f"[yellow]warning[/yellow]: the repeats of point {dict(r.point.settings)} did not fly "
            "identically (the runs should be deterministic: please report it)"
        )
    if as_json:
        stdout.print_json(json.dumps(_document(file, base.scenario.title, controller, result)))
    else:
        stdout.print(_table(result, f"{base.scenario.title or file.name}: sweep of {controller}"))
        for r in failed:
            err.print(f"point {dict(r.point.settings)} failed: " + "; ".join(r.errors))
    if plots is not None:
        from atcctl.report.sweep_plot import sweep_plot

        target = plots / f"{file.stem}.sweep.png"
        try:
            sweep_plot(result, target, f"{base.scenario.title or file.name}: {controller}")
        except OSError as e:  # the results are printed and the logs kept: only the plot is lost
            raise fail(err, f"cannot write '{target}': {e.strerror or e}") from None
        err.print(f"plot: {target}")
    raise typer.Exit(EXIT_INTERRUPTED if result.interrupted else EXIT_ERRORS if failed else EXIT_OK)


def _document(file: Path, title: str, controller: str, result: SweepResult) -> dict[str, Any]:
    return {
        "file": str(file),
        "scenario": title,
        "controller": controller,
        "reference": REFERENCE,
        "interrupted": result.interrupted,
        "axes": [{"name": a.label, "values": list(a.values)} for a in result.axes],
        "points": [
            {
                "set": dict(r.point.settings),
                "errors": r.errors,
                "result": None if r.result is None else r.result.to_json(),
            }
            for r in result.points
        ],
        "references": [
            r.result.to_json() for r in result.references.values() if r.result is not None
        ],
    }


def _ms(s: float) -> str:
    return f"{s * 1000:.1f}"


def _secs(s: float) -> str:
    return "—" if s != s else f"{s:.2f}"  # NaN: not measured


def _with_range(doc: ResultDocument, text: str, figure: Callable[[Compute], float]) -> str:
    """A figure's median with the repeats' range (seconds, as _secs), or the one run's."""
    spread = doc.spread(figure)
    return text if spread is None else f"{text}\n{_secs(spread[0])}–{_secs(spread[1])}"


def _table(result: SweepResult, title: str) -> Table:
    table = Table(title=title, title_justify="left")
    for axis in result.axes:
        table.add_column(axis.label, justify="right")
    layers: list[tuple[str, str]] = []
    for r in result.points:
        for layer in r.result.metrics.compute.layers if r.result is not None else ():
            key = (layer.role, layer.layer)
            if key not in layers:
                layers.append(key)
    for col in ("intrusion km", "min sep km", "LoS", "arrived", "path km"):
        table.add_column(col, justify="right")
    for role, _layer in layers:
        table.add_column(f"{role} N", justify="right")
        table.add_column(f"{role} mean/max ms", justify="right")
    table.add_column("total s", justify="right")
    table.add_column("CPU s", justify="right")
    table.add_column("vs SL-AC (eq. 29, CPU)", justify="right")
    for r in result.points:
        values = [v for _, v in r.point.settings]
        doc = r.result
        if doc is None:
            table.add_row(*values, *(["failed"] + [""] * (4 + 2 * len(layers) + 3)))
            continue
        m = doc.metrics
        compute = doc.compute  # the repeats' medians, or the one run's
        by = {(x.role, x.layer): x for x in compute.layers}
        cells = [
            f"{m.max_intrusion_m / 1000:.3f}",
            "—" if m.min_separation_m is None else f"{m.min_separation_m / 1000:.3f}",
            str(len(m.los_events)),
            f"{sum(a.arrival_time_s is not None for a in m.aircraft)}/{len(m.aircraft)}",
            f"{sum(a.path_length_m for a in m.aircraft) / 1000:.1f}",
        ]
        for key in layers:
            x = by.get(key)
            cells += [
                "" if x is None else str(x.horizon),
                "" if x is None else f"{_ms(x.mean_s)}/{_ms(x.max_s)}",
            ]
        stopped = " (stopped)" if doc.interrupted else ""
        cells.append(_with_range(doc, f"{compute.total_s:.2f}", lambda c: c.total_s) + stopped)
        cells.append(_with_range(doc, _secs(compute.cpu_total_s), lambda c: c.cpu_total_s))
        red = doc.reduction_vs_sl_ac
        known = [r for r in doc.reduction_runs if r is not None]
        text = "—" if red is None else f"{red:.1%}"
        if red is not None and len(known) > 1:
            text += f"\n{min(known):.1%} – {max(known):.1%}"
        cells.append(text)
        table.add_row(*values, *cells)
    refs = [r.result for r in result.references.values() if r.result is not None]
    notes = []
    if refs:
        notes.append(
            "SL-AC: "
            + ", ".join(
                f"{ref.compute.total_s:.2f} s total ({_secs(ref.compute.cpu_total_s)} s CPU), "
                f"max {_ms(max(x.max_s for x in ref.compute.layers))} ms"
                + (" (stopped early)" if ref.interrupted else "")
                for ref in refs
            )
        )
    repeats = max((r.result.repeats for r in result.points if r.result is not None), default=1)
    if repeats > 1:
        notes.append(f"compute: median of {repeats} repeats (min–max)")
    if notes:
        table.caption = "; ".join(notes)
    return table


__all__ = ["sweep_grid"]
