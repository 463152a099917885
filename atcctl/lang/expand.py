"""``atcctl expand``: a scenario with its generator blocks replaced by the plain ``aircraft`` and
``forbidden`` blocks they make, so that a generated case can be frozen and shared.

The rest of the file is kept as written, comments included; each generator block becomes a
comment that quotes it, then its aircraft and areas. Every number is written so that the
expanded file compiles to the same aircraft, bit for bit: in km or deg when the shortest decimal
there converts back exactly, else in m or rad (the shortest decimal of an SI value always does).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from atcctl.diagnostics import Diagnostic, Span
from atcctl.lang.compile import compile_source
from atcctl.lang.parser import parse
from atcctl.lang.schema import GENERATOR_KINDS
from atcctl.model.generators import Generated
from atcctl.model.overrides import Override
from atcctl.model.scenario import Aircraft, ForbiddenArea, Vec2
from atcctl.units import UNITS


@dataclass(frozen=True)
class Expansion:
    text: str | None  # None when the file does not compile
    diagnostics: list[Diagnostic]
    generators: int = 0  # how many blocks were expanded
    # the text of each --set override, for drawing diagnostics that point into it
    override_sources: dict[str, str] = field(default_factory=dict)


def expand_source(source: str, path: str, overrides: Sequence[Override] = ()) -> Expansion:
    """The expanded text of ``source``; ``overrides`` (``--set``) may name generator blocks only,
    which the caller checks (the other blocks are written as they are)."""
    compiled = compile_source(source, path, overrides)
    scenario = compiled.scenario
    if scenario is None:
        return Expansion(None, compiled.diagnostics, 0, compiled.override_sources)
    made = {(g.spec.kind, g.spec.name): g for g in scenario.generators}
    starts = _line_starts(source)
    pieces, at = [], 0
    for block in parse(source, path).blocks:
        g = made.get((block.kind, block.name or ""))
        if block.kind not in GENERATOR_KINDS or g is None:
            continue
        begin, end = _offset(starts, block.span, start=True), _offset(starts, block.span)
        written = [o for o in overrides if o.name == block.name]
        pieces += [source[at:begin], _expanded(g, source[begin:end], written)]
        at = end
    pieces.append(source[at:])
    return Expansion("".join(pieces), compiled.diagnostics, len(made), compiled.override_sources)


def _line_starts(source: str) -> list[int]:
    starts = [0]
    for k, char in enumerate(source):
        if char == "\n":
            starts.append(k + 1)
    return starts


def _offset(starts: list[int], span: Span, start: bool = False) -> int:
    """Where a span starts (or ends) in the text: lines and columns are 1-based."""
    if start:
        return starts[span.line - 1] + span.column - 1
    return starts[span.end_line - 1] + span.end_column - 1


def _expanded(g: Generated, written: str, overrides: Sequence[Override]) -> str:
    spec = g.spec
    what = f"{len(g.aircraft)} aircraft" + (
        f" and {len(g.forbidden)} forbidden areas" if g.forbidden else ""
    )
    settings = "".join(f" {o.label}" for o in overrides)
    lines = [f"# {spec.kind} {spec.name} made {what} (atcctl expand{settings}):"]
    lines += [f"#     {line}".rstrip() for line in written.split("\n")]
    remarks = g.remarks or ("",) * len(g.aircraft)
    for plane, remark in zip(g.aircraft, remarks, strict=True):
        lines.append(aircraft_block(plane) + (f"  # {remark}" if remark else ""))
    lines += [forbidden_block(area) for area in g.forbidden]
    return "\n".join(lines)


def aircraft_block(a: Aircraft) -> str:
    return (
        f"aircraft {a.name} {{ position {vector(a.position)}  heading {angle(a.heading_rad)}  "
        f"speed {number(a.speed_mps)} m/s  destination {vector(a.destination)} }}"
    )


def forbidden_block(f: ForbiddenArea) -> str:
    return f"forbidden {f.name} {{ center {vector(f.center)}  radius {length(f.radius_m)} }}"


def vector(v: Vec2) -> str:
    x, y = exact(v.x, "km"), exact(v.y, "km")
    if x is not None and y is not None:
        return f"({x}, {y}) km"
    return f"({number(v.x)}, {number(v.y)}) m"


def length(metres: float) -> str:
    km = exact(metres, "km")
    return f"{km} km" if km is not None else f"{number(metres)} m"


def angle(radians: float) -> str:
    deg = exact(radians, "deg")
    return f"{deg} deg" if deg is not None else f"{number(radians)} rad"


def exact(si: float, unit: str) -> str | None:
    """The shortest decimal in ``unit`` that the compiler converts back to ``si`` exactly (it
    multiplies by the unit's factor), if there is one near ``si / factor``."""
    factor = UNITS[unit].factor
    guess = si / factor
    for candidate in (guess, math.nextafter(guess, math.inf), math.nextafter(guess, -math.inf)):
        text = number(candidate)
        if float(text) * factor == si:
            return text
    return None


def number(x: float) -> str:
    """The shortest decimal that reads back as ``x`` (Python's repr), without a trailing .0."""
    text = repr(float(x))
    return text.removesuffix(".0")
