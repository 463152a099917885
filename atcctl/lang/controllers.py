"""The builder of controller blocks: single-level ``{ layer NAME }`` or bi-level
``{ global NAME  local NAME  setpoints { … } }``, with each layer resolved for its role
(atcctl/model/resolve.py) so that the model holds the settings the controller really uses.
"""

from __future__ import annotations

from collections.abc import Mapping

from atcctl.diagnostics import Span
from atcctl.lang import ast
from atcctl.lang.blocks import undefined_layer
from atcctl.lang.parser import ParseResult
from atcctl.lang.settings import Collector
from atcctl.lang.values import Bound, Values
from atcctl.model.resolve import declared_horizon, local_horizon_for, resolve_layer
from atcctl.model.scenario import (
    BiLevel,
    Controller,
    LayerDef,
    Role,
    Setpoints,
    SingleLevel,
    Target,
)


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
