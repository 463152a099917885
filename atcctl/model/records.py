"""What a run produces, as typed records: the layers that ran, each solve's statistics, the
metrics and the result document of ``--json``. One ``to_json`` / ``from_json`` pair each, so the
run, the log, ``report``, ``compare`` and ``sweep`` pass these objects and the JSON shape is
written down once (docs/LOG.md lists the fields; the README shows the ``--json`` document).

``from_json`` reads what ``to_json`` wrote, and says which field is wrong (:class:`RecordError`)
for a document that is not one: a log from elsewhere must not crash ``report``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from atcctl.model.overrides import RecordError

__all__ = [
    "AircraftMetrics",
    "Compute",
    "Event",
    "EventKind",
    "Intrusion",
    "LayerCompute",
    "LayerInfo",
    "Plan",
    "RecordError",
    "ResultDocument",
    "RunMetrics",
    "SeparationLoss",
    "SetpointUpdate",
    "SolveStats",
    "add_reductions",
    "reduction",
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
        data = _field(doc, "data", what)
        if not isinstance(data, Mapping):
            raise RecordError(f"{what}: field 'data' should be an object, found {data!r}")
        return cls(_integer(doc, "t_ms", what), _text(doc, "kind", what), data)


def _field(doc: Any, key: str, what: str) -> Any:
    if not isinstance(doc, Mapping):
        raise RecordError(f"{what}: expected an object, found {type(doc).__name__}")
    if key not in doc:
        raise RecordError(f"{what}: no field '{key}'")
    return doc[key]


def _number(doc: Any, key: str, what: str, *, nullable: bool = False) -> float:
    """A float field; ``nullable``: a null (a non-finite number in the log) reads as NaN."""
    value = _field(doc, key, what)
    if value is None and nullable:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RecordError(f"{what}: field '{key}' should be a number, found {value!r}")
    return float(value)


def _optional_number(doc: Any, key: str, what: str) -> float | None:
    return None if _field(doc, key, what) is None else _number(doc, key, what)


def _integer(doc: Any, key: str, what: str) -> int:
    value = _field(doc, key, what)
    if isinstance(value, bool) or not isinstance(value, int):
        raise RecordError(f"{what}: field '{key}' should be an integer, found {value!r}")
    return value


def _text(doc: Any, key: str, what: str) -> str:
    value = _field(doc, key, what)
    if not isinstance(value, str):
        raise RecordError(f"{what}: field '{key}' should be a string, found {value!r}")
    return value


def _flag(doc: Any, key: str, what: str) -> bool:
    value = _field(doc, key, what)
    if not isinstance(value, bool):
        raise RecordError(f"{what}: field '{key}' should be true or false, found {value!r}")
    return value


def _names(doc: Any, key: str, what: str) -> tuple[str, ...]:
    value = _field(doc, key, what)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise RecordError(f"{what}: field '{key}' should be a list of names, found {value!r}")
    return tuple(value)


def _items(doc: Any, key: str, what: str) -> list[Any]:
    value = _field(doc, key, what)
    if not isinstance(value, list):
        raise RecordError(f"{what}: field '{key}' should be a list, found {value!r}")
    return value


def finite_lists(values: Any) -> Any:
    """A float array as nested lists, with non-finite entries as None (JSON has no NaN)."""
    a = np.asarray(values, dtype=np.float64)
    if np.isfinite(a).all():
        return a.tolist()  # the same Python floats, without the object array
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def _array(doc: Any, key: str, what: str, shape: tuple[int | None, ...]) -> FloatArray:
    """A float array field; ``null`` entries read as NaN. ``shape``: None for any length."""
    value = _field(doc, key, what)
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is not None and a.size == 0 and len(shape) > 1:
        a = a.reshape(0, *(0 if d is None else d for d in shape[1:]))
    if (
        a is None
        or a.ndim != len(shape)
        or any(d is not None and d != n for d, n in zip(shape, a.shape, strict=True))
    ):
        shown = ", ".join("*" if d is None else str(d) for d in shape)
        raise RecordError(f"{what}: field '{key}' should be numbers of shape ({shown})")
    return a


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
            _text(doc, "layer", what),
            _text(doc, "role", what),
            _integer(doc, "period_ms", what),
            _integer(doc, "horizon", what),
        )


@dataclass(frozen=True)
class SolveStats:
    """One solve of one layer for a group of aircraft (an ``/atcctl/solve`` message). Times are
    wall-clock seconds; objective, violation and kkt may be NaN."""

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
    backend: str
    failed: bool  # the SQP gave no usable plan: the shifted previous plan was applied

    FLOATS: ClassVar[tuple[str, ...]] = (
        "objective",
        "violation",
        "kkt",
        "build_time_s",
        "solve_time_s",
        "total_time_s",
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
        what = "an /atcctl/solve message"
        t_ms = _integer(doc, "t_ms", what)
        floats = {key: _number(doc, key, what, nullable=True) for key in cls.FLOATS}
        return cls(
            t_ms=t_ms,
            layer=_text(doc, "layer", what),
            role=_text(doc, "role", what),
            aircraft=_names(doc, "aircraft", what),
            status=_text(doc, "status", what),
            iterations=_integer(doc, "iterations", what),
            elastic=_flag(doc, "elastic", what),
            backend=_text(doc, "backend", what),
            failed=_flag(doc, "failed", what),
            **floats,
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """One layer's plan for a group of aircraft (an ``/atcctl/plan`` message): the predicted
    states (n, N+1, 4) at t + k·period_ms, k = 0…N, and inputs (n, N, 2); NaN where not finite.
    Equal when their JSON is (NaN equal to NaN)."""

    t_ms: int
    layer: str
    role: str
    period_ms: int
    names: tuple[str, ...]
    states: FloatArray
    inputs: FloatArray

    def to_json(self) -> Json:
        return {
            "t_ms": self.t_ms,
            "layer": self.layer,
            "role": self.role,
            "period_ms": self.period_ms,
            "names": list(self.names),
            "states": finite_lists(self.states),
            "inputs": finite_lists(self.inputs),
        }

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Plan) and self.to_json() == other.to_json()

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_json(cls, doc: Any) -> Plan:
        what = "an /atcctl/plan message"
        names = _names(doc, "names", what)
        states = _array(doc, "states", what, (len(names), None, 4))
        steps = max(states.shape[1] - 1, 0)
        return cls(
            _integer(doc, "t_ms", what),
            _text(doc, "layer", what),
            _text(doc, "role", what),
            _integer(doc, "period_ms", what),
            names,
            states,
            _array(doc, "inputs", what, (len(names), steps, 2)),
        )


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
        names = _names(doc, "names", what)
        times = _items(doc, "times_ms", what)
        if not all(isinstance(t, int) and not isinstance(t, bool) for t in times):
            raise RecordError(f"{what}: field 'times_ms' should be integer ms")
        return cls(
            _integer(doc, "t_ms", what),
            names,
            tuple(times),
            _array(doc, "positions", what, (len(names), len(times), 2)),
            _number(doc, "radius_m", what, nullable=True),
        )


@dataclass(frozen=True)
class _Interval:
    """A time interval during which a condition held, with its extreme value."""

    subject: tuple[str, str]
    start_s: float
    end_s: float
    extreme_m: float

    SUBJECT: ClassVar[str]
    EXTREME: ClassVar[str]
    WHAT: ClassVar[str]

    def to_json(self) -> Json:
        return {
            self.SUBJECT: list(self.subject),
            "start_s": self.start_s,
            "end_s": self.end_s,
            self.EXTREME: self.extreme_m,
        }

    @classmethod
    def from_json(cls, doc: Any) -> Any:
        subject = _names(doc, cls.SUBJECT, cls.WHAT)
        if len(subject) != 2:
            raise RecordError(f"{cls.WHAT}: field '{cls.SUBJECT}' should hold two names")
        return cls(
            (subject[0], subject[1]),
            _number(doc, "start_s", cls.WHAT),
            _number(doc, "end_s", cls.WHAT),
            _number(doc, cls.EXTREME, cls.WHAT),
        )


@dataclass(frozen=True)
class Intrusion(_Interval):
    """An aircraft inside a forbidden area: subject (aircraft, area), the deepest intrusion."""

    SUBJECT: ClassVar[str] = "subject"
    EXTREME: ClassVar[str] = "max_m"
    WHAT: ClassVar[str] = "an intrusion"

    @property
    def max_m(self) -> float:
        return self.extreme_m


@dataclass(frozen=True)
class SeparationLoss(_Interval):
    """A pair closer than the scenario's minimum: subject (aircraft, aircraft), the closest."""

    SUBJECT: ClassVar[str] = "pair"
    EXTREME: ClassVar[str] = "min_m"
    WHAT: ClassVar[str] = "a loss of separation"

    @property
    def pair(self) -> tuple[str, str]:
        return self.subject

    @property
    def min_m(self) -> float:
        return self.extreme_m


