"""Syntax tree → the frozen SI scenario model, with unit, name and schema checks.

One pass over the blocks: settings are checked against the schema (atcctl/lang/schema.py),
quantities converted to SI with their dimension checked, ``extends`` resolved, references to
layers resolved, and controllers built with their layers' role defaults. Every problem becomes a
diagnostic with a span; compilation goes on after an error so that all of them are reported.
The language itself is described in docs/language.md.

Where the parts are: this module sorts the blocks and checks their headers; a block's settings
are gathered in atcctl/lang/settings.py (with the ``--set`` overrides of
atcctl/lang/overrides.py), read as typed values in atcctl/lang/values.py, and built into the
model in atcctl/lang/blocks.py and atcctl/lang/controllers.py.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from atcctl.diagnostics import Diagnostic, Span, capped, did_you_mean, sort_key
from atcctl.lang import ast
from atcctl.lang.blocks import aircraft, forbidden, layers, scenario_settings
from atcctl.lang.controllers import controller
from atcctl.lang.generators import generator
from atcctl.lang.parser import ParseResult, parse
from atcctl.lang.schema import BLOCK_EXAMPLES, BLOCK_KINDS, GENERATOR_KINDS
from atcctl.lang.settings import Collector
from atcctl.model.generators import Generated
from atcctl.model.overrides import Override
from atcctl.model.scenario import Aircraft, ForbiddenArea, Scenario, Settings


@dataclass
class CompileResult:
    scenario: Scenario | None  # None when there were errors
    diagnostics: list[Diagnostic]
    # the text of each --set override, for drawing diagnostics that point into it
    override_sources: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.scenario is not None


def compile_source(source: str, path: str, overrides: Sequence[Override] = ()) -> CompileResult:
    parsed = parse(source, path)
    c = Collector(overrides=tuple(overrides))
    scenario = _compile(path, source, parsed, c)
    diagnostics = capped(_dedupe(parsed.diagnostics + c.diagnostics))
    failed = any(d.is_error for d in diagnostics)
    return CompileResult(None if failed else scenario, diagnostics, c.override_sources)


def _dedupe(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    # A layer's broken setting is inherited by every layer that extends it: report it once.
    # (±X checks X for both ends: one report per code and place is enough.)
    seen: set[tuple[str, Span | None, str]] = set()
    out = []
    for d in sorted(diagnostics, key=sort_key):
        k = (d.code, d.span, d.message if d.span is None else "")
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out


def _compile(path: str, source: str, parsed: ParseResult, c: Collector) -> Scenario:
    by_kind: dict[str, list[ast.Block]] = {k: [] for k in BLOCK_KINDS}
    for block in parsed.blocks:
        if block.kind not in by_kind:
            guess = did_you_mean(block.kind, BLOCK_KINDS)
            c.error(
                "E101",
                f"unknown block kind '{block.kind}'",
                block.kind_span,
                f"did you mean '{guess}'?"
                if guess
                else "blocks are scenario, aircraft, forbidden, layer and controller, and the "
                "generators encounter, circle and traffic",
            )
            continue
        if _header_ok(c, block):
            by_kind[block.kind].append(block)

    # Built in this order so that controllers can see the layers and the aircraft count, and
    # generators the scenario's separation.
    settings = scenario_settings(c, by_kind["scenario"])
    planes, areas, generations = _aircraft_and_areas(c, by_kind, parsed.blocks, settings)
    defs = layers(c, _unique(c, by_kind["layer"]), parsed.broken)
    controllers = tuple(
        k
        for k in (
            controller(c, b, defs, len(planes), parsed) for b in _unique(c, by_kind["controller"])
        )
        if k
    )
    return Scenario(
        path=path,
        source=source,
        settings=settings,
        aircraft=planes,
        forbidden=areas,
        layers=tuple(defs.values()),
        controllers=controllers,
        generators=generations,
    )


Declared = tuple[tuple[Aircraft, ...], tuple[ForbiddenArea, ...]]


def _aircraft_and_areas(
    c: Collector,
    by_kind: dict[str, list[ast.Block]],
    blocks: Sequence[ast.Block],
    settings: Settings,
) -> tuple[tuple[Aircraft, ...], tuple[ForbiddenArea, ...], tuple[Generated, ...]]:
    """The aircraft and forbidden areas in the order of their blocks in the file, a generator's
    where the generator is (as ``atcctl expand`` writes them out), and the generators."""
    declared: dict[int, Declared] = {}  # by the id of the block
    for b in _unique(c, by_kind["aircraft"]):
        plane = aircraft(c, b)
        if plane is not None:
            declared[id(b)] = ((plane,), ())
    for b in _unique(c, by_kind["forbidden"]):
        area = forbidden(c, b)
        if area is not None:
            declared[id(b)] = ((), (area,))
    made: dict[int, Generated] = {}
    for kind in GENERATOR_KINDS:
        for b in _unique(c, by_kind[kind]):
            g = generator(c, b, settings)
            if g is not None:
                made[id(b)] = g
                declared[id(b)] = (g.aircraft, g.forbidden)
    in_order = [declared[id(b)] for b in blocks if id(b) in declared]
    planes = tuple(a for group, _ in in_order for a in group)
    areas = tuple(f for _, group in in_order for f in group)
    generations = tuple(made[id(b)] for b in blocks if id(b) in made)
    _check_generated_names(c, generations, planes, areas)
    return planes, areas, generations


def _check_generated_names(
    c: Collector,
    generated: Sequence[Generated],
    planes: Sequence[Aircraft],
    areas: Sequence[ForbiddenArea],
) -> None:
    """A generated aircraft or area whose name another one has (E109, at the generator)."""
    for g in generated:
        for kind, made, everything in (
            ("aircraft", g.aircraft, planes),
            ("forbidden area", g.forbidden, areas),
        ):
            own = {id(one) for one in made}
            names = {one.name for one in made}
            other = next((x for x in everything if x.name in names and id(x) not in own), None)
            if other is None:
                continue
            where = f" (at line {other.span.line})" if other.span is not None else ""
            c.error(
                "E109",
                f"{g.spec.kind} {g.spec.name} makes {kind} '{other.name}', a name already "
                f"taken{where}",
                g.spec.span,
                f"rename {g.spec.kind} {g.spec.name} or the other {kind}: names must be unique",
            )


def _header_ok(c: Collector, block: ast.Block) -> bool:
    if block.kind == "scenario":
        if block.name is not None:
            c.error(
                "E116",
                f"the scenario block takes a quoted title, found the name '{block.name}'",
                block.name_span,
                f'write scenario "{block.name}" {{ … }}',
            )
            return False
        return True
    if block.name is None:
        what = "a title" if block.title is not None else "no name"
        c.error(
            "E116",
            f"{block.kind} block has {what}: it needs a name",
            block.name_span or block.kind_span,
            f"e.g. {BLOCK_EXAMPLES[block.kind]}",
        )
        return False
    if block.extends is not None and block.kind != "layer":
        c.error(
            "E116",
            f"only layers can extend another block; {block.label} cannot",
            block.extends_span,
            "remove 'extends …', or copy the settings you need",
        )
        return False
    return True


def _unique(c: Collector, blocks: list[ast.Block]) -> list[ast.Block]:
    """The blocks with a name not used by an earlier one (a repeated name is reported)."""
    first: dict[str | None, ast.Block] = {}
    out = []
    for b in blocks:
        if b.name in first:
            prev = first[b.name]
            c.error(
                "E109",
                f"{b.kind} '{b.name}' is defined twice (first at line {prev.kind_span.line})",
                b.head_span,
                f"rename one of them: {b.kind} names must be unique",
            )
            continue
        first[b.name] = b
        out.append(b)
    return out


__all__ = ["CompileResult", "Override", "compile_source"]
