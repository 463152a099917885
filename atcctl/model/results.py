"""What a run reports, as typed records: intrusions, losses of separation, each aircraft's
figures, compute per layer, the metrics and the result document of ``--json`` (the README shows
one). One ``to_json`` / ``from_json`` pair each, as in atcctl/model/records.py; what is measured
is in docs/control.md ("Metrics"). Eq. 29 and repeats: atcctl/model/comparison.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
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
]

Json = dict[str, Any]
NAN = float("nan")


def _measured(doc: Any, key: str, what: str) -> float:
    """A measured figure that older documents (logs, ``--json``) do not have: missing reads as
    NaN, as a null does."""
    if isinstance(doc, dict) and key not in doc:
        return NAN
    return F.number(doc, key, what, nullable=True)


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
    """One aircraft's figures on its flown path. ``direct_m`` and ``direct_s`` are the direct
    flight it is judged against: the straight line from its start to its arrival circle, at its
    initial speed; ``arrival_path_m`` the path it flew up to the instant it arrived (the plant
    flies on to the end of that step). None in logs written before they were measured."""

    name: str
    path_length_m: float
    final_distance_m: float
    arrival_time_s: float | None  # None: not arrived
    fuel_kg: float
    direct_m: float | None = None
    direct_s: float | None = None
    arrival_path_m: float | None = None  # None: not arrived

    @property
    def extra_path_m(self) -> float | None:
        """The path flown to the arrival beyond the direct one, for an aircraft that arrived."""
        if self.arrival_path_m is None or self.direct_m is None:
            return None
        return self.arrival_path_m - self.direct_m

    @property
    def delay_s(self) -> float | None:
        """The arrival after the direct flight's, for an aircraft that arrived."""
        if self.arrival_time_s is None or self.direct_s is None:
            return None
        return self.arrival_time_s - self.direct_s

    def to_json(self) -> Json:
        return {
            "name": self.name,
            "path_length_m": self.path_length_m,
            "final_distance_m": self.final_distance_m,
            "arrival_time_s": self.arrival_time_s,
            "fuel_kg": self.fuel_kg,
            "direct_m": self.direct_m,
            "direct_s": self.direct_s,
            "arrival_path_m": self.arrival_path_m,
            "extra_path_m": self.extra_path_m,
            "delay_s": self.delay_s,
        }

    @classmethod
    def from_json(cls, doc: Any) -> AircraftMetrics:
        what = "an aircraft's metrics"
        # direct_m and direct_s came later: a log written before them has neither
        later = isinstance(doc, dict) and "direct_m" in doc
        return cls(
            F.text(doc, "name", what),
            F.number(doc, "path_length_m", what, nullable=True),
            F.number(doc, "final_distance_m", what, nullable=True),
            F.optional_number(doc, "arrival_time_s", what),
            F.number(doc, "fuel_kg", what, nullable=True),
            F.optional_number(doc, "direct_m", what) if later else None,
            F.optional_number(doc, "direct_s", what) if later else None,
            F.optional_number(doc, "arrival_path_m", what) if later else None,
        )