@dataclass(frozen=True)
class AircraftMetrics:
    name: str
    path_length_m: float
    final_distance_m: float
    arrival_time_s: float | None  # None: not arrived
    fuel_kg: float

    def to_json(self) -> Json:
        return {
            "name": self.name,
            "path_length_m": self.path_length_m,
            "final_distance_m": self.final_distance_m,
            "arrival_time_s": self.arrival_time_s,
            "fuel_kg": self.fuel_kg,
        }

    @classmethod
    def from_json(cls, doc: Any) -> AircraftMetrics:
        what = "an aircraft's metrics"
        return cls(
            _text(doc, "name", what),
            _number(doc, "path_length_m", what, nullable=True),
            _number(doc, "final_distance_m", what, nullable=True),
            _optional_number(doc, "arrival_time_s", what),
            _number(doc, "fuel_kg", what, nullable=True),
        )


@dataclass(frozen=True)
class LayerCompute:
    """One layer's compute over a run: wall-clock seconds of its solves."""

    layer: str
    role: str
    period_s: float
    horizon: int
    solves: int
    sqp_iterations: int
    total_s: float
    mean_s: float
    max_s: float
    elastic: int
    failures: int
    realtime_margin: float  # the longest solve over the period

    def to_json(self) -> Json:
        return {
            "layer": self.layer,
            "role": self.role,
            "period_s": self.period_s,
            "horizon": self.horizon,
            "solves": self.solves,
            "sqp_iterations": self.sqp_iterations,
            "total_s": self.total_s,
            "mean_s": self.mean_s,
            "max_s": self.max_s,
            "elastic": self.elastic,
            "failures": self.failures,
            "realtime_margin": self.realtime_margin,
        }

    @classmethod
    def from_json(cls, doc: Any) -> LayerCompute:
        what = "a layer's compute"
        return cls(
            _text(doc, "layer", what),
            _text(doc, "role", what),
            _number(doc, "period_s", what),
            _integer(doc, "horizon", what),
            _integer(doc, "solves", what),
            _integer(doc, "sqp_iterations", what),
            _number(doc, "total_s", what, nullable=True),
            _number(doc, "mean_s", what, nullable=True),
            _number(doc, "max_s", what, nullable=True),
            _integer(doc, "elastic", what),
            _integer(doc, "failures", what),
            _number(doc, "realtime_margin", what, nullable=True),
        )

    @classmethod
    def of(cls, layer: LayerInfo, solves: Sequence[SolveStats]) -> LayerCompute:
        """The compute of ``layer`` from the solves that are its own."""
        # numpy's (pairwise) sum, as the figures have always been summed: the same digits
        times = np.array([s.total_time_s for s in solves])
        total = float(times.sum()) if times.size else 0.0
        longest = float(times.max()) if times.size else 0.0
        return cls(
            layer=layer.layer,
            role=layer.role,
            period_s=layer.period_s,
            horizon=layer.horizon,
            solves=len(solves),
            sqp_iterations=sum(s.iterations for s in solves),
            total_s=total,
            mean_s=total / len(solves) if solves else 0.0,
            max_s=longest,
            elastic=sum(s.elastic for s in solves),
            failures=sum(s.failed for s in solves),
            realtime_margin=longest / layer.period_s,
        )


