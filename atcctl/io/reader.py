"""Reading a run's log, also one whose writer never closed it: everything up to the last
complete chunk. ``null`` reads back as NaN where the run had a float (the plant, plan and
setpoint arrays, the solver statistics, the metrics' measured figures) and as ``None`` where it
means "none" (no arrival time, no separation with one aircraft, no reduction; events' data).
docs/LOG.md lists every topic and field."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.records import Channel, Footer, Message
from mcap.stream_reader import StreamReader
from numpy.typing import NDArray

from atcctl.io.format import (
    FORMAT_VERSION,
    MAGIC,
    NS_PER_MS,
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_PLAN,
    TOPIC_PLANT,
    TOPIC_RUN,
    TOPIC_SCENE,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    TOPICS,
    LogError,
)
from atcctl.model.overrides import Override
from atcctl.model.records import (
    Event,
    LayerInfo,
    Plan,
    PlantSample,
    RecordError,
    RunHeader,
    SetpointUpdate,
    SolveStats,
)
from atcctl.model.results import RunMetrics

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class LoggedRun:
    """A run as its log tells it. ``complete`` is False when the file ends early (a killed run):
    everything up to the last complete chunk is here, and ``metrics`` is None if they were not
    written."""

    source: str
    path: str
    overrides: tuple[Override, ...]  # settings given outside the file (a sweep's --set)
    controller: str
    derived_from: str | None
    layers: tuple[LayerInfo, ...]
    model: dict[str, Any]
    plant_times_ms: IntArray
    names: list[str]
    states: FloatArray  # (T, n, 4), NaN where an aircraft was absent
    inputs: FloatArray  # (T, n, 2), likewise
    plans: list[Plan]
    setpoints: list[SetpointUpdate]
    solves: list[SolveStats]
    events: list[Event]
    metrics: RunMetrics | None
    complete: bool


@dataclass
class _Reading:
    """The records of a file in order, stopping quietly at a truncated or damaged tail."""

    f: IO[bytes]
    clean_end: bool = False  # the records ended at the footer and the closing magic

    def records(self) -> Iterator[Any]:
        records = StreamReader(self.f, validate_crcs=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                self.clean_end = True
                return
            except Exception:
                # A record cut short fails in whichever decoder meets it first (struct, zstd,
                # lz4, utf-8, the chunk CRC, mcap's EndOfFile); every record before it is whole.
                return
            yield record


_OURS = frozenset(TOPICS) - {TOPIC_SCENE}  # the picture is for Foxglove: never read back


@dataclass
class _Collected:
    run: RunHeader | None = None
    plant: list[PlantSample] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)
    setpoints: list[SetpointUpdate] = field(default_factory=list)
    solves: list[SolveStats] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    metrics: RunMetrics | None = None
    footer: bool = False
    version: Any = FORMAT_VERSION  # as the run message gave it


def _document(path: Path, topic: str, count: int, message: Message) -> Any:
    where = f"{path}: message {count} on {topic} (t = {message.log_time // NS_PER_MS} ms)"
    try:
        return json.loads(message.data)
    except ValueError as e:
        raise LogError(f"{where} is not JSON ({e}): not an atcctl log?") from None


def _collect(f: IO[bytes], path: Path) -> tuple[_Collected, bool]:
    """Every message of an atcctl topic, each read as its record; topics of others (a camera's,
    say) are skipped. A message that is not its record is named, with its place in the file."""
    reading = _Reading(f)
    out = _Collected()
    topics: dict[int, str] = {}
    count = 0
    for record in reading.records():
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Footer):
            out.footer = True
        elif isinstance(record, Message):
            count += 1
            topic = topics.get(record.channel_id)
            if topic not in _OURS:
                continue
            document = _document(path, topic, count, record)
            try:
                if topic == TOPIC_RUN:
                    if isinstance(document, dict):
                        out.version = document.get("version", FORMAT_VERSION)
                        _check_version(path, out.version)
                    out.run = RunHeader.from_json(document)
                elif topic == TOPIC_PLANT:
                    out.plant.append(PlantSample.from_json(document))
                elif topic == TOPIC_PLAN:
                    out.plans.append(Plan.from_json(document))
                elif topic == TOPIC_SETPOINTS:
                    out.setpoints.append(SetpointUpdate.from_json(document))
                elif topic == TOPIC_SOLVE:
                    out.solves.append(SolveStats.from_json(document))
                elif topic == TOPIC_EVENT:
                    out.events.append(Event.from_json(document))
                elif topic == TOPIC_METRICS:
                    out.metrics = RunMetrics.from_json(document)
            except RecordError as e:
                t_ms = record.log_time // NS_PER_MS
                raise LogError(f"{path}: message {count} on {topic} (t = {t_ms} ms): {e}") from None
    return out, out.footer and reading.clean_end


def _check_version(path: Path, version: Any) -> None:
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise LogError(
            f"{path} has log format version {version!r}; this atcctl reads versions up to "
            f"{FORMAT_VERSION}: upgrade atcctl to read it"
        )


def _plant_arrays(
    plant: list[PlantSample], names: list[str]
) -> tuple[IntArray, FloatArray, FloatArray]:
    index = {name: i for i, name in enumerate(names)}
    for sample in plant:
        for name in sample.names:
            if name not in index:  # not in the model: keep it, after the model's aircraft
                index[name] = len(names)
                names.append(name)
    times = np.array([sample.t_ms for sample in plant], dtype=np.int64)
    states = np.full((len(plant), len(names), 4), np.nan)
    inputs = np.full((len(plant), len(names), 2), np.nan)
    for k, sample in enumerate(plant):
        if sample.names:
            rows = [index[name] for name in sample.names]
            states[k, rows] = sample.states
            inputs[k, rows] = sample.inputs
    return times, states, inputs


def read_log(path: Path) -> LoggedRun:
    """Read a run log, also one whose writer never closed it (``complete`` is then False).

    Raises :class:`LogError` for a file that is not an MCAP file, a log written by a newer
    format version, or a message that is not the record its topic holds (the error names it)."""
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
        if head != MAGIC[: len(head)]:
            raise LogError(f"{path} is not an MCAP file (its first bytes are {head!r})")
        if len(head) < len(MAGIC):
            collected, complete = _Collected(), False  # killed before the header was written
        else:
            f.seek(0)
            collected, complete = _collect(f, path)
    if collected.run is None and complete:
        raise LogError(f"{path} is an MCAP file but not an atcctl run log: it has no {TOPIC_RUN}")
    run = collected.run  # None: killed before the first chunk reached the disk
    names = run.aircraft if run is not None else []
    times, states, inputs = _plant_arrays(collected.plant, names)
    return LoggedRun(
        source=run.source if run else "",
        path=run.path if run else "",
        overrides=run.overrides if run else (),
        controller=run.controller if run else "",
        derived_from=run.derived_from if run else None,
        layers=run.layers if run else (),
        model=dict(run.model) if run else {},
        plant_times_ms=times,
        names=names,
        states=states,
        inputs=inputs,
        plans=collected.plans,
        setpoints=collected.setpoints,
        solves=collected.solves,
        events=collected.events,
        metrics=collected.metrics,
        complete=complete,
    )