@dataclass(frozen=True)
class LayerCompute:
    """One layer's compute over a run: wall-clock seconds of its solves (``total_s``, ``mean_s``,
    ``max_s``, ``realtime_margin``: real time is wall time) and the same as CPU seconds of the
    solving thread (``cpu_*``: steady on a loaded machine; NaN when not measured).
    ``cpu_realtime_margin``, the longest solve's CPU time over the period, is the real-time
    ratio: below 1, the layer keeps up in real time (and a `delay measured` plan is never
    late)."""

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
    # Last and with a default, so that records built without them (older code, tests) still are.
    cpu_total_s: float = NAN
    cpu_mean_s: float = NAN
    cpu_max_s: float = NAN
    cpu_realtime_margin: float = NAN  # the longest solve's CPU time over the period

    def __post_init__(self) -> None:
        # Built or read without it (older code and documents): from the longest CPU solve.
        if math.isnan(self.cpu_realtime_margin) and self.period_s > 0:
            object.__setattr__(self, "cpu_realtime_margin", self.cpu_max_s / self.period_s)

    @property
    def keeps_up(self) -> bool | None:
        """Every solve's CPU time shorter than the period; None when not measured."""
        ratio = self.cpu_realtime_margin
        return None if math.isnan(ratio) else ratio < 1.0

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
            "cpu_total_s": self.cpu_total_s,
            "cpu_mean_s": self.cpu_mean_s,
            "cpu_max_s": self.cpu_max_s,
            "elastic": self.elastic,
            "failures": self.failures,
            "realtime_margin": self.realtime_margin,
            "cpu_realtime_margin": self.cpu_realtime_margin,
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
            _measured(doc, "cpu_total_s", what),
            _measured(doc, "cpu_mean_s", what),
            _measured(doc, "cpu_max_s", what),
            _measured(doc, "cpu_realtime_margin", what),
        )

    @classmethod
    def of(cls, layer: LayerInfo, solves: Sequence[SolveStats]) -> LayerCompute:
        """The compute of ``layer`` from the solves that are its own."""
        # numpy's (pairwise) sum, as the figures have always been summed: the same digits
        times = np.array([s.total_time_s for s in solves])
        total = float(times.sum()) if times.size else 0.0
        longest = float(times.max()) if times.size else 0.0
        cpu = np.array([s.total_cpu_s for s in solves])
        cpu_total = float(cpu.sum()) if cpu.size else 0.0
        cpu_longest = float(cpu.max()) if cpu.size else 0.0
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
            cpu_total_s=cpu_total,
            cpu_mean_s=cpu_total / len(solves) if solves else 0.0,
            cpu_max_s=cpu_longest,
            cpu_realtime_margin=cpu_longest / layer.period_s,
        )

    # The figures that are measurements (the rest are counts, the same in every repeat of a run).
    MEASURED: ClassVar[tuple[str, ...]] = (
        "total_s",
        "mean_s",
        "max_s",
        "realtime_margin",
        "cpu_total_s",
        "cpu_mean_s",
        "cpu_max_s",
        "cpu_realtime_margin",
    )


