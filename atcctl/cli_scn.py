"""``atcctl export-scn`` and ``import-scn``: part of the command line (atcctl.cli imports this
when one of them runs). BlueSky scenarios out of an .atc file (and a run's log), and in."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from atcctl.cli_common import (
    EXIT_ERRORS,
    EXIT_INTERNAL,
    EXIT_OK,
    check_file_target,
    consoles,
    fail,
    internal_error,
    read_or_fail,
)
from atcctl.diagnostics import summary_line
from atcctl.io.bluesky import Origin
from atcctl.model.overrides import Override
from atcctl.model.records import EventKind
from atcctl.report.render import render


def _origin(text: str, err: Console) -> Origin:
    try:
        return Origin.parse(text)
    except ValueError as e:
        raise fail(err, f"--origin {e}") from None


def _write(text: str, out: Path | None, err: Console) -> None:
    if out is None:
        typer.echo(text, nl=False)  # as text: never wrapped or styled
        return
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as e:
        raise fail(err, f"cannot write '{out}': {e.strerror or e}") from None


def export_file(file: Path, out: Path | None, log: Path | None, origin_text: str) -> None:
    from atcctl.check import check_source
    from atcctl.io.scn_export import ExportError, export_scn

    stdout, err = consoles()
    origin = _origin(origin_text, err)
    source = read_or_fail(file, err)
    if out is not None:
        check_file_target(out, err, f"-o '{out}'", "scenario.scn", "the output's directory")
    if log is not None and not log.is_file():
        raise fail(err, f"no log '{log}'")
    run = None
    overrides: tuple[Override, ...] = ()
    if log is not None:
        from atcctl.io.mcap_log import LogError, read_log

        try:
            run = read_log(log)
        except (LogError, OSError) as e:
            raise fail(err, f"cannot read the log: {e}", EXIT_ERRORS) from None
        overrides = run.overrides
    try:
        report = check_source(source, str(file), overrides)
    except Exception as e:
        raise fail(err, internal_error(file, e), EXIT_INTERNAL) from None
    scenario = report.scenario
    if scenario is None:
        for d in report.diagnostics:
            if d.is_error:
                err.print(render(d, {str(file): source}))
        raise fail(
            err,
            f"{file}: {summary_line(report.diagnostics)}; fix the errors first "
            f"(atcctl lint {file})",
            EXIT_ERRORS,
        )
    replay = []
    if run is not None and log is not None:
        from atcctl.io.scn_export import replay_commands

        logged = [(a["name"], a["position"], a["heading_rad"]) for a in run.model["aircraft"]]
        ours = [
            (a.name, {"x": a.position.x, "y": a.position.y}, a.heading_rad)
            for a in scenario.aircraft
        ]
        if logged != ours:
            raise fail(err, f"'{log}' is a run of another scenario: its aircraft are not {file}'s")
        arrivals = {
            str(e.data["aircraft"]): e.t_ms for e in run.events if e.kind == EventKind.ARRIVAL
        }
        replay = replay_commands(run.plant_times_ms, run.names, run.states, run.inputs, arrivals)
    try:
        text = export_scn(scenario, origin, str(file), replay, str(log) if log else None)
    except ExportError as e:
        raise fail(err, f"{file}: {e}", EXIT_ERRORS) from None
    _write(text, out, err)
    if out is not None:
        n, m = len(scenario.aircraft), len(scenario.forbidden)
        flown = f", {len(replay)} commands of the run" if replay else ""
        stdout.print(
            f"wrote {escape(str(out))}: {n} aircraft, {m} area{'s' * (m != 1)}{flown}",
            soft_wrap=True,
        )
    raise typer.Exit(EXIT_OK)


def import_file(file: Path, out: Path | None, origin_text: str) -> None:
    from atcctl.check import check_source
    from atcctl.io.scn_import import import_scn
    from atcctl.lang.scn_text import imported_text

    stdout, err = consoles()
    origin = _origin(origin_text, err)
    try:
        data = file.read_bytes()
    except OSError as e:
        raise fail(err, f"cannot read '{file}': {e.strerror or e}") from None
    try:
        source = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise fail(err, f"{file} is not UTF-8 text (byte {e.start})", EXIT_ERRORS) from None
    if out is not None:
        check_file_target(out, err, f"-o '{out}'", "scenario.atc", "the output's directory")
    try:
        imported = import_scn(source, str(file), origin)
    except Exception as e:
        raise fail(err, internal_error(file, e), EXIT_INTERNAL) from None
    for d in imported.diagnostics:
        err.print(render(d, {str(file): source}))
    if imported.errors:
        raise fail(
            err,
            f"{file}: {summary_line(imported.diagnostics)}; nothing written",
            EXIT_ERRORS,
        )
    if not imported.aircraft:
        raise fail(err, f"{file}: no aircraft to import (CRE at 00:00:00)", EXIT_ERRORS)
    text = imported_text(file.name, str(origin), imported.aircraft, imported.forbidden)
    report = check_source(text, str(out or "<stdout>"))
    _write(text, out, err)
    target = str(out) if out is not None else "the scenario"
    if report.errors:
        for d in report.diagnostics:
            if d.is_error:
                err.print(render(d, {report.path: text}))
        raise fail(err, f"{target}: {summary_line(report.diagnostics)}", EXIT_ERRORS)
    if out is not None:
        n, m = len(imported.aircraft), len(imported.forbidden)
        skipped = f" ({summary_line(imported.diagnostics)} above)" if imported.diagnostics else ""
        stdout.print(
            f"wrote {escape(str(out))}: {n} aircraft, {m} area{'s' * (m != 1)}{skipped}",
            soft_wrap=True,
        )
    raise typer.Exit(EXIT_OK)
