"""The builder of controller blocks: single-level ``{ layer NAME }``, bi-level
``{ global NAME  local NAME  setpoints { … } }``, with each layer resolved for its role
(atcctl/model/resolve.py) so that the model holds the settings the controller really uses, or
reactive ``{ kind mvp|none … }``, without layers.
"""

from __future__ import annotations

from collections.abc import Mapping

from atcctl.diagnostics import Span
from atcctl.lang import ast
from atcctl.lang.blocks import positive_speed, undefined_layer
from atcctl.lang.parser import ParseResult
from atcctl.lang.settings import Collector
from atcctl.lang.values import Bound, Values
from atcctl.model.resolve import declared_horizon, local_horizon_for, resolve_layer
from atcctl.model.scenario import (
    BiLevel,
    Bounds,
    Controller,
    LayerDef,
    Range,
    Reactive,
    ReactiveKind,
    Resolution,
    Role,
    Setpoints,
    SingleLevel,
    Target,
)

_MPC_KEYS = ("layer", "global", "local", "setpoints")
_REACTIVE_KEYS = ("period", "lookahead", "margin", "resolve", "speed", "accel", "turn")
_MVP_ONLY = ("lookahead", "margin", "resolve")  # what `kind none`, which never resolves, lacks


def controller(
    c: Collector,
    b: ast.Block,
    layers: Mapping[str, LayerDef],
    n_aircraft: int,
    parsed: ParseResult,
) -> Controller | None:
    assert b.name is not None
    owner = f"controller {b.name}"
    v = c.values(c.collect(b.body, "controller", owner, b.name), "controller", owner)
    if "kind" in v:
        return reactive(c, b, v)
    stray = [k for k in _REACTIVE_KEYS if k in v]
    if stray:
        c.error(
            "E117",
            f"{owner} sets '{stray[0]}', which only a reactive controller has",
            v.setting(stray[0]).key_span,
            "add 'kind mvp' (or 'kind none'), or remove it: a controller with layers takes its "
            "period and bounds from them",
        )
        return None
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


def reactive(c: Collector, b: ast.Block, v: Values) -> Reactive | None:
    """``{ kind mvp|none … }``: no layers; its bounds are its own ``speed``, ``accel`` and
    ``turn`` (as a layer's), or, when it gives none, filled in when it is chosen (those of the
    layer that flies the aircraft in the file's default controller: atcctl/model/resolve.py)."""
    assert b.name is not None
    owner = f"controller {b.name}"
    kind = v.choice("kind")
    period = v.millis("period")
    lookahead = v.millis("lookahead")
    margin = v.number("margin", Bound.POSITIVE)
    resolve = v.choice("resolve")
    speed = v.range("speed")
    accel = v.range("accel") if "accel" in v else Range(0.0, 0.0)  # as a layer: constant speed
    turn = v.range("turn")
    read: dict[str, object] = {"kind": kind, "period": period, "lookahead": lookahead}
    read |= {"margin": margin, "resolve": resolve, "speed": speed, "accel": accel, "turn": turn}
    broken = v.broken(read)
    layered = [k for k in _MPC_KEYS if k in v]
    if layered:
        c.error(
            "E117",
            f"{owner} has a 'kind', so it is reactive, and cannot have '{layered[0]}'",
            v.setting(layered[0]).key_span,
            "a reactive controller flies without layers: remove it, or remove 'kind' for a "
            "controller with layers",
        )
        return None
    if kind == ReactiveKind.NONE:
        for key in (k for k in _MVP_ONLY if k in v):
            c.error(
                "E117",
                f"'{key}' has no meaning for {owner}: kind none never resolves a conflict",
                v.setting(key).key_span,
                "remove it, or write 'kind mvp'",
            )
            broken = True
    if not positive_speed(c, v, owner, speed):
        broken = True
    bounds = None
    given = [k for k in ("speed", "accel", "turn") if k in v]
    if given:
        for key in (k for k in ("speed", "turn") if k not in v):
            c.error(
                "E108",
                f"{owner} has '{given[0]}' but no '{key}': give its bounds as a layer does, or "
                "none",
                v.setting(given[0]).key_span,
                "add it, e.g. "
                + ("speed 200 m/s" if key == "speed" else "turn ±0.5 deg/s")
                + ", or leave out its bounds to take those of the file's default controller",
            )
            broken = True
        if speed is not None and turn is not None and accel is not None:
            bounds = Bounds(speed, accel, turn)
    if broken or kind is None:
        return None
    d = Reactive(b.name, ReactiveKind(kind))
    return Reactive(
        b.name,
        ReactiveKind(kind),
        period_ms=period if period is not None else d.period_ms,
        lookahead_ms=lookahead if lookahead is not None else d.lookahead_ms,
        margin=margin if margin is not None else d.margin,
        resolve=Resolution(resolve) if resolve is not None else d.resolve,
        bounds=bounds,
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
