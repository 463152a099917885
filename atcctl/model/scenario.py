"""The compiled scenario: frozen, typed, SI units throughout.

Times are exact integer milliseconds (``*_ms``); everything else is SI floats (m, rad, m/s, m/s²,
rad/s). Each object keeps the source spans of its settings so that lint rules can point at them.
What each setting means is in docs/language.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import TYPE_CHECKING

from atcctl.diagnostics import Span

if TYPE_CHECKING:
    from atcctl.model.generators import Generated

_NO_SPANS: Mapping[str, Span] = MappingProxyType({})


def _spans() -> Mapping[str, Span]:
    return _NO_SPANS


@dataclass(frozen=True)
class Vec2:
    x: float
    y: float

    def distance_to(self, other: Vec2) -> float:
        return math.hypot(self.x - other.x, self.y - other.y)


@dataclass(frozen=True)
class Range:
    low: float
    high: float

    @property
    def is_fixed(self) -> bool:
        return self.low == self.high

    def contains(self, value: float, rel_tol: float = 1e-9) -> bool:
        slack = rel_tol * max(1.0, abs(self.low), abs(self.high))
        return self.low - slack <= value <= self.high + slack

    def wider_than(self, other: Range) -> bool:
        return self.low < other.low or self.high > other.high


@dataclass(frozen=True)
class Settings:
    """The ``scenario`` block."""

    title: str = ""
    duration_ms: int | None = None  # None: until every aircraft has arrived, capped at 6 h
    step_ms: int = 1000
    separation_m: float = 5 * 1852.0
    arrival_m: float = 5000.0
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    DEFAULT_DURATION_CAP_MS = 6 * 3600 * 1000

    @property
    def step_s(self) -> float:
        return self.step_ms / 1000.0

    @property
    def duration_cap_ms(self) -> int:
        return self.duration_ms if self.duration_ms is not None else self.DEFAULT_DURATION_CAP_MS


@dataclass(frozen=True)
class Aircraft:
    name: str
    position: Vec2  # m
    heading_rad: float  # clockwise from north
    speed_mps: float
    destination: Vec2  # m
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)


@dataclass(frozen=True)
class ForbiddenArea:
    name: str
    center: Vec2  # m
    radius_m: float
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    def contains(self, point: Vec2) -> bool:
        return self.center.distance_to(point) < self.radius_m


@dataclass(frozen=True)
class Weights:
    """Cost weights of eqs. (6)/(18), applied to m, m/s² and deg/s as in the thesis's tables."""

    destination: float = 0.0  # W_f
    accel: float = 0.0  # W_α2
    turn: float = 0.0  # W_β2
    accel_change: float = 0.0  # W_α1
    turn_change: float = 0.0  # W_β1


class SqpMode(StrEnum):
    FULL = "full"
    RTI = "rti"


class Discretization(StrEnum):
    EXACT = "exact"
    EULER = "euler"


@dataclass(frozen=True)
class SqpSettings:
    mode: SqpMode = SqpMode.FULL
    tolerance: float = 1e-6
    max_iterations: int = 50
    qp: str | None = None  # a qpsolvers backend name; None: the project's default


class DelayMode(StrEnum):
    OFF = "off"
    MEASURED = "measured"
    FIXED = "fixed"


@dataclass(frozen=True)
class Delay:
    """When a layer's plan takes effect (`delay`): at the instant it was computed from (off, the
    thesis's assumption), after the solve's measured CPU time, or after a fixed ``fixed_ms``."""

    mode: DelayMode = DelayMode.OFF
    fixed_ms: int | None = None  # with mode FIXED: the latency, ms (≥ 1)

    @property
    def off(self) -> bool:
        return self.mode is DelayMode.OFF

    def __str__(self) -> str:
        if self.mode is DelayMode.FIXED:
            return f"{self.fixed_ms} ms"
        return str(self.mode)


NO_DELAY = Delay()


class Role(StrEnum):
    SINGLE = "single"
    GLOBAL = "global"
    LOCAL = "local"


@dataclass(frozen=True)
class LayerDef:
    """A ``layer`` block as written (after ``extends`` is applied); horizon and separation may
    still depend on how a controller uses the layer."""

    name: str
    period_ms: int
    horizon: int | None
    lookahead_ms: int | None
    speed: Range  # m/s
    accel: Range  # m/s²
    turn: Range  # rad/s
    weights: Weights = Weights()
    separation: bool | None = None  # None: the role's default
    # the minimum the layer's separation constraint keeps (`separation 29 km`); None: the
    # scenario's δ. A margin above δ is how the thesis holds δ between samples (eqs. 32–34).
    separation_m: float | None = None
    # `separation samples`: δ at the samples only (the thesis's semantics), no margin
    separation_samples: bool = False
    model: Discretization = Discretization.EXACT
    sqp: SqpSettings = SqpSettings()
    # separation also at each interval's closest point of approach on the predicted paths
    closest_approach: bool = False
    # the rules of the air's tie-break in each solve's start plan (control/sqp.give_way_start)
    right_of_way: bool = True
    delay: Delay = NO_DELAY
    extends: str | None = None
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    @property
    def period_s(self) -> float:
        return self.period_ms / 1000.0


