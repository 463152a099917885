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
from atcctl.lang.parser import ParseResult, parse
from atcctl.lang.schema import BLOCK_EXAMPLES, BLOCK_KINDS
from atcctl.lang.settings import Collector
from atcctl.model.overrides import Override
from atcctl.model.scenario import Scenario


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
                else "blocks are scenario, aircraft, forbidden, layer and controller",
            )
            continue
        if _header_ok(c, block):
            by_kind[block.kind].append(block)

    # Built in this order so that controllers can see the layers and the aircraft count.
    settings = scenario_settings(c, by_kind["scenario"])
    planes = tuple(a for a in (aircraft(c, b) for b in _unique(c, by_kind["aircraft"])) if a)
    areas = tuple(f for f in (forbidden(c, b) for b in _unique(c, by_kind["forbidden"])) if f)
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
