"""Syntax tree → the frozen SI scenario model, with unit, name and schema checks.

One pass over the blocks: settings are checked against the schema (atcctl/lang/schema.py),
quantities converted to SI with their dimension checked, ``extends`` resolved, references to
layers resolved, and controllers built with their layers' role defaults. Every problem becomes a
diagnostic with a span; compilation goes on after an error so that all of them are reported.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TypeVar

from atcctl.diagnostics import Diagnostic, Severity, Span, did_you_mean, sort_key
from atcctl.lang import ast
from atcctl.lang.parser import ParseResult, parse
from atcctl.lang.schema import (
    BLOCK_EXAMPLES,
    BLOCK_KINDS,
    SCHEMAS,
    Key,
    ValueKind,
    article,
    required_keys,
    setting_of,
)
from atcctl.model.resolve import declared_horizon, local_horizon_for, resolve_layer
from atcctl.model.scenario import (
    Aircraft,
    BiLevel,
    Controller,
    Discretization,
    ForbiddenArea,
    LayerDef,
    Range,
    Role,
    Scenario,
    Setpoints,
    Settings,
    SingleLevel,
    SqpMode,
    SqpSettings,
    Target,
    Vec2,
    Weights,
)
from atcctl.units import EXAMPLES, SI_UNIT, UNITS, Dimension

T = TypeVar("T")

MAX_MILLISECONDS = 10**12  # about 31 years: beyond any scenario, far below float precision loss


@dataclass
class CompileResult:
    scenario: Scenario | None  # None when there were errors
    diagnostics: list[Diagnostic]
    # the text of each --set override, for drawing diagnostics that point into it
    override_sources: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.scenario is not None


@dataclass(frozen=True)
class Override:
    """A setting given outside the file (``atcctl sweep --set rough.period=60``): ``keys`` is
    the path inside block ``name`` (``("period",)``, ``("setpoints", "radius")``), ``value`` the
    value as it would be written in the file. A bare number for a quantity is in SI units."""

    name: str
    keys: tuple[str, ...]
    value: str

    @property
    def label(self) -> str:
        return f"--set {self.name}.{'.'.join(self.keys)}={self.value}"


def compile_source(source: str, path: str, overrides: Sequence[Override] = ()) -> CompileResult:
    parsed = parse(source, path)
    compiler = _Compiler(path, source, parsed, overrides=tuple(overrides))
    scenario = compiler.run()
    diagnostics = _dedupe(parsed.diagnostics + compiler.diagnostics)
    failed = any(d.is_error for d in diagnostics)
    return CompileResult(None if failed else scenario, diagnostics, compiler.override_sources)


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


@dataclass(frozen=True)
class _Nested:
    """A nested block setting (weights, sqp, setpoints) after ``extends`` merging."""

    entries: Mapping[str, ast.Setting]
    setting: ast.Setting


_Raw = dict[str, "ast.Setting | _Nested"]


@dataclass
class _Compiler:
    path: str
    source: str
    parsed: ParseResult
    diagnostics: list[Diagnostic] = field(default_factory=list)
    misspelt: set[tuple[str, str]] = field(default_factory=set)  # (owner, the key it meant)
    overrides: tuple[Override, ...] = ()
    override_sources: dict[str, str] = field(default_factory=dict)

    # --- reporting ---

    def error(self, code: str, message: str, span: Span | None, hint: str | None = None) -> None:
        self.diagnostics.append(Diagnostic(code, Severity.ERROR, message, span, hint))

    # --- top level ---

    def run(self) -> Scenario:
        by_kind: dict[str, list[ast.Block]] = {k: [] for k in BLOCK_KINDS}
        for block in self.parsed.blocks:
            if block.kind not in by_kind:
                guess = did_you_mean(block.kind, BLOCK_KINDS)
                self.error(
                    "E101",
                    f"unknown block kind '{block.kind}'",
                    block.kind_span,
                    f"did you mean '{guess}'?"
                    if guess
                    else "blocks are scenario, aircraft, forbidden, layer and controller",
                )
                continue
            if self.check_header(block):
                by_kind[block.kind].append(block)

        settings = self.scenario_settings(by_kind["scenario"])
        aircraft = tuple(
            a for a in (self.aircraft(b) for b in self.unique(by_kind["aircraft"])) if a
        )
        forbidden = tuple(
            f for f in (self.forbidden(b) for b in self.unique(by_kind["forbidden"])) if f
        )
        layers = self.layers(self.unique(by_kind["layer"]))
        controllers = tuple(
            c
            for c in (
                self.controller(b, layers, len(aircraft))
                for b in self.unique(by_kind["controller"])
            )
            if c
        )
        return Scenario(
            path=self.path,
            source=self.source,
            settings=settings,
            aircraft=aircraft,
            forbidden=forbidden,
            layers=tuple(layers.values()),
            controllers=controllers,
        )

    def check_header(self, block: ast.Block) -> bool:
        if block.kind == "scenario":
            if block.name is not None:
                self.error(
                    "E116",
                    f"the scenario block takes a quoted title, found the name '{block.name}'",
                    block.name_span,
                    f'write scenario "{block.name}" {{ … }}',
                )
                return False
            return True
        if block.name is None:
            what = "a title" if block.title is not None else "no name"
            self.error(
                "E116",
                f"{block.kind} block has {what}: it needs a name",
                block.name_span or block.kind_span,
                f"e.g. {BLOCK_EXAMPLES[block.kind]}",
            )
            return False
        if block.extends is not None and block.kind != "layer":
            self.error(
                "E116",
                f"only layers can extend another block; {block.label} cannot",
                block.extends_span,
                "remove 'extends …', or copy the settings you need",
            )
            return False
        return True

    def unique(self, blocks: list[ast.Block]) -> list[ast.Block]:
        first: dict[str | None, ast.Block] = {}
        out = []
        for b in blocks:
            if b.name in first:
                prev = first[b.name]
                self.error(
                    "E109",
                    f"{b.kind} '{b.name}' is defined twice (first at line {prev.kind_span.line})",
                    b.head_span,
                    f"rename one of them: {b.kind} names must be unique",
                )
                continue
            first[b.name] = b
            out.append(b)
        return out

    # --- settings of one body ---

    def collect(self, body: ast.Body, schema: str, owner: str, with_overrides: bool = True) -> _Raw:
        keys = SCHEMAS[schema]
        raw: _Raw = {}
        for s in body.settings:
            spec = keys.get(s.key)
            if spec is None:
                guess = self.unknown_setting(s, schema, owner)
                if guess is not None:
                    # "hedding" already says "did you mean 'heading'": no "has no 'heading'" too
                    self.misspelt.add((owner, guess))
                continue
            if s.key in raw:
                prev = raw[s.key]
                line = (prev.setting if isinstance(prev, _Nested) else prev).key_span.line
                self.error(
                    "E107",
                    f"'{s.key}' is set twice in {owner} (first at line {line})",
                    s.key_span,
                    "remove one of them",
                )
                continue
            if spec.kind is ValueKind.BLOCK:
                if not isinstance(s.value, ast.Body):
                    self.error(
                        "E106",
                        f"'{s.key}' in {owner} expects a block {{ … }}, found a value",
                        s.value.span,
                        f"write {spec.example}",
                    )
                    continue
                assert spec.block is not None
                inner = self.collect(s.value, spec.block, f"{s.key} of {owner}")
                raw[s.key] = _Nested(
                    {k: v for k, v in inner.items() if isinstance(v, ast.Setting)}, s
                )
            else:
                if isinstance(s.value, ast.Body):
                    self.error(
                        "E106",
                        f"'{s.key}' in {owner} expects {spec.expects()}, found a block {{ … }}",
                        s.value.span,
                        f"write {spec.example}",
                    )
                    continue
                raw[s.key] = s
        kind, _, name = owner.partition(" ")
        for override in self.overrides if with_overrides else ():
            if kind in BLOCK_KINDS and name == override.name:
                body = self.override_body(override, schema)
                raw = _merge(raw, self.collect(body, schema, owner, with_overrides=False))
        return raw

    def override_body(self, override: Override, schema: str) -> ast.Body:
        """The override as the body of a block, parsed like file text (so a bad value gets
        the same diagnostics, pointing at the --set text)."""
        value = override.value.strip()
        last = setting_of(schema, override.keys)
        if last is not None and last.dimension is not Dimension.NONE and _is_number(value):
            value = f"{value} {SI_UNIT[last.dimension]}"
        text = "".join(f"{k} {{ " for k in override.keys[:-1]) + f"{override.keys[-1]} {value}"
        text += " }" * (len(override.keys) - 1)
        parsed = parse(f"set {override.name} {{ {text} }}", override.label)
        self.diagnostics.extend(parsed.diagnostics)
        if not parsed.blocks:
            return ast.Body((), Span.point(override.label, 1, 1))
        self.override_sources[override.label] = f"set {override.name} {{ {text} }}"
        return parsed.blocks[0].body

    def unknown_setting(self, s: ast.Setting, schema: str, owner: str) -> str | None:
        keys = SCHEMAS[schema]
        guess = did_you_mean(s.key, keys)
        elsewhere = [k for k, sch in SCHEMAS.items() if s.key in sch and k != schema]
        if guess:
            hint = ""
        elif elsewhere:
            hint = (
                f"'{s.key}' is a setting of {' and '.join(elsewhere)}; {owner} takes "
                + ", ".join(keys)
            )
        else:
            hint = f"{owner.split(' ')[0]} takes: " + ", ".join(keys)
        message = f"unknown setting '{s.key}' in {owner}"
        if guess:
            message += f" — did you mean '{guess}'?"
            hint = f"replace '{s.key}' with '{guess}'"
        self.error("E102", message, s.key_span, hint)
        return guess

    def require(self, raw: _Raw, schema: str, owner: str, span: Span) -> bool:
        missing = [k for k in required_keys(schema) if k not in raw]
        for k in missing:
            if (owner, k) in self.misspelt:
                continue
            self.error(
                "E108",
                f"{owner} has no '{k}'",
                span,
                f"add it, e.g. {SCHEMAS[schema][k].example}",
            )
        return not missing

    # --- values ---

    def value_of(self, raw: _Raw, key: str, schema: str, owner: str) -> object | None:
        """The SI value of ``key`` (None when absent or broken)."""
        s = raw.get(key)
        if s is None or isinstance(s, _Nested):
            return None
        spec = SCHEMAS[schema][key]
        assert not isinstance(s.value, ast.Body)
        return self.convert(spec, s.value, owner)

    def convert(self, spec: Key, value: ast.Value, owner: str) -> object | None:
        kind = spec.kind
        if kind is ValueKind.QUANTITY:
            if not isinstance(value, ast.Number):
                return self.wrong_kind(spec, value, owner)
            return self.quantity(spec, value, owner)
        if kind is ValueKind.VECTOR:
            if not isinstance(value, ast.Vector):
                return self.wrong_kind(spec, value, owner)
            return self.vector(spec, value, owner)
        if kind is ValueKind.RANGE:
            if isinstance(value, ast.Number):
                q = self.quantity(spec, value, owner)
                return None if q is None else Range(q, q)
            if not isinstance(value, ast.RangeValue):
                return self.wrong_kind(spec, value, owner)
            return self.range(spec, value, owner)
        if kind in (ValueKind.COUNT, ValueKind.NUMBER):
            if not isinstance(value, ast.Number):
                return self.wrong_kind(spec, value, owner)
            if not self.finite(spec, value, owner):
                return None
            if value.unit is not None:
                self.error(
                    "E103",
                    f"'{spec.name}' in {owner} is a plain number, found the unit '{value.unit}'",
                    value.unit_span,
                    f"remove the unit: {spec.example}",
                )
                return None
            if kind is ValueKind.COUNT:
                return self.count(spec, value, owner)
            return value.value
        if kind is ValueKind.SWITCH and isinstance(value, ast.Number):
            # on, with this value instead of the default (a layer's own separation minimum)
            length = self.quantity(spec, value, owner)
            if length is not None and not (length > 0 and math.isfinite(length)):
                self.error(
                    "E112",
                    f"'{spec.name}' in {owner} must be positive, found "
                    f"{value.text} {value.unit or ''}".rstrip(),
                    value.span,
                    f"use a length greater than zero, or write {spec.name} off",
                )
                return None
            return length
        # words
        if not isinstance(value, ast.Word):
            return self.wrong_kind(spec, value, owner)
        if kind in (ValueKind.BOOL, ValueKind.SWITCH):
            if value.name in ("on", "off"):
                return value.name == "on"
            or_length = f", or a length: {spec.name} 11 km" if kind is ValueKind.SWITCH else ""
            self.error(
                "E114",
                f"'{spec.name}' in {owner} is {kind.value}, found '{value.name}'",
                value.span,
                f"write {spec.name} on, or {spec.name} off{or_length}",
            )
            return None
        if kind is ValueKind.CHOICE:
            if value.name in spec.choices:
                return value.name
            guess = did_you_mean(value.name, spec.choices)
            self.error(
                "E114",
                f"'{spec.name}' in {owner} is {spec.expects()}, found '{value.name}'",
                value.span,
                f"did you mean '{guess}'?" if guess else f"write {spec.example}",
            )
            return None
        return value.name

    def wrong_kind(self, spec: Key, value: ast.Value, owner: str) -> object | None:
        found = {
            ast.Number: "a single number",
            ast.Vector: "a vector",
            ast.RangeValue: "a range",
            ast.Word: "a name",
        }[type(value)]
        if isinstance(value, ast.Word):
            found = f"the name '{value.name}'"
        self.error(
            "E106",
            f"'{spec.name}' in {owner} expects {spec.expects()}, found {found}",
            value.span,
            f"write {spec.example}",
        )
        return None

    def unit_of(
        self, spec: Key, num: ast.Number, unit: str | None, unit_span: Span | None, owner: str
    ) -> float | None:
        """SI value of ``num`` in ``unit``, checking the unit's dimension against the key's."""
        dim = spec.dimension
        if not self.finite(spec, num, owner):
            return None
        if unit is None:
            self.error(
                "E104",
                f"expected a unit after {num.text}, e.g. {EXAMPLES[dim]}",
                num.number_span,
                f"'{spec.name}' in {owner} is {article(str(dim))}: write {spec.example}",
            )
            return None
        u = UNITS.get(unit)
        if u is None:
            guess = did_you_mean(unit, [n for n, x in UNITS.items() if x.dimension is dim])
            self.error(
                "E105",
                f"'{unit}' is not a unit: expected {article(str(dim))} unit after {num.text}, "
                f"e.g. {EXAMPLES[dim]}",
                unit_span,
                f"did you mean '{guess}'?" if guess else f"write {spec.example}",
            )
            return None
        if u.dimension is not dim:
            self.error(
                "E103",
                f"'{spec.name}' in {owner} expects {article(str(dim))}, found '{unit}' "
                f"({article(str(u.dimension))})",
                unit_span,
                f"use {article(str(dim))} unit: {EXAMPLES[dim]}",
            )
            return None
        return u.to_si(num.value)

    def finite(self, spec: Key, num: ast.Number, owner: str) -> bool:
        if math.isfinite(num.value) and abs(num.value) < 1e300:
            return True
        self.error(
            "E112",
            f"'{spec.name}' in {owner}: {num.text} is not a finite number",
            num.number_span,
            f"e.g. {spec.example}",
        )
        return False

    def quantity(self, spec: Key, num: ast.Number, owner: str) -> float | None:
        return self.unit_of(spec, num, num.unit, num.unit_span, owner)

    def vector(self, spec: Key, v: ast.Vector, owner: str) -> Vec2 | None:
        if v.unit is not None and (v.x.unit is not None or v.y.unit is not None):
            self.error(
                "E106",
                f"'{spec.name}' in {owner} has units both inside and after the parentheses",
                v.span,
                "write (x, y) UNIT or (x UNIT, y UNIT)",
            )
            return None
        x = self.unit_of(spec, v.x, v.x.unit or v.unit, v.x.unit_span or v.unit_span, owner)
        y = self.unit_of(spec, v.y, v.y.unit or v.unit, v.y.unit_span or v.unit_span, owner)
        return None if x is None or y is None else Vec2(x, y)

    def range(self, spec: Key, r: ast.RangeValue, owner: str) -> Range | None:
        if r.plus_minus and r.high.text[:1] in "+-":
            self.error(
                "E112",
                f"'{spec.name}' in {owner}: ± takes an unsigned number, found ±{r.high.text}",
                r.span,
                f"write ±{r.high.text.lstrip('+-')}, or LOW .. HIGH",
            )
            return None
        # "180 .. 220 m/s": a unit written once at the end applies to both ends.
        low_unit = r.low.unit or r.high.unit
        low_span = r.low.unit_span or r.high.unit_span
        low = self.unit_of(spec, r.low, low_unit, low_span, owner)
        high = self.unit_of(
            spec, r.high, r.high.unit or r.low.unit, r.high.unit_span or r.low.unit_span, owner
        )
        if low is None or high is None:
            return None
        if low > high:
            self.error(
                "E113",
                f"'{spec.name}' in {owner} is an empty range: {r.low.text} > {r.high.text}",
                r.span,
                "write the lower bound first: LOW .. HIGH",
            )
            return None
        return Range(low, high)

    def count(self, spec: Key, num: ast.Number, owner: str) -> int | None:
        if not float(num.value).is_integer() or num.value < 1:
            self.error(
                "E112",
                f"'{spec.name}' in {owner} must be a positive whole number, found {num.text}",
                num.span,
                f"e.g. {spec.example}",
            )
            return None
        return int(num.value)

    def positive(
        self, value: float | None, raw: _Raw, key: str, owner: str, allow_zero: bool = False
    ) -> float | None:
        if value is None:
            return None
        if value < 0 or (value == 0 and not allow_zero) or not math.isfinite(value):
            s = raw[key]
            assert isinstance(s, ast.Setting)
            self.error(
                "E112",
                f"'{key}' in {owner} must be {'non-negative' if allow_zero else 'positive'}, "
                f"found {_shown(s)}",
                s.value.span,
                "use a value greater than zero" if not allow_zero else "use 0 or more",
            )
            return None
        return value

    def millis(self, raw: _Raw, key: str, owner: str, schema: str) -> int | None:
        """A positive time as exact integer milliseconds (the scheduler's clock)."""
        seconds = self.positive(_float(self.value_of(raw, key, schema, owner)), raw, key, owner)
        if seconds is None:
            return None
        ms = seconds * 1000.0
        whole = round(ms)
        if abs(ms - whole) > 1e-6 or whole < 1 or whole > MAX_MILLISECONDS:
            s = raw[key]
            assert isinstance(s, ast.Setting)
            self.error(
                "E112",
                f"'{key}' in {owner} must be a whole number of milliseconds from 1 ms to "
                f"{MAX_MILLISECONDS // 3_600_000:,} h, found {_shown(s)}",
                s.value.span,
                "time is exact in atcctl: round it to the millisecond",
            )
            return None
        return whole

    # --- blocks ---

    def scenario_settings(self, blocks: list[ast.Block]) -> Settings:
        if not blocks:
            return Settings()
        for extra in blocks[1:]:
            self.error(
                "E115",
                f"a second scenario block (the first is at line {blocks[0].kind_span.line})",
                extra.kind_span,
                "merge the settings into one scenario block",
            )
        b = blocks[0]
        owner = "scenario"
        raw = self.collect(b.body, "scenario", owner)
        defaults = Settings()
        duration = self.millis(raw, "duration", owner, "scenario") if "duration" in raw else None
        step = self.millis(raw, "step", owner, "scenario") if "step" in raw else defaults.step_ms
        sep = self.positive(
            _float(self.value_of(raw, "separation", "scenario", owner)), raw, "separation", owner
        )
        arrival = self.positive(
            _float(self.value_of(raw, "arrival", "scenario", owner)), raw, "arrival", owner
        )
        return Settings(
            title=b.title or "",
            duration_ms=duration,
            step_ms=step if step is not None else defaults.step_ms,
            separation_m=sep if sep is not None else defaults.separation_m,
            arrival_m=arrival if arrival is not None else defaults.arrival_m,
            span=b.kind_span,
            spans=_spans_of(raw),
        )

    def aircraft(self, b: ast.Block) -> Aircraft | None:
        owner = f"aircraft {b.name}"
        raw = self.collect(b.body, "aircraft", owner)
        complete = self.require(raw, "aircraft", owner, b.head_span)
        position = self.value_of(raw, "position", "aircraft", owner)
        heading = self.value_of(raw, "heading", "aircraft", owner)
        speed = self.positive(
            _float(self.value_of(raw, "speed", "aircraft", owner)), raw, "speed", owner
        )
        destination = self.value_of(raw, "destination", "aircraft", owner)
        if not complete or not isinstance(position, Vec2) or not isinstance(destination, Vec2):
            return None
        if not isinstance(heading, float) or speed is None:
            return None
        assert b.name is not None
        return Aircraft(b.name, position, heading, speed, destination, b.head_span, _spans_of(raw))

    def forbidden(self, b: ast.Block) -> ForbiddenArea | None:
        owner = f"forbidden area {b.name}"
        raw = self.collect(b.body, "forbidden", owner)
        complete = self.require(raw, "forbidden", owner, b.head_span)
        center = self.value_of(raw, "center", "forbidden", owner)
        radius = self.positive(
            _float(self.value_of(raw, "radius", "forbidden", owner)), raw, "radius", owner
        )
        if not complete or not isinstance(center, Vec2) or radius is None:
            return None
        assert b.name is not None
        return ForbiddenArea(b.name, center, radius, b.head_span, _spans_of(raw))

    # --- layers ---

    def layers(self, blocks: list[ast.Block]) -> dict[str, LayerDef]:
        by_name = {b.name: b for b in blocks if b.name is not None}
        raws: dict[str, _Raw | None] = {}

        def merged(name: str) -> _Raw | None:
            # Follow `extends` up to a layer without one (iteratively: a chain may be long),
            # then merge back down, remembering every layer on the way.
            chain: list[str] = []
            current: str | None = name
            while current is not None and current not in raws:
                if current in chain:
                    b = by_name[chain[-1]]
                    cycle = " → ".join((*chain[chain.index(current) :], current))
                    self.error(
                        "E111",
                        f"layer {chain[-1]} extends itself through {cycle}",
                        b.extends_span,
                        "remove one 'extends' to break the cycle",
                    )
                    for n in chain:
                        raws[n] = None
                    return None
                chain.append(current)
                parent = by_name[current].extends
                if parent is not None and parent not in by_name:
                    b = by_name[current]
                    if ("layer", parent) not in self.parsed.broken:
                        self.undefined_layer(parent, b.extends_span, by_name)
                    for n in chain:
                        raws[n] = None
                    return None
                current = parent
            base: _Raw | None = raws[current] if current is not None else {}
            for n in reversed(chain):
                own = self.collect(by_name[n].body, "layer", f"layer {n}")
                base = None if base is None else _merge(base, own)
                raws[n] = base
            return raws[name]

        out: dict[str, LayerDef] = {}
        for name, b in by_name.items():
            raw = merged(name)
            if raw is None:
                continue
            defn = self.layer(b, raw)
            if defn is not None:
                out[name] = defn
        return out

    def undefined_layer(self, name: str, span: Span | None, known: Mapping[str, object]) -> None:
        guess = did_you_mean(name, known)
        self.error(
            "E110",
            f"undefined layer '{name}'" + (f" — did you mean '{guess}'?" if guess else ""),
            span,
            f"did you mean '{guess}'?"
            if guess
            else (
                "define it: " + BLOCK_EXAMPLES["layer"]
                if not known
                else "known layers: " + ", ".join(sorted(known))
            ),
        )

    def layer(self, b: ast.Block, raw: _Raw) -> LayerDef | None:
        assert b.name is not None
        owner = f"layer {b.name}"
        complete = self.require(raw, "layer", owner, b.head_span)
        period = self.millis(raw, "period", owner, "layer") if "period" in raw else None
        horizon = self.value_of(raw, "horizon", "layer", owner)
        lookahead = self.millis(raw, "lookahead", owner, "layer") if "lookahead" in raw else None
        speed = self.value_of(raw, "speed", "layer", owner)
        accel = self.value_of(raw, "accel", "layer", owner) if "accel" in raw else Range(0.0, 0.0)
        turn = self.value_of(raw, "turn", "layer", owner)
        separation = self.value_of(raw, "separation", "layer", owner)
        model = self.value_of(raw, "model", "layer", owner)
        closest = self.value_of(raw, "closest_approach", "layer", owner)
        weights = self.weights(raw.get("weights"), owner)
        sqp = self.sqp(raw.get("sqp"), owner)
        if isinstance(speed, Range) and speed.low <= 0:
            s = raw["speed"]
            assert isinstance(s, ast.Setting)
            self.error(
                "E112",
                f"'speed' in {owner} must be positive, found {_shown(s)}",
                s.value.span,
                "the aircraft model needs a positive airspeed",
            )
            speed = None
        if "horizon" in raw and "lookahead" in raw:
            s = raw["lookahead"]
            assert isinstance(s, ast.Setting)
            self.error(
                "E118",
                f"{owner} sets both 'horizon' and 'lookahead'",
                s.key_span,
                "keep one: lookahead is horizon × period",
            )
            return None
        if lookahead is not None and period is not None and lookahead % period != 0:
            nearest = period * max(1, round(lookahead / period))
            s = raw["lookahead"]
            assert isinstance(s, ast.Setting)
            self.error(
                "E118",
                f"'lookahead' in {owner} ({lookahead / 1000:g} s) is not a whole number of "
                f"periods ({period / 1000:g} s)",
                s.value.span,
                f"use a multiple of the period, e.g. lookahead {nearest / 1000:g} s",
            )
            return None
        if not complete or period is None or not isinstance(speed, Range):
            return None
        if not isinstance(turn, Range) or not isinstance(accel, Range):
            return None
        if weights is None or sqp is None:
            return None
        if ("horizon" in raw and horizon is None) or ("separation" in raw and separation is None):
            return None
        if ("model" in raw and model is None) or ("closest_approach" in raw and closest is None):
            return None
        return LayerDef(
            name=b.name,
            period_ms=period,
            horizon=horizon if isinstance(horizon, int) else None,
            lookahead_ms=lookahead,
            speed=speed,
            accel=accel,
            turn=turn,
            weights=weights,
            separation=None if separation is None else separation is not False,
            separation_m=separation if isinstance(separation, float) else None,
            model=Discretization(model) if isinstance(model, str) else Discretization.EXACT,
            sqp=sqp,
            closest_approach=closest is True,
            extends=b.extends,
            span=b.head_span,
            spans=_spans_of(raw),
        )

    def nested(self, n: ast.Setting | _Nested | None) -> _Raw:
        return dict(n.entries) if isinstance(n, _Nested) else {}

    def weights(self, n: ast.Setting | _Nested | None, owner: str) -> Weights | None:
        raw = self.nested(n)
        where = f"weights of {owner}"
        values: dict[str, float] = {}
        ok = True
        for key in SCHEMAS["weights"]:
            v = self.positive(
                _float(self.value_of(raw, key, "weights", where)), raw, key, where, allow_zero=True
            )
            if key in raw and v is None:
                ok = False
            elif v is not None:
                values[key] = v
        return Weights(**values) if ok else None

    def sqp(self, n: ast.Setting | _Nested | None, owner: str) -> SqpSettings | None:
        raw = self.nested(n)
        where = f"sqp of {owner}"
        d = SqpSettings()
        mode = self.value_of(raw, "mode", "sqp", where)
        tol = self.positive(
            _float(self.value_of(raw, "tolerance", "sqp", where)), raw, "tolerance", where
        )
        iters = self.value_of(raw, "max_iterations", "sqp", where)
        qp = self.value_of(raw, "qp", "sqp", where)
        if any(
            k in raw and v is None
            for k, v in (("mode", mode), ("tolerance", tol), ("max_iterations", iters), ("qp", qp))
        ):
            return None
        return SqpSettings(
            mode=SqpMode(mode) if isinstance(mode, str) else d.mode,
            tolerance=tol if tol is not None else d.tolerance,
            max_iterations=iters if isinstance(iters, int) else d.max_iterations,
            qp=qp if isinstance(qp, str) else d.qp,
        )

    # --- controllers ---

    def ref(
        self, raw: _Raw, key: str, owner: str, layers: Mapping[str, LayerDef]
    ) -> LayerDef | None:
        name = self.value_of(raw, key, "controller", owner)
        if not isinstance(name, str):
            return None
        found = layers.get(name)
        if found is None:
            s = raw[key]
            assert isinstance(s, ast.Setting)
            declared = {b.name for b in self.parsed.blocks if b.kind == "layer" and b.name}
            if name not in declared and ("layer", name) not in self.parsed.broken:
                self.undefined_layer(name, s.value.span, {n: None for n in declared})
        return found

    def controller(
        self, b: ast.Block, layers: Mapping[str, LayerDef], n_aircraft: int
    ) -> Controller | None:
        assert b.name is not None
        owner = f"controller {b.name}"
        raw = self.collect(b.body, "controller", owner)
        bilevel_keys = [k for k in ("global", "local", "setpoints") if k in raw]
        if "layer" in raw:
            if bilevel_keys:
                self.error(
                    "E117",
                    f"{owner} mixes a single-level 'layer' with bi-level "
                    + ", ".join(f"'{k}'" for k in bilevel_keys),
                    b.head_span,
                    "a controller is either { layer NAME } or { global NAME  local NAME  "
                    "setpoints { … } }",
                )
                return None
            defn = self.ref(raw, "layer", owner, layers)
            if defn is None:
                return None
            layer_setting = raw["layer"]
            assert isinstance(layer_setting, ast.Setting)
            if not self.has_horizon(defn, owner, "single-level", layer_setting.value.span):
                return None
            layer = resolve_layer(defn, Role.SINGLE, n_aircraft)
            return SingleLevel(b.name, layer, span=b.head_span, spans=_spans_of(raw))
        missing = [k for k in ("global", "local", "setpoints") if k not in raw]
        if missing and all((owner, k) in self.misspelt for k in missing):
            return None  # `globl rough` already says "did you mean 'global'"
        if missing:
            self.error(
                "E117",
                f"{owner} has no " + " and no ".join(f"'{k}'" for k in missing),
                b.head_span,
                "a controller is either { layer NAME } or { global NAME  local NAME  "
                "setpoints { radius … } }",
            )
            return None
        g = self.ref(raw, "global", owner, layers)
        loc = self.ref(raw, "local", owner, layers)
        sp = self.setpoints(raw["setpoints"], owner, g)
        if g is None or loc is None or sp is None:
            return None
        g_setting = raw["global"]
        assert isinstance(g_setting, ast.Setting)
        if not self.has_horizon(g, owner, "global", g_setting.value.span):
            return None
        auto = local_horizon_for(sp.count, sp.every_ms, loc.period_ms)
        return BiLevel(
            b.name,
            resolve_layer(g, Role.GLOBAL, n_aircraft),
            resolve_layer(loc, Role.LOCAL, n_aircraft, horizon=auto),
            sp,
            span=b.head_span,
            spans=_spans_of(raw),
        )

    def has_horizon(self, defn: LayerDef, owner: str, role: str, span: Span) -> bool:
        if declared_horizon(defn) is not None:
            return True
        self.error(
            "E118",
            f"layer {defn.name} has no 'horizon' or 'lookahead', but {owner} uses it as its "
            f"{role} layer",
            span,
            f"add e.g. 'horizon 8' or 'lookahead 30 min' to layer {defn.name} (only a bi-level "
            "controller's local layer gets an automatic horizon)",
        )
        return False

    def setpoints(
        self, n: ast.Setting | _Nested, owner: str, g: LayerDef | None
    ) -> Setpoints | None:
        raw = self.nested(n)
        where = f"setpoints of {owner}"
        setting = n.setting if isinstance(n, _Nested) else n
        if not self.require(raw, "setpoints", where, setting.key_span):
            return None
        count = self.value_of(raw, "count", "setpoints", where)
        every = self.millis(raw, "every", where, "setpoints") if "every" in raw else None
        radius = self.positive(
            _float(self.value_of(raw, "radius", "setpoints", where)), raw, "radius", where
        )
        target = self.value_of(raw, "target", "setpoints", where)
        feedback = self.value_of(raw, "feedback", "setpoints", where)
        if any(
            k in raw and v is None
            for k, v in (
                ("count", count),
                ("every", every),
                ("target", target),
                ("feedback", feedback),
            )
        ):
            return None
        if radius is None:
            return None
        if every is None:
            if g is None:
                return None
            every = g.period_ms
        return Setpoints(
            count=count if isinstance(count, int) else 2,
            every_ms=every,
            radius_m=radius,
            target=Target(target) if isinstance(target, str) else Target.FINAL,
            feedback=feedback if isinstance(feedback, bool) else False,
            span=setting.key_span,
            spans=_spans_of(raw),
        )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _merge(base: _Raw, own: _Raw) -> _Raw:
    """``extends``: the parent's settings, then the layer's own; nested blocks merge key by key."""
    out = dict(base)
    # horizon and lookahead say the same thing: a layer that gives one replaces the other
    for key, other in (("horizon", "lookahead"), ("lookahead", "horizon")):
        if key in own:
            out.pop(other, None)
    for key, value in own.items():
        prev = out.get(key)
        if isinstance(prev, _Nested) and isinstance(value, _Nested):
            out[key] = _Nested({**prev.entries, **value.entries}, value.setting)
        else:
            out[key] = value
    return out


def _spans_of(raw: _Raw) -> Mapping[str, Span]:
    return MappingProxyType(
        {k: (v.setting.span if isinstance(v, _Nested) else v.span) for k, v in raw.items()}
    )


def _float(value: object) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _shown(s: ast.Setting) -> str:
    v = s.value
    if isinstance(v, ast.Number):
        return f"{v.text} {v.unit}" if v.unit else v.text
    if isinstance(v, ast.RangeValue):
        return f"{v.low.text} .. {v.high.text}" + (f" {v.high.unit}" if v.high.unit else "")
    return "this value"


__all__ = ["CompileResult", "compile_source"]
