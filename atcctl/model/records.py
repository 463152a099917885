"""What a run logs, as typed records: the layers that ran, each solve's statistics, the events,
the plans and the setpoint updates. One ``to_json`` / ``from_json`` pair each, so the run, the log
and the report pass these objects and the JSON shape is written down once (docs/LOG.md lists the
fields). ``from_json`` reads what ``to_json`` wrote and says which field of a document from
elsewhere is wrong (:class:`RecordError`). What a run reports is in atcctl/model/results.py.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from atcctl.model import fields as F
from atcctl.model.fields import RecordError, finite_lists
from atcctl.model.overrides import Override

__all__ = [
    "Event",
    "EventKind",
    "LayerInfo",
    "Plan",
    "PlantSample",
    "RecordError",
    "RunHeader",
    "SetpointUpdate",
    "SolveStats",
    "finite_lists",
]

Json = dict[str, Any]
FloatArray = NDArray[np.float64]


class EventKind(StrEnum):
    """The kinds of ``/atcctl/event`` messages."""

    ARRIVAL = "arrival"
    SOLVER_FAILURE = "solver_failure"
    INTERRUPTED = "interrupted"
    INTRUSION = "intrusion"
    LOSS_OF_SEPARATION = "loss_of_separation"
    ELASTIC = "elastic"  # a solve needed elastic mode (some constraint could not be met)
    LATE_PLAN = "late_plan"  # a delayed plan arrived after its layer's next solve: discarded
    CONFLICT = "conflict"  # MVP detected a pair in conflict that was not the step before
    RESUME = "resume"  # MVP ended an aircraft's resolution: it turns back to its destination
    LOG_WRITE_FAILED = "log_write_failed"  # never in a log: the run's own note of why it ended


@dataclass(frozen=True)
class Event:
    """Something that happened at ``t_ms`` (an ``/atcctl/event`` message): its kind (one of
    :class:`EventKind` in logs of this atcctl) and its kind-specific fields."""

    t_ms: int
    kind: str
    data: Mapping[str, Any]

    def to_json(self) -> Json:
        return {"t_ms": self.t_ms, "kind": self.kind, "data": dict(self.data)}

    @classmethod
    def from_json(cls, doc: Any) -> Event:
        what = "an /atcctl/event message"
        data = F.field(doc, "data", what)
        if not isinstance(data, Mapping):
            raise RecordError(f"{what}: field 'data' should be an object, found {data!r}")
        return cls(F.integer(doc, "t_ms", what), F.text(doc, "kind", what), data)


@dataclass(frozen=True)
class LayerInfo:
    """One layer of the controller that ran: a solve names its layer by (name, role)."""

    layer: str
    role: str  # a Role's value; a log from a newer atcctl may hold others
    period_ms: int
    horizon: int

    @property
    def key(self) -> tuple[str, str]:
        return (self.layer, self.role)

    @property
    def period_s(self) -> float:
        return self.period_ms / 1000.0

    def to_json(self) -> Json:
        return {
            "layer": self.layer,
            "role": self.role,
            "period_ms": self.period_ms,
            "horizon": self.horizon,
        }

    @classmethod
    def from_json(cls, doc: Any) -> LayerInfo:
        what = "a layer of /atcctl/run"
        return cls(
            F.text(doc, "layer", what),
            F.text(doc, "role", what),
            F.integer(doc, "period_ms", what),
            F.integer(doc, "horizon", what),
        )


@dataclass(frozen=True)
class SolveStats:
    """One solve of one layer for a group of aircraft (an ``/atcctl/solve`` message). The
    ``*_time_s`` are wall-clock seconds, the ``*_cpu_s`` CPU seconds of the solving thread (NaN
    in a log written before they were measured); objective, violation and kkt may be NaN."""

    t_ms: int
    layer: str
    role: str
    aircraft: tuple[str, ...]
    status: str
    iterations: int
    objective: float
    violation: float
    kkt: float
    build_time_s: float
    solve_time_s: float
    total_time_s: float
    elastic: bool
    backend: str | None  # None: not logged
    failed: bool  # the SQP gave no usable plan: the shifted previous plan was applied
    # Last and with a default, so that records built without them (older code, tests) still are.
    build_cpu_s: float = float("nan")
    solve_cpu_s: float = float("nan")
    total_cpu_s: float = float("nan")

    FLOATS: ClassVar[tuple[str, ...]] = (
        "objective",
        "violation",
        "kkt",
        "build_time_s",
        "solve_time_s",
        "total_time_s",
        "build_cpu_s",
        "solve_cpu_s",
        "total_cpu_s",
    )

    @property
    def key(self) -> tuple[str, str]:
        return (self.layer, self.role)

    def statistics(self) -> Json:
        """The solver's figures without the solve's identity (time, layer, role, aircraft)."""
        return {
            "status": self.status,
            "iterations": self.iterations,
            "objective": self.objective,
            "violation": self.violation,
            "kkt": self.kkt,
            "build_time_s": self.build_time_s,
            "solve_time_s": self.solve_time_s,
            "total_time_s": self.total_time_s,
            "build_cpu_s": self.build_cpu_s,
            "solve_cpu_s": self.solve_cpu_s,
            "total_cpu_s": self.total_cpu_s,
            "elastic": self.elastic,
            "backend": self.backend,
            "failed": self.failed,
        }

    def to_json(self) -> Json:
        return {
            "t_ms": self.t_ms,
            "layer": self.layer,
            "role": self.role,
            "aircraft": list(self.aircraft),
            **self.statistics(),
        }

    @classmethod
    def from_json(cls, doc: Any) -> SolveStats:
        """As the format's schema allows: the solve's identity (t_ms, layer, role, aircraft) is
        required, a missing statistic reads as unknown (NaN, 0, false), ``elastic`` may be a
        count, ``backend`` null, and further keys are ignored."""
        what = "an /atcctl/solve message"
        t_ms = F.integer(doc, "t_ms", what)
        given = {**_SOLVE_DEFAULTS, **{k: v for k, v in doc.items() if k in _SOLVE_DEFAULTS}}
        elastic = given["elastic"]
        if not isinstance(elastic, bool | int):
            raise RecordError(f"{what}: field 'elastic' should be true, false or a count")
        backend = given["backend"]
        if backend is not None and not isinstance(backend, str):
            raise RecordError(f"{what}: field 'backend' should be a name or null")
        floats = {key: F.number(given, key, what, nullable=True) for key in cls.FLOATS}
        return cls(
            t_ms=t_ms,
            layer=F.text(doc, "layer", what),
            role=F.text(doc, "role", what),
            aircraft=F.names(doc, "aircraft", what),
            status=F.text(given, "status", what),
            iterations=F.integer(given, "iterations", what),
            elastic=bool(elastic),
            backend=backend,
            failed=F.flag(given, "failed", what),
            **floats,
        )


# What a solve message that leaves a statistic out is read as.
_SOLVE_DEFAULTS: dict[str, Any] = {
    "status": "unknown",
    "iterations": 0,
    "elastic": False,
    "backend": None,
    "failed": False,
    **dict.fromkeys(SolveStats.FLOATS),
}


@dataclass(frozen=True)
class RunHeader:
    """What ran (the ``/atcctl/run`` message, written first): the format's version, the
    controller, its layers, the scenario's source, the overrides it ran with and the compiled
    model as JSON (atcctl.io.jsonenc.scenario_to_json)."""

    version: int
    atcctl: str
    controller: str
    derived_from: str | None
    layers: tuple[LayerInfo, ...]
    path: str
    source: str
    overrides: tuple[Override, ...]
    model: Mapping[str, Any]

    FORMAT: ClassVar[str] = "atcctl-log"

    def to_json(self) -> Json:
        return {
            "format": self.FORMAT,
            "version": self.version,
            "atcctl": self.atcctl,
            "controller": self.controller,
            "derived_from": self.derived_from,
            "layers": [layer.to_json() for layer in self.layers],
            "path": self.path,
            "source": self.source,
            "overrides": [o.to_json() for o in self.overrides],
            "model": dict(self.model),
        }

    @classmethod
    def from_json(cls, doc: Any) -> RunHeader:
        what = "the /atcctl/run message"
        if F.field(doc, "format", what) != cls.FORMAT:
            raise RecordError(f"{what}: field 'format' should be {cls.FORMAT!r}")
        derived = F.field(doc, "derived_from", what)
        if derived is not None and not isinstance(derived, str):
            raise RecordError(f"{what}: field 'derived_from' should be a name or null")
        model = _checked_model(F.field(doc, "model", what))
        return cls(
            version=F.integer(doc, "version", what),
            atcctl=F.text(doc, "atcctl", what),
            controller=F.text(doc, "controller", what),
            derived_from=derived,
            layers=tuple(LayerInfo.from_json(x) for x in F.items(doc, "layers", what)),
            path=F.text(doc, "path", what),
            source=F.text(doc, "source", what),
            overrides=tuple(Override.from_json(x) for x in F.items(doc, "overrides", what)),
            model=model,
        )

    @property
    def aircraft(self) -> list[str]:
        """The names of the model's aircraft, in order."""
        return [str(a["name"]) for a in self.model.get("aircraft", [])]