@dataclass(frozen=True)
class Compute:
    total_s: float
    layers: tuple[LayerCompute, ...]

    @property
    def max_s(self) -> float:
        return max((x.max_s for x in self.layers), default=0.0)

    @property
    def solves(self) -> int:
        return sum(x.solves for x in self.layers)

    def to_json(self) -> Json:
        return {"total_s": self.total_s, "layers": [x.to_json() for x in self.layers]}

    @classmethod
    def of(cls, layers: Sequence[LayerInfo], solves: Sequence[SolveStats]) -> Compute:
        """Compute per layer and the controller's total."""
        per_layer = tuple(
            LayerCompute.of(layer, [s for s in solves if s.key == layer.key]) for layer in layers
        )
        total = 0.0
        for x in per_layer:
            total += x.total_s
        return cls(total, per_layer)

    @classmethod
    def from_json(cls, doc: Any) -> Compute:
        what = "the compute"
        return cls(
            _number(doc, "total_s", what, nullable=True),
            tuple(LayerCompute.from_json(x) for x in _items(doc, "layers", what)),
        )


@dataclass(frozen=True)
class RunMetrics:
    """Everything a run reports (docs/control.md, "Metrics"), from the plant path and the
    solves; ``interrupted``: the run was stopped (Ctrl-C) or its log ends early."""

    simulated_s: float
    max_intrusion_m: float
    intrusions: tuple[Intrusion, ...]
    min_separation_m: float | None  # None with one aircraft
    los_events: tuple[SeparationLoss, ...]
    aircraft: tuple[AircraftMetrics, ...]
    compute: Compute
    interrupted: bool = False

    def to_json(self) -> Json:
        return {
            "simulated_s": self.simulated_s,
            "max_intrusion_m": self.max_intrusion_m,
            "intrusions": [i.to_json() for i in self.intrusions],
            "min_separation_m": self.min_separation_m,
            "los_events": [i.to_json() for i in self.los_events],
            "aircraft": [a.to_json() for a in self.aircraft],
            "compute": self.compute.to_json(),
            "interrupted": self.interrupted,
        }

    @classmethod
    def from_json(cls, doc: Any) -> RunMetrics:
        what = "the /atcctl/metrics message"
        return cls(
            simulated_s=_number(doc, "simulated_s", what),
            max_intrusion_m=_number(doc, "max_intrusion_m", what),
            intrusions=tuple(Intrusion.from_json(x) for x in _items(doc, "intrusions", what)),
            min_separation_m=_optional_number(doc, "min_separation_m", what),
            los_events=tuple(SeparationLoss.from_json(x) for x in _items(doc, "los_events", what)),
            aircraft=tuple(AircraftMetrics.from_json(x) for x in _items(doc, "aircraft", what)),
            compute=Compute.from_json(_field(doc, "compute", what)),
            interrupted=_flag(doc, "interrupted", what),
        )


