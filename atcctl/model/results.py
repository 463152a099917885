"""What a run reports, as typed records: intrusions, losses of separation, each aircraft's
figures, compute per layer, the metrics and the result document of ``--json`` (the README shows
one), and eq. 29's reduction against SL-AC. One ``to_json`` / ``from_json`` pair each, as in
atcctl/model/records.py; what is measured is in docs/control.md ("Metrics").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from atcctl.model import fields as F
from atcctl.model.fields import RecordError
from atcctl.model.records import LayerInfo, SolveStats

__all__ = [
    "AircraftMetrics",
    "Compute",
    "Intrusion",
    "LayerCompute",
    "ResultDocument",
    "RunMetrics",
    "SeparationLoss",
    "add_reductions",
    "reduction",
    "reduction_against",
]

Json = dict[str, Any]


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
        subject = F.names(doc, cls.SUBJECT, cls.WHAT)
        if len(subject) != 2:
            raise RecordError(f"{cls.WHAT}: field '{cls.SUBJECT}' should hold two names")
        return cls(
            (subject[0], subject[1]),
            F.number(doc, "start_s", cls.WHAT),
            F.number(doc, "end_s", cls.WHAT),
            F.number(doc, cls.EXTREME, cls.WHAT),
        )


@dataclass(frozen=True)
class Intrusion(_Interval):
    """An aircraft inside a forbidden area: subject (aircraft, area), the deepest intrusion."""

    SUBJECT: ClassVar[str] = "subject"
    EXTREME: ClassVar[str] = "max_m"
    WHAT: ClassVar[str] = "an intrusion"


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
            F.text(doc, "name", what),
            F.number(doc, "path_length_m", what, nullable=True),
            F.number(doc, "final_distance_m", what, nullable=True),
            F.optional_number(doc, "arrival_time_s", what),
            F.number(doc, "fuel_kg", what, nullable=True),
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
            F.text(doc, "layer", what),
            F.text(doc, "role", what),
            F.number(doc, "period_s", what),
            F.integer(doc, "horizon", what),
            F.integer(doc, "solves", what),
            F.integer(doc, "sqp_iterations", what),
            F.number(doc, "total_s", what, nullable=True),
            F.number(doc, "mean_s", what, nullable=True),
            F.number(doc, "max_s", what, nullable=True),
            F.integer(doc, "elastic", what),
            F.integer(doc, "failures", what),
            F.number(doc, "realtime_margin", what, nullable=True),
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
            F.number(doc, "total_s", what, nullable=True),
            tuple(LayerCompute.from_json(x) for x in F.items(doc, "layers", what)),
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
            simulated_s=F.number(doc, "simulated_s", what),
            max_intrusion_m=F.number(doc, "max_intrusion_m", what),
            intrusions=tuple(Intrusion.from_json(x) for x in F.items(doc, "intrusions", what)),
            min_separation_m=F.optional_number(doc, "min_separation_m", what),
            los_events=tuple(SeparationLoss.from_json(x) for x in F.items(doc, "los_events", what)),
            aircraft=tuple(AircraftMetrics.from_json(x) for x in F.items(doc, "aircraft", what)),
            compute=Compute.from_json(F.field(doc, "compute", what)),
            interrupted=F.flag(doc, "interrupted", what),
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
        derived_from = F.field(doc, "derived_from", what)
        log = F.field(doc, "log", what)
        return cls(
            controller=F.text(doc, "controller", what),
            derived_from=None if derived_from is None else str(derived_from),
            log=None if log is None else str(log),
            metrics=metrics,
            reduction_vs_sl_ac=F.optional_number(doc, "reduction_vs_sl_ac", what),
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
