"""How a controller uses a layer: role defaults (horizon, separation) and derived controllers.

docs/language.md ("Role defaults", "Derived controllers"): a local layer without a horizon gets
the smallest N_p that reaches the last setpoint (eq. 13); separation defaults to on for a global
or single-level layer with more than one aircraft and off for a local one. `compare` may derive
sl-rc, sl-dc and sl-ac from the file's only bi-level controller (eq. 27 for sl-ac).
"""

from __future__ import annotations

from dataclasses import replace

from atcctl.diagnostics import did_you_mean
from atcctl.model.scenario import Controller, Layer, LayerDef, Role, Scenario, SingleLevel

DERIVABLE = ("blc", "sl-ac", "sl-rc", "sl-dc")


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
    )


def derive_controller(scenario: Scenario, name: str) -> Controller | None:
    """The controller ``name``: the file's own, or one derived from its only bi-level controller.

    Returns None when the file does not define ``name`` and it cannot be derived.
    """
    own = scenario.controller(name)
    if own is not None:
        return own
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


def no_such_controller(scenario: Scenario, name: str) -> str:
    """Why ``name`` is not a controller of ``scenario``, with the names it has."""
    known = [c.name for c in scenario.controllers]
    lone = len(scenario.bilevel_controllers()) == 1
    guess = did_you_mean(name, known + (list(DERIVABLE) if lone else []))
    return (
        f"the file has no controller '{name}'"
        + (f"; did you mean '{guess}'?" if guess else "")
        + f" (defined: {', '.join(known)}"
        + (f"; derivable: {', '.join(DERIVABLE)}" if lone else "")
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
        return found
    spec = derive_controller(scenario, name)
    if spec is None:
        raise NoSuchController(no_such_controller(scenario, name))
    return spec