@dataclass(frozen=True)
class Layer:
    """A layer as one controller uses it: horizon and separation resolved."""

    name: str
    role: Role
    period_ms: int
    horizon: int
    speed: Range
    accel: Range
    turn: Range
    weights: Weights
    separation: bool
    model: Discretization
    sqp: SqpSettings
    closest_approach: bool
    separation_m: float | None  # the layer's own minimum; None: the scenario's δ
    definition: LayerDef = field(compare=False, repr=False)
    delay: Delay = NO_DELAY  # when its plans take effect (docs/control.md, "Compute delay")
    right_of_way: bool = True  # the tie-break of symmetric conflicts (docs/control.md)
    separation_samples: bool = False  # `separation samples`: δ at the samples only

    def sample_minimum_m(self, delta_m: float) -> float:
        """The separation this layer keeps at its samples: its own minimum when it gives one;
        on a layer that flies the aircraft (single-level or local), eq. 34's margin widened by
        the arcs' bow, √((δ + b)² + (v_max·c)²), which keeps δ on the path between the samples
        too, unless it asks for the samples only or has closest-approach rows; else δ (a
        global layer's plans are not flown). A head-on pair closes at 2·v_max, so a straight
        chord between samples that far apart dips to δ at most; the paths are arcs, each
        within A·c²/8 of its chord (A = √(α_max² + (v_max·β_max)²), the largest acceleration),
        so b = A·c²/4 for the pair (43.6 m at 200 m/s, 0.5 deg/s and 10 s: without it, sl-ac
        dipped 443 mm below δ in phase III, 20 aircraft seed 0, both aircraft turning)."""
        if self.separation_m is not None:
            return self.separation_m
        if self.separation_samples or self.closest_approach or self.role is Role.GLOBAL:
            return delta_m
        return self.flown_margin_m(delta_m)

    def flown_margin_m(self, delta_m: float) -> float:
        """Eq. 34's margin with r_s = 0 widened by the arcs' bow, √((δ + A·c²/4)² +
        (v_max·c)²): what this layer's samples must keep for δ to hold on the flown path
        between them (sample_minimum_m; lint's W230 asks for it)."""
        return math.hypot(delta_m + self.arc_bow_m, self.speed.high * self.period_s)

    @property
    def arc_bow_m(self) -> float:
        """A·c²/4: how much nearer than their chords a pair's paths between two samples can
        come, each arc within A·c²/8 of its chord (A = √(α_max² + (v_max·β_max)²), the largest
        acceleration)."""
        c = self.period_s
        turning = self.speed.high * max(abs(self.turn.low), abs(self.turn.high))
        largest = math.hypot(max(abs(self.accel.low), abs(self.accel.high)), turning)
        return largest * c * c / 4.0

    @property
    def period_s(self) -> float:
        return self.period_ms / 1000.0

    @property
    def lookahead_ms(self) -> int:
        return self.period_ms * self.horizon

    @property
    def span(self) -> Span | None:
        return self.definition.span

    def span_of(self, key: str) -> Span | None:
        return self.definition.spans.get(key, self.definition.span)


class Target(StrEnum):
    FINAL = "final"
    NEXT = "next"


@dataclass(frozen=True)
class Setpoints:
    count: int
    every_ms: int
    radius_m: float
    target: Target = Target.FINAL
    feedback: bool = False
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)


@dataclass(frozen=True)
class SingleLevel:
    name: str
    layer: Layer
    derived_from: str | None = None  # the bi-level controller this one was derived from
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    @property
    def layers(self) -> tuple[Layer, ...]:
        return (self.layer,)