@dataclass(frozen=True)
class Compute:
    total_s: float  # wall
    layers: tuple[LayerCompute, ...]
    cpu_total_s: float = NAN  # CPU of the solving thread; NaN when not measured

    @property
    def max_s(self) -> float:
        return max((x.max_s for x in self.layers), default=0.0)

    @property
    def cpu_max_s(self) -> float:
        return max((x.cpu_max_s for x in self.layers), default=0.0)

    @property
    def solves(self) -> int:
        return sum(x.solves for x in self.layers)

    @property
    def keeps_up(self) -> bool | None:
        """Every layer's longest solve (CPU) shorter than its period; None when a layer's was
        not measured."""
        each = [x.keeps_up for x in self.layers]
        return None if None in each else all(each)

    def to_json(self) -> Json:
        return {
            "total_s": self.total_s,
            "cpu_total_s": self.cpu_total_s,
            "layers": [x.to_json() for x in self.layers],
        }

    @classmethod
    def of(cls, layers: Sequence[LayerInfo], solves: Sequence[SolveStats]) -> Compute:
        """Compute per layer and the controller's total."""
        per_layer = tuple(
            LayerCompute.of(layer, [s for s in solves if s.key == layer.key]) for layer in layers
        )
        total = cpu = 0.0
        for x in per_layer:
            total += x.total_s
            cpu += x.cpu_total_s
        return cls(total, per_layer, cpu)

    @classmethod
    def median(cls, runs: Sequence[Compute]) -> Compute:
        """Each measured figure's median over the repeats of one run (the same layers in each);
        the counts are the first repeat's (the repeats fly alike: ResultDocument)."""
        first = runs[0]

        def med(values: Sequence[float]) -> float:
            return float(np.median(values))

        layers = []
        for i, layer in enumerate(first.layers):
            measured: dict[str, Any] = {
                key: med([getattr(run.layers[i], key) for run in runs])
                for key in LayerCompute.MEASURED
            }
            layers.append(replace(layer, **measured))
        return cls(
            med([r.total_s for r in runs]), tuple(layers), med([r.cpu_total_s for r in runs])
        )

    @classmethod
    def from_json(cls, doc: Any) -> Compute:
        what = "the compute"
        return cls(
            F.number(doc, "total_s", what, nullable=True),
            tuple(LayerCompute.from_json(x) for x in F.items(doc, "layers", what)),
            _measured(doc, "cpu_total_s", what),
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
    # the pairs that would lose separation if nobody acted (straight flights to the destinations
    # at the initial speeds: sim.metrics.conflicts); None in logs written before they were
    conflicts: tuple[tuple[str, str], ...] | None = None

    def to_json(self) -> Json:
        return {
            "conflicts": None if self.conflicts is None else [list(p) for p in self.conflicts],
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
            conflicts=_conflicts(doc, what),
        )


def _conflicts(doc: Any, what: str) -> tuple[tuple[str, str], ...] | None:
    """The ``conflicts`` of a metrics record: absent or null in logs written before them."""
    if not isinstance(doc, dict) or doc.get("conflicts") is None:
        return None
    out = []
    for pair in F.items(doc, "conflicts", what):
        if not (
            isinstance(pair, list) and len(pair) == 2 and all(isinstance(n, str) for n in pair)
        ):
            raise RecordError(f"{what}: conflicts: expected pairs of names, found {pair!r}")
        out.append((pair[0], pair[1]))
    return tuple(out)


@dataclass(frozen=True)
class ResultDocument:
    """One entry of ``results`` in the ``--json`` output (the README shows one).

    A controller run several times (``--repeat``) is one document: ``metrics`` and ``log`` are
    the first repeat's, ``compute_runs`` every repeat's compute, and the figures to quote are
    their medians (``compute``), with ``spread`` for how far the repeats lay apart."""

    controller: str
    derived_from: str | None  # the bi-level controller it was derived from, if it was
    log: str | None
    metrics: RunMetrics
    reduction_vs_sl_ac: float | None = None  # eq. 29 on CPU time, when SL-AC ran to the end
    reduction_vs_sl_ac_wall: float | None = None  # the same on wall time
    compute_runs: tuple[Compute, ...] = ()  # each repeat's compute, when run more than once
    repeats_identical: bool = True  # every repeat flew as the first (the same metrics, counts)
    reduction_runs: tuple[float | None, ...] = ()  # eq. 29 (CPU) repeat by repeat

    @property
    def derived(self) -> bool:
        return self.derived_from is not None

    @property
    def repeats(self) -> int:
        return max(1, len(self.compute_runs))

    @property
    def compute(self) -> Compute:
        """The compute to quote: the repeats' medians, or the one run's."""
        if len(self.compute_runs) > 1:
            return Compute.median(self.compute_runs)
        return self.metrics.compute

    def spread(self, figure: Callable[[Compute], float]) -> tuple[float, float] | None:
        """The smallest and largest ``figure`` over the repeats; None for a single run."""
        if len(self.compute_runs) < 2:
            return None
        values = [figure(c) for c in self.compute_runs]
        return min(values), max(values)

    @property
    def interrupted(self) -> bool:
        return self.metrics.interrupted

    def to_json(self) -> Json:
        m = self.metrics.to_json()
        doc: Json = {
            "controller": self.controller,
            "derived": self.derived,
            "derived_from": self.derived_from,
            "log": self.log,
            "interrupted": self.metrics.interrupted,
            "simulated_s": m["simulated_s"],
            "conflicts": m["conflicts"],
            "max_intrusion_m": m["max_intrusion_m"],
            "intrusions": m["intrusions"],
            "min_separation_m": m["min_separation_m"],
            "los_events": m["los_events"],
            "aircraft": m["aircraft"],
            "compute": m["compute"],
            "reduction_vs_sl_ac": self.reduction_vs_sl_ac,
            "reduction_vs_sl_ac_wall": self.reduction_vs_sl_ac_wall,
        }
        if len(self.compute_runs) > 1:  # --repeat N: only then, so one run's document is as before
            doc |= {
                "repeats": len(self.compute_runs),
                "repeats_identical": self.repeats_identical,
                "compute_median": self.compute.to_json(),
                "compute_runs": [c.to_json() for c in self.compute_runs],
                "reduction_runs": list(self.reduction_runs),
            }
        return doc

    @classmethod
    def from_json(cls, doc: Any) -> ResultDocument:
        what = "a result"
        metrics = RunMetrics.from_json(doc)
        derived_from = F.field(doc, "derived_from", what)
        log = F.field(doc, "log", what)
        runs = doc.get("compute_runs", []) if isinstance(doc, dict) else []
        reductions = doc.get("reduction_runs", []) if isinstance(doc, dict) else []
        return cls(
            controller=F.text(doc, "controller", what),
            derived_from=None if derived_from is None else str(derived_from),
            log=None if log is None else str(log),
            metrics=metrics,
            reduction_vs_sl_ac=F.optional_number(doc, "reduction_vs_sl_ac", what),
            reduction_vs_sl_ac_wall=(
                F.optional_number(doc, "reduction_vs_sl_ac_wall", what)
                if "reduction_vs_sl_ac_wall" in doc
                else None
            ),
            compute_runs=tuple(Compute.from_json(c) for c in runs),
            repeats_identical=bool(doc.get("repeats_identical", True)),
            reduction_runs=tuple(None if r is None else float(r) for r in reductions),
        )