@dataclass(frozen=True)
class ResultDocument:
    """One entry of ``results`` in the ``--json`` output (the README shows one)."""

    controller: str
    derived_from: str | None  # the bi-level controller it was derived from, if it was
    log: str | None
    metrics: RunMetrics
    reduction_vs_sl_ac: float | None = None  # eq. 29, when SL-AC ran to the end beside it

    @property
    def derived(self) -> bool:
        return self.derived_from is not None

    @property
    def interrupted(self) -> bool:
        return self.metrics.interrupted

    def to_json(self) -> Json:
        m = self.metrics.to_json()
        return {
            "controller": self.controller,
            "derived": self.derived,
            "derived_from": self.derived_from,
            "log": self.log,
            "interrupted": self.metrics.interrupted,
            "simulated_s": m["simulated_s"],
            "max_intrusion_m": m["max_intrusion_m"],
            "intrusions": m["intrusions"],
            "min_separation_m": m["min_separation_m"],
            "los_events": m["los_events"],
            "aircraft": m["aircraft"],
            "compute": m["compute"],
            "reduction_vs_sl_ac": self.reduction_vs_sl_ac,
        }

    @classmethod
    def from_json(cls, doc: Any) -> ResultDocument:
        what = "a result"
        metrics = RunMetrics.from_json(doc)
        derived_from = _field(doc, "derived_from", what)
        log = _field(doc, "log", what)
        return cls(
            controller=_text(doc, "controller", what),
            derived_from=None if derived_from is None else str(derived_from),
            log=None if log is None else str(log),
            metrics=metrics,
            reduction_vs_sl_ac=_optional_number(doc, "reduction_vs_sl_ac", what),
        )


def reduction(t_sl_ac: float, t_x: float) -> float | None:
    """Eq. 29: (T_SL-AC − T_X) / T_SL-AC."""
    return (t_sl_ac - t_x) / t_sl_ac if t_sl_ac > 0 else None


def reduction_against(base: ResultDocument, result: ResultDocument) -> float | None:
    """Eq. 29 of ``result`` against SL-AC's ``base``, when both ran to the end: a run stopped
    early spent less than a whole run, so it gives no reduction, nor is one taken against it."""
    if result.interrupted or base.interrupted:
        return None
    return reduction(base.metrics.compute.total_s, result.metrics.compute.total_s)


def add_reductions(results: Sequence[ResultDocument]) -> list[ResultDocument]:
    """Every result with its eq. 29 reduction against the one of SL-AC, if it ran."""
    base = next((r for r in results if r.controller == "sl-ac"), None)
    if base is None:
        return list(results)
    return [replace(r, reduction_vs_sl_ac=reduction_against(base, r)) for r in results]
