"""The builders of the scenario, aircraft, forbidden and layer blocks (controllers are in
atcctl/lang/controllers.py): each reads its block's typed values and checks what the schema
cannot say alone (a layer's horizon given twice, a lookahead that is not a whole number of
periods). A builder returns None when its block is broken; the reasons are diagnostics by then.
"""

from __future__ import annotations

from collections.abc import Mapping

from atcctl.diagnostics import Span, did_you_mean
from atcctl.lang import ast
from atcctl.lang.schema import BLOCK_EXAMPLES, SCHEMAS
from atcctl.lang.settings import Collector, merge
from atcctl.lang.values import Bound, Raw, Values, shown
from atcctl.model.scenario import (
    NO_DELAY,
    Aircraft,
    Delay,
    DelayMode,
    Discretization,
    ForbiddenArea,
    LayerDef,
    Range,
    Settings,
    SqpMode,
    SqpSettings,
    Weights,
)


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
    v = c.values(c.collect(b.body, "aircraft", owner, b.name), "aircraft", owner)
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
    v = c.values(c.collect(b.body, "forbidden", owner, b.name), "forbidden", owner)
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
            own = c.collect(by_name[n].body, "layer", f"layer {n}", n)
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
    # Every value is read before any is judged, so that each broken one is reported.
    period = v.millis("period")
    horizon = v.count("horizon")
    lookahead = v.millis("lookahead")
    speed = v.range("speed")
    accel = v.range("accel") if "accel" in v else Range(0.0, 0.0)  # none given: constant speed
    turn = v.range("turn")
    separation = v.switch("separation")
    model = v.choice("model")
    closest = v.flag("closest_approach")
    right_of_way = v.flag("right_of_way")
    delay = v.word_or_millis("delay")
    weights = _weights(v.nested("weights"))
    sqp = _sqp(v.nested("sqp"))
    if not positive_speed(c, v, owner, speed):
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
    if weights is None or sqp is None:
        return None
    read = {
        "horizon": horizon,
        "separation": separation,
        "model": model,
        "closest_approach": closest,
        "right_of_way": right_of_way,
        "delay": delay,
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
        weights=weights,
        separation=None if separation is None else separation.on,
        separation_m=None if separation is None else separation.length,
        separation_samples=separation is not None and separation.samples,
        model=Discretization(model) if model is not None else Discretization.EXACT,
        sqp=sqp,
        closest_approach=closest is True,
        right_of_way=right_of_way is not False,
        delay=_delay(delay),
        extends=b.extends,
        span=b.head_span,
        spans=v.spans(),
    )


def positive_speed(c: Collector, v: Values, owner: str, speed: Range | None) -> bool:
    """Whether the speed range read (if any) is positive; E112 at the setting if not."""
    if speed is None or speed.low > 0:
        return True
    s = v.setting("speed")
    c.error(
        "E112",
        f"'speed' in {owner} must be positive, found {shown(s)}",
        s.value.span,
        "the aircraft model needs a positive airspeed",
    )
    return False


def _delay(value: str | int | None) -> Delay:
    if isinstance(value, int):
        return Delay(DelayMode.FIXED, value)
    return Delay(DelayMode(value)) if value is not None else NO_DELAY


def _weights(v: Values) -> Weights | None:
    read = {key: v.number(key, Bound.NON_NEGATIVE) for key in SCHEMAS["weights"]}
    if v.broken(read):
        return None
    return Weights(**{key: w for key, w in read.items() if w is not None})


def _sqp(v: Values) -> SqpSettings | None:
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