def _checked_model(model: Any) -> Mapping[str, Any]:
    """The logged model, with what the readers of a log take from it (the aircraft's names,
    starts and destinations, the areas, the separation minimum) of the right types."""
    what = "the /atcctl/run message's model"
    if not isinstance(model, Mapping):
        raise RecordError(f"{what}: expected an object, found {type(model).__name__}")

    def point(doc: Any, key: str, whose: str) -> None:
        F.number(F.field(doc, key, whose), "x", f"{whose}'s {key}")
        F.number(F.field(doc, key, whose), "y", f"{whose}'s {key}")

    for a in F.items(model, "aircraft", what):
        whose = f"{what}: aircraft {F.text(a, 'name', what + ': an aircraft')}"
        point(a, "position", whose)
        point(a, "destination", whose)
    for area in F.items(model, "forbidden", what):
        whose = f"{what}: forbidden area {F.text(area, 'name', what + ': a forbidden area')}"
        point(area, "center", whose)
        F.number(area, "radius_m", whose)
    settings = F.field(model, "settings", what)
    F.number(settings, "separation_m", f"{what}'s settings")
    title = F.field(settings, "title", f"{what}'s settings")
    if title is not None and not isinstance(title, str):
        raise RecordError(f"{what}'s settings: field 'title' should be a string or null")
    return model


