"""Syntax tree → the frozen SI scenario model, with unit, name and schema checks.

One pass over the blocks: settings are checked against the schema (atcctl/lang/schema.py),
quantities converted to SI with their dimension checked, ``extends`` resolved, references to
layers resolved, and controllers built with their layers' role defaults. Every problem becomes a
diagnostic with a span; compilation goes on after an error so that all of them are reported.
The language itself is described in docs/language.md. A block's settings are gathered in
atcctl/lang/settings.py (with the ``--set`` overrides of atcctl/lang/overrides.py) and read as
typed values in atcctl/lang/values.py.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from atcctl.diagnostics import Diagnostic, Span, did_you_mean, sort_key
from atcctl.lang import ast
from atcctl.lang.overrides import Override
from atcctl.lang.parser import ParseResult, parse
from atcctl.lang.schema import BLOCK_EXAMPLES, BLOCK_KINDS, SCHEMAS
from atcctl.lang.settings import Collector, merge
from atcctl.lang.values import Bound, Raw, Values, shown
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
    Weights,
)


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
    diagnostics = _dedupe(parsed.diagnostics + c.diagnostics)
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


# --- blocks ---


def scenario_settings(c: Collector, blocks: list[ast.Block]) -> Settings:
    if not blocks:
        return Settings()
    for extra in blocks[1:]:
        c.error(
            "E115",
            f"a second scenario block (the first is at line {blocks[0].kind_span.line})",
            extra.kind_span,
            "merge the settings into one scenario block",
        )
    b = blocks[0]
    v = c.values(c.collect(b.body, "scenario", "scenario"), "scenario", "scenario")
    defaults = Settings()
    duration = v.millis("duration")
    step = v.millis("step")
    separation = v.quantity("separation", Bound.POSITIVE)
    arrival = v.quantity("arrival", Bound.POSITIVE)
    return Settings(
        title=b.title or "",
        duration_ms=duration,
        step_ms=step if step is not None else defaults.step_ms,
        separation_m=separation if separation is not None else defaults.separation_m,
        arrival_m=arrival if arrival is not None else defaults.arrival_m,
        span=b.kind_span,
        spans=v.spans(),
    )


def aircraft(c: Collector, b: ast.Block) -> Aircraft | None:
    assert b.name is not None
    owner = f"aircraft {b.name}"
    v = c.values(c.collect(b.body, "aircraft", owner), "aircraft", owner)
    complete = c.require(v, b.head_span)
    position = v.vector("position")
    heading = v.quantity("heading")
    speed = v.quantity("speed", Bound.POSITIVE)
    destination = v.vector("destination")
    if not complete or position is None or destination is None:
        return None
    if heading is None or speed is None:
        return None
    return Aircraft(b.name, position, heading, speed, destination, b.head_span, v.spans())


def forbidden(c: Collector, b: ast.Block) -> ForbiddenArea | None:
    assert b.name is not None
    owner = f"forbidden area {b.name}"
    v = c.values(c.collect(b.body, "forbidden", owner), "forbidden", owner)
    complete = c.require(v, b.head_span)
    center = v.vector("center")
    radius = v.quantity("radius", Bound.POSITIVE)
    if not complete or center is None or radius is None:
        return None
    return ForbiddenArea(b.name, center, radius, b.head_span, v.spans())


# --- layers ---


def layers(
    c: Collector, blocks: list[ast.Block], broken: set[tuple[str, str]]
) -> dict[str, LayerDef]:
    """The layers by name, each with what it ``extends`` merged in. ``broken`` are the blocks
    the parser could not read: an ``extends`` naming one of them is not reported again."""
    by_name = {b.name: b for b in blocks if b.name is not None}
    raws: dict[str, Raw | None] = {}

    def merged(name: str) -> Raw | None:
        # Follow `extends` up to a layer without one (iteratively: a chain may be long),
        # then merge back down, remembering every layer on the way.
        chain: list[str] = []
        current: str | None = name
        while current is not None and current not in raws:
            if current in chain:
                b = by_name[chain[-1]]
                cycle = " → ".join((*chain[chain.index(current) :], current))
                c.error(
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
                if ("layer", parent) not in broken:
                    undefined_layer(c, parent, b.extends_span, by_name)
                for n in chain:
                    raws[n] = None
                return None
            current = parent
        base: Raw | None = raws[current] if current is not None else {}
        for n in reversed(chain):
            own = c.collect(by_name[n].body, "layer", f"layer {n}")
            base = None if base is None else merge(base, own)
            raws[n] = base
        return raws[name]

    out: dict[str, LayerDef] = {}
    for name, b in by_name.items():
        raw = merged(name)
        if raw is None:
            continue
        defn = layer(c, b, raw)
        if defn is not None:
            out[name] = defn
    return out


def undefined_layer(
    c: Collector, name: str, span: Span | None, known: Mapping[str, object]
) -> None:
    guess = did_you_mean(name, known)
    c.error(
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


def layer(c: Collector, b: ast.Block, raw: Raw) -> LayerDef | None:
    assert b.name is not None
    owner = f"layer {b.name}"
    v = c.values(raw, "layer", owner)
    complete = c.require(v, b.head_span)
    period = v.millis("period")
    horizon = v.count("horizon")
    lookahead = v.millis("lookahead")
    speed = v.range("speed")
    accel = v.range("accel") if "accel" in v else Range(0.0, 0.0)
    turn = v.range("turn")
    separation = v.switch("separation")
    model = v.choice("model")
    closest = v.flag("closest_approach")
    weights_ = weights(v.nested("weights"))
    sqp_ = sqp(v.nested("sqp"))
    if speed is not None and speed.low <= 0:
        s = v.setting("speed")
        c.error(
            "E112",
            f"'speed' in {owner} must be positive, found {shown(s)}",
            s.value.span,
            "the aircraft model needs a positive airspeed",
        )
        speed = None
    if "horizon" in v and "lookahead" in v:
        c.error(
            "E118",
            f"{owner} sets both 'horizon' and 'lookahead'",
            v.setting("lookahead").key_span,
            "keep one: lookahead is horizon × period",
        )
        return None
    if lookahead is not None and period is not None and lookahead % period != 0:
        nearest = period * max(1, round(lookahead / period))
        c.error(
            "E118",
            f"'lookahead' in {owner} ({lookahead / 1000:g} s) is not a whole number of "
            f"periods ({period / 1000:g} s)",
            v.setting("lookahead").value.span,
            f"use a multiple of the period, e.g. lookahead {nearest / 1000:g} s",
        )
        return None
    if not complete or period is None or speed is None or turn is None or accel is None:
        return None
    if weights_ is None or sqp_ is None:
        return None
    read = {
        "horizon": horizon,
        "separation": separation,
        "model": model,
        "closest_approach": closest,
    }
    if v.broken(read):
        return None
    return LayerDef(
        name=b.name,
        period_ms=period,
        horizon=horizon,
        lookahead_ms=lookahead,
        speed=speed,
        accel=accel,
        turn=turn,
        weights=weights_,
        separation=None if separation is None else separation.on,
        separation_m=None if separation is None else separation.length,
        model=Discretization(model) if model is not None else Discretization.EXACT,
        sqp=sqp_,
        closest_approach=closest is True,
        extends=b.extends,
        span=b.head_span,
        spans=v.spans(),
    )


def weights(v: Values) -> Weights | None:
    read = {key: v.number(key, Bound.NON_NEGATIVE) for key in SCHEMAS["weights"]}
    if v.broken(read):
        return None
    return Weights(**{key: w for key, w in read.items() if w is not None})


def sqp(v: Values) -> SqpSettings | None:
    d = SqpSettings()
    mode = v.choice("mode")
    tolerance = v.number("tolerance", Bound.POSITIVE)
    iterations = v.count("max_iterations")
    qp = v.word("qp")
    read = {"mode": mode, "tolerance": tolerance, "max_iterations": iterations, "qp": qp}
    if v.broken(read):
        return None
    return SqpSettings(
        mode=SqpMode(mode) if mode is not None else d.mode,
        tolerance=tolerance if tolerance is not None else d.tolerance,
        max_iterations=iterations if iterations is not None else d.max_iterations,
        qp=qp if qp is not None else d.qp,
    )


# --- controllers ---


def controller(
    c: Collector,
    b: ast.Block,
    layers: Mapping[str, LayerDef],
    n_aircraft: int,
    parsed: ParseResult,
) -> Controller | None:
    assert b.name is not None
    owner = f"controller {b.name}"
    v = c.values(c.collect(b.body, "controller", owner), "controller", owner)
    bilevel_keys = [k for k in ("global", "local", "setpoints") if k in v]
    if "layer" in v:
        if bilevel_keys:
            c.error(
                "E117",
                f"{owner} mixes a single-level 'layer' with bi-level "
                + ", ".join(f"'{k}'" for k in bilevel_keys),
                b.head_span,
                "a controller is either { layer NAME } or { global NAME  local NAME  "
                "setpoints { … } }",
            )
            return None
        defn = _layer(c, v, "layer", layers, parsed)
        if defn is None:
            return None
        if not _has_horizon(c, defn, owner, "single-level", v.setting("layer").value.span):
            return None
        layer = resolve_layer(defn, Role.SINGLE, n_aircraft)
        return SingleLevel(b.name, layer, span=b.head_span, spans=v.spans())
    missing = [k for k in ("global", "local", "setpoints") if k not in v]
    if missing and all((owner, k) in c.misspelt for k in missing):
        return None  # `globl rough` already says "did you mean 'global'"
    if missing:
        c.error(
            "E117",
            f"{owner} has no " + " and no ".join(f"'{k}'" for k in missing),
            b.head_span,
            "a controller is either { layer NAME } or { global NAME  local NAME  "
            "setpoints { radius … } }",
        )
        return None
    g = _layer(c, v, "global", layers, parsed)
    loc = _layer(c, v, "local", layers, parsed)
    sp = setpoints(c, v, g)
    if g is None or loc is None or sp is None:
        return None
    if not _has_horizon(c, g, owner, "global", v.setting("global").value.span):
        return None
    auto = local_horizon_for(sp.count, sp.every_ms, loc.period_ms)
    return BiLevel(
        b.name,
        resolve_layer(g, Role.GLOBAL, n_aircraft),
        resolve_layer(loc, Role.LOCAL, n_aircraft, horizon=auto),
        sp,
        span=b.head_span,
        spans=v.spans(),
    )


def setpoints(c: Collector, controller: Values, g: LayerDef | None) -> Setpoints | None:
    """The ``setpoints`` block; ``every`` defaults to the global layer's period."""
    span = controller.setting("setpoints").key_span
    v = controller.nested("setpoints")
    if not c.require(v, span):
        return None
    count = v.count("count")
    every = v.millis("every")
    radius = v.quantity("radius", Bound.POSITIVE)
    target = v.choice("target")
    feedback = v.flag("feedback")
    if v.broken({"count": count, "every": every, "target": target, "feedback": feedback}):
        return None
    if radius is None:
        return None
    if every is None:
        if g is None:
            return None
        every = g.period_ms
    return Setpoints(
        count=count if count is not None else 2,
        every_ms=every,
        radius_m=radius,
        target=Target(target) if target is not None else Target.FINAL,
        feedback=feedback if feedback is not None else False,
        span=span,
        spans=v.spans(),
    )


def _layer(
    c: Collector, v: Values, key: str, layers: Mapping[str, LayerDef], parsed: ParseResult
) -> LayerDef | None:
    """The layer that ``key`` names; an undefined name is reported unless a block of that name
    was written but broken (its own diagnostics say why it is missing)."""
    name = v.ref(key)
    if name is None:
        return None
    found = layers.get(name)
    if found is None:
        declared = {b.name for b in parsed.blocks if b.kind == "layer" and b.name}
        if name not in declared and ("layer", name) not in parsed.broken:
            undefined_layer(c, name, v.setting(key).value.span, {n: None for n in declared})
    return found


def _has_horizon(c: Collector, defn: LayerDef, owner: str, role: str, span: Span) -> bool:
    if declared_horizon(defn) is not None:
        return True
    c.error(
        "E118",
        f"layer {defn.name} has no 'horizon' or 'lookahead', but {owner} uses it as its "
        f"{role} layer",
        span,
        f"add e.g. 'horizon 8' or 'lookahead 30 min' to layer {defn.name} (only a bi-level "
        "controller's local layer gets an automatic horizon)",
    )
    return False


__all__ = ["CompileResult", "Override", "compile_source"]
