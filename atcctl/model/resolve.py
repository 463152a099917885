"""How a controller uses a layer: role defaults (horizon, separation) and derived controllers.

docs/language.md ("Role defaults", "Derived controllers"): a local layer without a horizon gets
the smallest N_p that reaches the last setpoint (eq. 13); separation defaults to on for a global
or single-level layer with more than one aircraft and off for a local one. `compare` may derive
sl-rc, sl-dc and sl-ac from the file's only bi-level controller (eq. 27 for sl-ac), and the
built-in reactive controllers mvp and none take the bounds of the file's default controller
("Built-in controllers").
"""

from __future__ import annotations

from dataclasses import replace

from atcctl.diagnostics import did_you_mean
from atcctl.model.scenario import (
    BiLevel,
    Bounds,
    Controller,
    Layer,
    LayerDef,
    Reactive,
    ReactiveKind,
    Role,
    Scenario,
    SingleLevel,
)

DERIVABLE = ("blc", "sl-ac", "sl-rc", "sl-dc")
BUILT_IN = tuple(str(k) for k in ReactiveKind)  # mvp, none


def local_horizon_for(setpoints_count: int, every_ms: int, local_period_ms: int) -> int:
    """Eq. 13: N_d ≥ N_set · c_s / c_d, the smallest integer that reaches the last setpoint."""
    return -(-setpoints_count * every_ms // local_period_ms)


def declared_horizon(defn: LayerDef) -> int | None:
    if defn.horizon is not None:
        return defn.horizon
    if defn.lookahead_ms is not None and defn.lookahead_ms % defn.period_ms == 0:
        return defn.lookahead_ms // defn.period_ms
    return None


def resolve_layer(
    defn: LayerDef, role: Role, aircraft_count: int, horizon: int | None = None
) -> Layer:
    """The layer as used in ``role``; ``horizon`` fills in a horizon the definition leaves open."""
    n = declared_horizon(defn)
    if n is None:
        n = horizon
    if n is None:
        raise ValueError(f"layer {defn.name!r} has no horizon for role {role}")
    separation = defn.separation
    if separation is None:
        separation = role is not Role.LOCAL and aircraft_count > 1
    return Layer(
        name=defn.name,
        role=role,
        period_ms=defn.period_ms,
        horizon=n,
        speed=defn.speed,
        accel=defn.accel,
        turn=defn.turn,
        weights=defn.weights,
        separation=separation,
        model=defn.model,
        sqp=defn.sqp,
        closest_approach=defn.closest_approach,
        separation_m=defn.separation_m,
        definition=defn,
        delay=defn.delay,
        right_of_way=defn.right_of_way,
        separation_samples=defn.separation_samples,
    )


def flying_layer(spec: Controller) -> Layer | None:
    """The layer whose plans the aircraft fly: a single-level controller's layer, a bi-level
    one's local layer; None for a reactive controller, which has no layers."""
    if isinstance(spec, SingleLevel):
        return spec.layer
    if isinstance(spec, BiLevel):
        return spec.local_layer
    return None


def reference_layer(scenario: Scenario) -> tuple[Controller, Layer] | None:
    """Where a reactive controller that gives no bounds takes them from: the layer that flies
    the aircraft in the file's model-predictive controller ``blc``, else in its only bi-level
    controller, else in its only controller with layers; None when there is no such one."""
    mpc = [c for c in scenario.controllers if not isinstance(c, Reactive)]
    bilevels = [c for c in mpc if isinstance(c, BiLevel)]
    chosen = next((c for c in mpc if c.name == "blc"), None)
    if chosen is None and len(bilevels) == 1:
        chosen = bilevels[0]
    if chosen is None and len(mpc) == 1:
        chosen = mpc[0]
    layer = None if chosen is None else flying_layer(chosen)
    return None if chosen is None or layer is None else (chosen, layer)


def with_bounds(scenario: Scenario, spec: Reactive) -> Reactive | None:
    """``spec`` with its bounds: its own, or its reference layer's (None: it has none)."""
    if spec.bounds is not None:
        return spec
    found = reference_layer(scenario)
    if found is None:
        return None
    _, layer = found
    return replace(spec, bounds=Bounds(layer.speed, layer.accel, layer.turn))


def built_in(scenario: Scenario, name: str) -> Reactive | None:
    """The built-in reactive controller ``name`` (mvp, none) with BlueSky's settings, within
    the bounds of the file's reference layer; None when it has none."""
    found = reference_layer(scenario)
    if name not in BUILT_IN or found is None:
        return None
    source, layer = found
    return Reactive(
        name,
        ReactiveKind(name),
        bounds=Bounds(layer.speed, layer.accel, layer.turn),
        derived_from=source.name,
        span=source.span,
    )


def derive_controller(scenario: Scenario, name: str) -> Controller | None:
    """The controller ``name``: the file's own, one derived from its only bi-level controller,
    or a built-in reactive one (a reactive controller with its bounds filled in).

    Returns None when the file does not define ``name`` and it cannot be derived, or when a
    reactive controller finds no bounds.
    """
    own = scenario.controller(name)
    if isinstance(own, Reactive):
        return with_bounds(scenario, own)
    if own is not None:
        return own
    if name in BUILT_IN:
        return built_in(scenario, name)
    bilevels = scenario.bilevel_controllers()
    if name not in DERIVABLE or len(bilevels) != 1:
        return None
    blc = bilevels[0]
    n_aircraft = len(scenario.aircraft)
    g = blc.global_layer.definition
    if name == "blc":
        return replace(blc, name="blc", derived_from=blc.name)
    if name == "sl-rc":
        # without the global layer's own separation minimum: a margin there is for the local
        # plans' setpoint circles (eq. 34), which a single-level controller does not have
        layer = replace(blc.global_layer, role=Role.SINGLE, separation_m=None)
    elif name == "sl-dc":
        # the local layer as the bi-level controller uses it (its horizon and its separation
        # setting, off by default), only without setpoints
        layer = replace(blc.local_layer, role=Role.SINGLE)
    else:  # sl-ac: the global layer at the local period with the global look-ahead (eq. 27)
        c_d = blc.local_layer.period_ms
        n_a = blc.global_layer.horizon * blc.global_layer.period_ms // c_d
        accurate = replace(
            g,
            name=f"{g.name}@{c_d / 1000:g}s",
            period_ms=c_d,
            horizon=n_a,
            lookahead_ms=None,
            separation_m=None,  # as for sl-rc; the eq. 29 reference is the thesis's SL-AC
        )
        layer = resolve_layer(accurate, Role.SINGLE, n_aircraft)
    return SingleLevel(name=name, layer=layer, derived_from=blc.name, span=blc.span)


class NoSuchController(ValueError):
    """A controller name the scenario neither defines nor can derive; the message says which
    it has."""


NO_BOUNDS = (
    "takes the speed, acceleration and turn-rate bounds of the layer that flies the aircraft in "
    "the file's controller blc (else its only bi-level controller, else its only controller "
    "with layers), and the file has no such controller"
)


def no_such_controller(scenario: Scenario, name: str) -> str:
    """Why ``name`` is not a controller of ``scenario``, with the names it has."""
    own = scenario.controller(name)
    if isinstance(own, Reactive) or (own is None and name in BUILT_IN):
        kind = own.kind if isinstance(own, Reactive) else name
        where = "controller" if own is not None else "built-in controller"
        return (
            f"the {where} '{name}' {NO_BOUNDS}: give it its own, e.g. "
            f"`controller {name} {{ kind {kind}  speed 200 m/s  turn ±0.5 deg/s }}`"
        )
    known = [c.name for c in scenario.controllers]
    lone = len(scenario.bilevel_controllers()) == 1
    built = reference_layer(scenario) is not None
    guess = did_you_mean(
        name, known + (list(DERIVABLE) if lone else []) + (list(BUILT_IN) if built else [])
    )
    return (
        f"the file has no controller '{name}'"
        + (f"; did you mean '{guess}'?" if guess else "")
        + f" (defined: {', '.join(known)}"
        + (f"; derivable: {', '.join(DERIVABLE)}" if lone else "")
        + (f"; built in: {', '.join(BUILT_IN)}" if built else "")
        + ")"
    )


def choose_controller(scenario: Scenario, name: str | None) -> Controller:
    """The controller ``name`` (defined or derived), or with no name the scenario's default
    (``blc``, else its only one); raises :class:`NoSuchController` saying what to choose."""
    if name is None:
        found = scenario.default_controller()
        if found is None:
            raise NoSuchController(
                "the file defines several controllers and none is called 'blc'; choose one "
                "with --controller: " + ", ".join(c.name for c in scenario.controllers)
            )
        if not isinstance(found, Reactive):
            return found
        name = found.name
    spec = derive_controller(scenario, name)
    if spec is None:
        raise NoSuchController(no_such_controller(scenario, name))
    return spec
