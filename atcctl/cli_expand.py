"""``atcctl expand``: part of the command line (atcctl.cli imports this when the command runs).
Writes a scenario with its generator blocks expanded (atcctl.lang.expand), or says why not."""

from __future__ import annotations

from pathlib import Path

import typer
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
from atcctl.diagnostics import did_you_mean, summary_line
from atcctl.lang.expand import expand_source
from atcctl.lang.parser import parse
from atcctl.lang.schema import GENERATOR_KINDS
from atcctl.model.grid import SweepError, parse_axis
from atcctl.model.overrides import Override
from atcctl.report.render import render


def _overrides(settings: list[str], source: str, file: Path) -> list[Override]:
    """Each ``--set NAME.KEY=VALUE``, one value, naming a generator block of the file."""
    generators = {
        b.name for b in parse(source, str(file)).blocks if b.kind in GENERATOR_KINDS and b.name
    }
    out = []
    for text in settings:
        axis = parse_axis(text)
        if len(axis.values) != 1:
            raise SweepError(
                f"--set {axis.label}: expand takes one value, found {len(axis.values)}"
            )
        if axis.name not in generators:
            guess = did_you_mean(axis.name, generators)
            raise SweepError(
                f"--set {axis.label}: '{axis.name}' is not a generator block of {file} "
                "(expand writes the other blocks as they are)"
                + (f"; did you mean '{guess}'?" if guess else "")
            )
        out.append(Override(axis.name, axis.keys, axis.values[0]))
    return out


def expand_file(file: Path, out: Path | None, settings: list[str]) -> None:
    stdout, err = consoles()
    source = read_or_fail(file, err)
    try:
        overrides = _overrides(settings, source, file)
    except SweepError as e:
        raise fail(err, str(e)) from None
    if out is not None:
        check_file_target(out, err, f"-o '{out}'", "frozen.atc", "the output's directory")
    try:
        expansion = expand_source(source, str(file), overrides)
    except Exception as e:
        raise fail(err, internal_error(file, e), EXIT_INTERNAL) from None
    if expansion.text is None:
        sources = {str(file): source, **expansion.override_sources}
        for d in expansion.diagnostics:
            err.print(render(d, sources))
        raise fail(
            err,
            f"{file}: {summary_line(expansion.diagnostics)}; fix the errors first "
            f"(atcctl lint {file})",
            EXIT_ERRORS,
        )
    if out is None:
        # as text: the scenario must come out byte for byte, never wrapped or styled
        typer.echo(expansion.text, nl=False)
        raise typer.Exit(EXIT_OK)
    try:
        out.write_text(expansion.text, encoding="utf-8")
    except OSError as e:
        raise fail(err, f"cannot write '{out}': {e.strerror or e}") from None
    n = expansion.generators
    stdout.print(
        f"wrote {escape(str(out))}: {n} generator block{'s' * (n != 1)} expanded",
        soft_wrap=True,
    )
    raise typer.Exit(EXIT_OK)