@dataclass(frozen=True, eq=False)
class PlantSample:
    """The plant at one step (an ``/atcctl/plant`` message): the aircraft present, their states
    (n, 4) and the inputs (n, 2) held from ``t_ms`` on; NaN where not finite."""

    t_ms: int
    names: tuple[str, ...]
    states: FloatArray
    inputs: FloatArray

    def to_json(self) -> Json:
        return {
            "t_ms": self.t_ms,
            "names": list(self.names),
            "states": finite_lists(self.states),
            "inputs": finite_lists(self.inputs),
        }

    @classmethod
    def from_json(cls, doc: Any) -> PlantSample:
        what = "an /atcctl/plant message"
        names = F.names(doc, "names", what)
        return cls(
            F.integer(doc, "t_ms", what),
            names,
            F.array(doc, "states", what, (len(names), 4)),
            F.array(doc, "inputs", what, (len(names), 2)),
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """One layer's plan for a group of aircraft (an ``/atcctl/plan`` message), computed from the
    state at ``t_ms``: the predicted states (n, N+1, 4) at t + k·period_ms, k = 0…N, and inputs
    (n, N, 2); NaN where not finite. It took effect ``delay_ms`` after t_ms (0: at once, the
    layer's `delay off`; None: never, it was discarded). A reactive controller's plan also has
    the heading (rad) and speed (m/s) its inputs track, ``commands`` (n, 2). Equal when their
    JSON is (NaN equal to NaN)."""

    t_ms: int
    layer: str
    role: str
    period_ms: int
    names: tuple[str, ...]
    states: FloatArray
    inputs: FloatArray
    delay_ms: int | None = 0
    commands: FloatArray | None = None

    @property
    def effective_ms(self) -> int | None:
        """When the plan took effect; None: never."""
        return None if self.delay_ms is None else self.t_ms + self.delay_ms

    def to_json(self) -> Json:
        return {
            "t_ms": self.t_ms,
            "effective_ms": self.effective_ms,
            "layer": self.layer,
            "role": self.role,
            "period_ms": self.period_ms,
            "names": list(self.names),
            "states": finite_lists(self.states),
            "inputs": finite_lists(self.inputs),
        } | ({} if self.commands is None else {"commands": finite_lists(self.commands)})

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Plan) and self.to_json() == other.to_json()

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_json(cls, doc: Any) -> Plan:
        what = "an /atcctl/plan message"
        names = F.names(doc, "names", what)
        states = F.array(doc, "states", what, (len(names), None, 4))
        steps = max(states.shape[1] - 1, 0)
        t_ms = F.integer(doc, "t_ms", what)
        return cls(
            t_ms,
            F.text(doc, "layer", what),
            F.text(doc, "role", what),
            F.integer(doc, "period_ms", what),
            names,
            states,
            F.array(doc, "inputs", what, (len(names), steps, 2)),
            _delay(doc, t_ms, what),
            F.array(doc, "commands", what, (len(names), 2))
            if isinstance(doc, Mapping) and "commands" in doc
            else None,
        )