@dataclass(frozen=True)
class BiLevel:
    name: str
    global_layer: Layer
    local_layer: Layer
    setpoints: Setpoints
    derived_from: str | None = None
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    @property
    def layers(self) -> tuple[Layer, ...]:
        return (self.global_layer, self.local_layer)

    def global_minimum_m(self, delta_m: float) -> float:
        """The separation the global layer keeps at its samples. With `separation on` there and
        separation on the local level too, at most eq. 34's form for the local layer's minimum
        D_d, √(D_d² + (v_max·c_r)²) (each pair what its relative motion needs:
        :meth:`between_samples_m`), so that the global plan, flown as planned, keeps D_d between
        its samples too, and the local layer can always follow its setpoints (with δ alone,
        the global plan dipped to √(δ² − (v·c_r)²) between its samples, 7.05 km at 30 s, and
        the local layer, 2 km from its setpoints, could not turn out of the way: infeasible,
        elastic, and a loss of separation; docs/control.md, "Bi-level"). Otherwise the global
        layer's own (Layer.sample_minimum_m): its minimum, `separation samples`, closest
        approach rows, or a decentralised local layer (separation off, W231's case)."""
        g = self.global_layer
        between = self.between_samples_m(delta_m)
        if between is None:
            return g.sample_minimum_m(delta_m)
        return math.hypot(between, g.speed.high * g.period_s)

    def between_samples_m(self, delta_m: float) -> float | None:
        """What the global layer keeps between its samples with separation on at both levels:
        the local layer's minimum D_d. Each global solve keeps, per pair and sample, the
        minimum its start plan's relative motion needs for that, at most global_minimum_m
        (ocp.geometry.chord_minima: a pair closing slowly needs little more than D_d, where
        the fixed head-on margin widened the circle problems' closest approach to 1.13 δ).
        None otherwise: the global layer keeps its own minimum at every pair."""
        return self.local_layer.sample_minimum_m(delta_m) if self.separation_on_both else None

    @property
    def separation_on_both(self) -> bool:
        """`separation on` in the global layer (no minimum of its own, not `samples`, no
        closest-approach rows) and separation in the local layer: blc-sep's case, where the
        global layer's minimum, the feedback-off start and the local layer's separation before
        its setpoints follow docs/control.md, "Bi-level"."""
        g = self.global_layer
        plain = g.separation_m is None and not g.separation_samples and not g.closest_approach
        return g.separation and plain and self.local_layer.separation


class ReactiveKind(StrEnum):
    MVP = "mvp"  # BlueSky's Modified Voltage Potential: detect, resolve, resume
    NONE = "none"  # straight to the destination, no resolution


class Resolution(StrEnum):
    """What MVP may change of the velocity (BlueSky's RMETHH)."""

    BOTH = "both"
    HEADING = "heading"
    SPEED = "speed"


@dataclass(frozen=True)
class Bounds:
    """What a reactive controller may command, as a layer's bounds (eqs. 8-9)."""

    speed: Range  # m/s
    accel: Range  # m/s²
    turn: Range  # rad/s


@dataclass(frozen=True)
class Reactive:
    """A controller without layers (docs/control.md, "Reactive controllers"): ``mvp`` detects
    conflicts by closest point of approach and resolves them by BlueSky's MVP; ``none`` flies
    straight to the destination. Both command a heading and a speed every ``period_ms`` and
    track them within ``bounds``."""

    name: str
    kind: ReactiveKind
    period_ms: int = 1000  # BlueSky's asas_dt
    lookahead_ms: int = 300_000  # BlueSky's dtlookahead
    margin: float = 1.05  # the resolution zone over δ: BlueSky's resofach (asas_marh)
    resolve: Resolution = Resolution.BOTH
    # None: the bounds of the layer that flies the aircraft in the file's default controller,
    # filled in when the controller is chosen (atcctl/model/resolve.py)
    bounds: Bounds | None = None
    derived_from: str | None = None  # the controller whose layer gave the bounds, if built in
    span: Span | None = field(default=None, compare=False)
    spans: Mapping[str, Span] = field(default_factory=_spans, compare=False, repr=False)

    @property
    def layers(self) -> tuple[Layer, ...]:
        return ()

    @property
    def period_s(self) -> float:
        return self.period_ms / 1000.0


Controller = SingleLevel | BiLevel | Reactive


@dataclass(frozen=True)
class Scenario:
    path: str
    source: str
    settings: Settings
    aircraft: tuple[Aircraft, ...]
    forbidden: tuple[ForbiddenArea, ...]
    layers: tuple[LayerDef, ...]
    controllers: tuple[Controller, ...]
    # the generator blocks (encounter, circle, traffic) and what each made; their aircraft and
    # areas are in ``aircraft`` and ``forbidden`` too, in the order of the file's blocks
    generators: tuple[Generated, ...] = ()

    @property
    def title(self) -> str:
        return self.settings.title

    def layer(self, name: str) -> LayerDef | None:
        return next((layer for layer in self.layers if layer.name == name), None)

    def controller(self, name: str) -> Controller | None:
        return next((c for c in self.controllers if c.name == name), None)

    def bilevel_controllers(self) -> tuple[BiLevel, ...]:
        return tuple(c for c in self.controllers if isinstance(c, BiLevel))

    def default_controller(self) -> Controller | None:
        """``blc`` if defined, else the only controller."""
        found = self.controller("blc")
        if found is not None:
            return found
        return self.controllers[0] if len(self.controllers) == 1 else None
