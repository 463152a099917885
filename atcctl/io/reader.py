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
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_PLAN,
    TOPIC_PLANT,
    TOPIC_RUN,
    TOPIC_SCENE,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    LogError,
)
from atcctl.model.overrides import Override
from atcctl.model.records import Event, LayerInfo, Plan, RecordError, SetpointUpdate, SolveStats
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


def _decode(topic: str, data: bytes) -> Any:
    try:
        return json.loads(data)
    except ValueError as e:
        raise LogError(f"a {topic} message is not JSON ({e}): not an atcctl log?") from None


@dataclass
class _Collected:
    run: dict[str, Any] | None = None
    plant: list[dict[str, Any]] = field(default_factory=list)
    plans: list[dict[str, Any]] = field(default_factory=list)
    setpoints: list[dict[str, Any]] = field(default_factory=list)
    solves: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    metrics: dict[str, Any] | None = None
    footer: bool = False


def _collect(f: IO[bytes]) -> tuple[_Collected, bool]:
    reading = _Reading(f)
    out = _Collected()
    topics: dict[int, str] = {}
    for record in reading.records():
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Footer):
            out.footer = True
        elif isinstance(record, Message):
            topic = topics.get(record.channel_id)
            if topic is None or topic == TOPIC_SCENE:
                continue
            document = _decode(topic, record.data)
            if topic == TOPIC_RUN:
                out.run = document
            elif topic == TOPIC_PLANT:
                out.plant.append(document)
            elif topic == TOPIC_PLAN:
                out.plans.append(document)
            elif topic == TOPIC_SETPOINTS:
                out.setpoints.append(document)
            elif topic == TOPIC_SOLVE:
                out.solves.append(document)
            elif topic == TOPIC_EVENT:
                out.events.append(document)
            elif topic == TOPIC_METRICS:
                out.metrics = document
    return out, out.footer and reading.clean_end


def _plant_arrays(
    plant: list[dict[str, Any]], names: list[str]
) -> tuple[IntArray, FloatArray, FloatArray]:
    index = {name: i for i, name in enumerate(names)}
    for doc in plant:
        for name in doc["names"]:
            if name not in index:  # not in the model: keep it, after the model's aircraft
                index[name] = len(names)
                names.append(name)
    times = np.array([doc["t_ms"] for doc in plant], dtype=np.int64)
    states = np.full((len(plant), len(names), 4), np.nan)
    inputs = np.full((len(plant), len(names), 2), np.nan)
    for k, doc in enumerate(plant):
        if doc["names"]:
            rows = [index[name] for name in doc["names"]]
            states[k, rows] = np.array(doc["states"], dtype=np.float64)  # None → NaN
            inputs[k, rows] = np.array(doc["inputs"], dtype=np.float64)
    return times, states, inputs


def read_log(path: Path) -> LoggedRun:
    """Read a run log, also one whose writer never closed it (``complete`` is then False).

    Raises :class:`LogError` for a file that is not an MCAP file, or a log written by a newer
    format version."""
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
        if head != MAGIC[: len(head)]:
            raise LogError(f"{path} is not an MCAP file (its first bytes are {head!r})")
        if len(head) < len(MAGIC):
            collected, complete = _Collected(), False  # killed before the header was written
        else:
            f.seek(0)
            collected, complete = _collect(f)
    if collected.run is None and complete:
        raise LogError(f"{path} is an MCAP file but not an atcctl run log: it has no {TOPIC_RUN}")
    run = collected.run or {}  # none: killed before the first chunk reached the disk
    version = run.get("version", FORMAT_VERSION)
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise LogError(
            f"{path} has log format version {version!r}; this atcctl reads versions up to "
            f"{FORMAT_VERSION}: upgrade atcctl to read it"
        )
    model = run.get("model") or {}
    names = [str(a["name"]) for a in model.get("aircraft", [])]
    times, states, inputs = _plant_arrays(collected.plant, names)
    try:
        layers = tuple(LayerInfo.from_json(x) for x in run.get("layers", []))
        overrides = tuple(Override.from_json(x) for x in run.get("overrides", []))
        plans = [Plan.from_json(doc) for doc in collected.plans]
        setpoints = [SetpointUpdate.from_json(doc) for doc in collected.setpoints]
        solves = [SolveStats.from_json(doc) for doc in collected.solves]
        events = [Event.from_json(doc) for doc in collected.events]
        metrics = None if collected.metrics is None else RunMetrics.from_json(collected.metrics)
    except RecordError as e:
        raise LogError(f"{path}: {e}") from None
    return LoggedRun(
        source=str(run.get("source", "")),
        path=str(run.get("path", "")),
        overrides=overrides,
        controller=str(run.get("controller", "")),
        derived_from=run.get("derived_from"),
        layers=layers,
        model=model,
        plant_times_ms=times,
        names=names,
        states=states,
        inputs=inputs,
        plans=plans,
        setpoints=setpoints,
        solves=solves,
        events=events,
        metrics=metrics,
        complete=complete,
    )