def _delay(doc: Any, t_ms: int, what: str) -> int | None:
    """A plan's delay from its ``effective_ms``: missing (a log from before delays) means it
    took effect at once, null that it never did."""
    if isinstance(doc, Mapping) and "effective_ms" not in doc:
        return 0
    effective = F.optional_integer(doc, "effective_ms", what)
    if effective is not None and effective < t_ms:
        raise RecordError(f"{what}: field 'effective_ms' ({effective}) is before 't_ms' ({t_ms})")
    return None if effective is None else effective - t_ms


@dataclass(frozen=True, eq=False)
class SetpointUpdate:
    """The setpoints a bi-level controller hands its local layer (an ``/atcctl/setpoints``
    message): circles of ``radius_m`` around positions (n, K, 2) m, at times (K,) ms. Equal when
    their JSON is."""

    t_ms: int
    names: tuple[str, ...]
    times_ms: tuple[int, ...]
    positions: FloatArray
    radius_m: float

    def to_json(self) -> Json:
        return {
            "t_ms": self.t_ms,
            "names": list(self.names),
            "times_ms": list(self.times_ms),
            "positions": finite_lists(self.positions),
            "radius_m": self.radius_m if math.isfinite(self.radius_m) else None,
        }

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SetpointUpdate) and self.to_json() == other.to_json()

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_json(cls, doc: Any) -> SetpointUpdate:
        what = "an /atcctl/setpoints message"
        names = F.names(doc, "names", what)
        times = F.items(doc, "times_ms", what)
        if not all(isinstance(t, int) and not isinstance(t, bool) for t in times):
            raise RecordError(f"{what}: field 'times_ms' should be integer ms")
        return cls(
            F.integer(doc, "t_ms", what),
            names,
            tuple(times),
            F.array(doc, "positions", what, (len(names), len(times), 2)),
            F.number(doc, "radius_m", what, nullable=True),
        )
