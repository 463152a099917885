"""Writing a run's log (the format in :mod:`atcctl.io.format`).

The file is locked while it is written (``flock``): a second run given the same ``--out`` is
refused (:class:`LogBusyError`) instead of interleaving its messages with the first's. A write
that fails (a full disk, a file size limit) raises :class:`LogWriteError` once and the writer
writes nothing more; what it wrote before stays readable.

Chunks are small and each is flushed to the file as soon as it is complete, and a chunk is also
closed at every scene update: a killed run loses at most the last chunk, and the reader reads such
a file (no footer, a partial last record) up to its last complete chunk. Floats are written
finite: NaN and ±inf become ``null``. docs/LOG.md lists every topic and field.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from numpy.typing import NDArray

from atcctl import __version__
from atcctl.io.format import (
    CHUNK_SIZE,
    FORMAT_VERSION,
    NS_PER_MS,
    SCENE_PERIOD_MS,
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_PLAN,
    TOPIC_PLANT,
    TOPIC_RUN,
    TOPIC_SCENE,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    TOPICS,
    LogBusyError,
    LogWriteError,
)
from atcctl.io.jsonenc import encode, json_text, jsonable, scenario_to_json
from atcctl.io.scene import PALETTE, Scene
from atcctl.io.schemas import topic_schema
from atcctl.model.overrides import Override
from atcctl.model.records import (
    EventKind,
    LayerInfo,
    Plan,
    PlantSample,
    RunHeader,
    SetpointUpdate,
    SolveStats,
)
from atcctl.model.results import RunMetrics
from atcctl.model.scenario import Scenario

FloatArray = NDArray[np.float64]


def _check_time(t_ms: int) -> int:
    if isinstance(t_ms, bool) or not isinstance(t_ms, int | np.integer) or t_ms < 0:
        raise ValueError(f"log times are integer ms ≥ 0 of simulated time, found {t_ms!r}")
    return int(t_ms)


def _check_shape(what: str, a: NDArray[Any], expected: tuple[int | None, ...]) -> FloatArray:
    out = np.asarray(a, dtype=np.float64)
    if out.ndim != len(expected) or any(
        e is not None and e != s for e, s in zip(expected, out.shape, strict=True)
    ):
        shown = tuple("*" if e is None else e for e in expected)
        raise ValueError(f"{what}: expected an array of shape {shown}, found {out.shape}")
    return out


try:
    import fcntl
except ImportError:  # not POSIX: the log is not locked
    fcntl = None  # type: ignore[assignment]


def _open_locked(path: Path) -> IO[bytes]:
    """``path`` opened for writing from its start, once this process holds its lock: the file
    is emptied only after the lock is taken, so a run that is refused harms nothing."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o666)
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise LogBusyError(str(path)) from None
            except OSError:
                pass  # a file system without locks: write unlocked, as before
        if stat.S_ISREG(os.fstat(fd).st_mode):
            os.ftruncate(fd, 0)
        return os.fdopen(fd, "wb")
    except BaseException:
        os.close(fd)
        raise


class LogWriter:
    """Writes one run's log. Use as a context manager, or call :meth:`close` (idempotent)."""

    def __init__(
        self,
        path: Path,
        scenario: Scenario,
        controller: str,
        derived_from: str | None,
        layers: Sequence[LayerInfo],
        overrides: Sequence[Override] = (),
    ) -> None:
        """``overrides``: settings given outside the file (a sweep's ``--set``); `report`
        applies them again to the logged source."""
        self._path = str(path)
        try:
            self._file: IO[bytes] = _open_locked(path)
        except OSError as e:
            raise LogWriteError(self._path, e) from None
        self._closed = False
        self._failed: LogWriteError | None = None
        self._last_ms = 0
        self._scene = Scene(
            scenario, {a.name: PALETTE[i % len(PALETTE)] for i, a in enumerate(scenario.aircraft)}
        )
        try:
            self._start(scenario, controller, derived_from, layers, overrides)
        except BaseException:
            self._closed = True
            self._close_file()
            raise

    def _start(
        self,
        scenario: Scenario,
        controller: str,
        derived_from: str | None,
        layers: Sequence[LayerInfo],
        overrides: Sequence[Override],
    ) -> None:
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        with self._writing():
            self._writer.start(library=f"atcctl/{__version__} {LIBRARY_IDENTIFIER}")
            self._channels: dict[str, int] = {}
            for topic in TOPICS:
                name, schema = topic_schema(topic)
                schema_id = self._writer.register_schema(
                    name=name, encoding="jsonschema", data=encode(schema)
                )
                self._channels[topic] = self._writer.register_channel(
                    topic=topic, message_encoding="json", schema_id=schema_id
                )
        header = RunHeader(
            version=FORMAT_VERSION,
            atcctl=__version__,
            controller=controller,
            derived_from=derived_from,
            layers=tuple(layers),
            path=scenario.path,
            source=scenario.source,
            overrides=tuple(overrides),
            model=scenario_to_json(scenario),
        )
        self._write(TOPIC_RUN, 0, header.to_json())
        # What ran is on disk before the first step.
        with self._writing():
            self._writer.flush()  # type: ignore[no-untyped-call]

    @contextmanager
    def _writing(self) -> Iterator[None]:
        """Around every write to the file: the first that fails ends the writing, once."""
        if self._failed is not None:
            raise self._failed
        try:
            yield
        except OSError as e:
            self._failed = LogWriteError(self._path, e)
            raise self._failed from None

    @property
    def failed(self) -> LogWriteError | None:
        """Why the log could not be written, once a write failed."""
        return self._failed

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _write(self, topic: str, t_ms: int, document: Mapping[str, Any]) -> None:
        self._write_json(topic, t_ms, json_text(document))

    def _write_json(self, topic: str, t_ms: int, text: str) -> None:
        """Write a message given as its JSON text."""
        if self._closed:
            raise ValueError(f"the log is closed: cannot write to {topic}")
        self._last_ms = max(self._last_ms, t_ms)
        ns = t_ms * NS_PER_MS
        with self._writing():
            self._writer.add_message(
                channel_id=self._channels[topic], log_time=ns, publish_time=ns, data=text.encode()
            )
            # The writer hands over whole chunks only: this puts each one on disk when done.
            self._file.flush()

    def plant(
        self, t_ms: int, names: Sequence[str], states: NDArray[Any], inputs: NDArray[Any]
    ) -> None:
        """The plant at ``t_ms``: states ``(n, 4)`` (x, y m; v m/s; heading rad clockwise from
        north) of the aircraft present, and the inputs ``(n, 2)`` (α m/s², β rad/s) held from
        ``t_ms`` on."""
        t_ms = _check_time(t_ms)
        n = len(names)
        s = _check_shape("plant states", states, (n, 4))
        u = _check_shape("plant inputs", inputs, (n, 2))
        self._write(TOPIC_PLANT, t_ms, PlantSample(t_ms, tuple(names), s, u).to_json())
        self._scene.present = {name: s[i].copy() for i, name in enumerate(names)}
        last = self._scene.last_ms
        if last is None or t_ms - last >= SCENE_PERIOD_MS:
            self._publish_scene(t_ms)

    def plan(
        self,
        t_ms: int,
        layer: str,
        role: str,
        names: Sequence[str],
        states: NDArray[Any],
        inputs: NDArray[Any],
        period_ms: int,
        delay_ms: int | None = 0,
        commands: NDArray[Any] | None = None,
    ) -> None:
        """One layer's plan, computed from the state at ``t_ms``: predicted states
        ``(n, N+1, 4)`` and inputs ``(n, N, 2)``; it takes effect ``delay_ms`` later (None:
        never, it is discarded). A reactive controller's has ``commands`` ``(n, 2)``: the
        heading (rad) and speed (m/s) its inputs track."""
        t_ms = _check_time(t_ms)
        if delay_ms is not None:
            _check_time(delay_ms)
        n = len(names)
        s = _check_shape("plan states", states, (n, None, 4))
        u = _check_shape("plan inputs", inputs, (n, s.shape[1] - 1, 2))
        c = None if commands is None else _check_shape("plan commands", commands, (n, 2))
        plan = Plan(t_ms, layer, str(role), int(period_ms), tuple(names), s, u, delay_ms, c)
        self._write(TOPIC_PLAN, t_ms, plan.to_json())
        if delay_ms is None:  # the picture shows the plans that are flown
            return
        for i, name in enumerate(names):
            self._scene.plans[(layer, name)] = (str(role), s[i, :, :2].copy())

    def setpoints(
        self,
        t_ms: int,
        names: Sequence[str],
        times_ms: NDArray[np.int64],
        positions: NDArray[Any],
        radius_m: float,
    ) -> None:
        """Setpoints for the local layer: times ``(K,)`` ms, positions ``(n, K, 2)`` m."""
        t_ms = _check_time(t_ms)
        times = np.asarray(times_ms)
        if times.ndim != 1 or times.dtype.kind not in "iu":
            raise ValueError(
                f"setpoint times: expected integer ms of shape (K,), found {times.dtype} "
                f"of shape {times.shape}"
            )
        p = _check_shape("setpoint positions", positions, (len(names), times.shape[0], 2))
        update = SetpointUpdate(
            t_ms, tuple(names), tuple(int(v) for v in times), p, float(radius_m)
        )
        self._write(TOPIC_SETPOINTS, t_ms, update.to_json())
        for i, name in enumerate(names):
            self._scene.setpoints[name] = (p[i].copy(), float(radius_m))

    def solve(self, stats: SolveStats) -> None:
        """One solve's statistics."""
        _check_time(stats.t_ms)
        self._write(TOPIC_SOLVE, stats.t_ms, jsonable(stats.to_json()))

    def event(self, t_ms: int, kind: EventKind, data: Mapping[str, Any]) -> None:
        """Something that happened at ``t_ms``: ``kind`` and its fields."""
        t_ms = _check_time(t_ms)
        self._write(TOPIC_EVENT, t_ms, {"t_ms": t_ms, "kind": str(kind), "data": jsonable(data)})

    def metrics(self, metrics: RunMetrics) -> None:
        """The final metrics, stamped with the latest time logged."""
        self._write(TOPIC_METRICS, self._last_ms, jsonable(metrics.to_json()))

    def _publish_scene(self, t_ms: int) -> None:
        self._scene.sample_trails()
        self._scene.last_ms = t_ms
        self._write_json(TOPIC_SCENE, t_ms, self._scene.update_json(t_ms))
        # A chunk boundary at every scene update bounds what a kill loses in simulated time.
        with self._writing():
            self._writer.flush()  # type: ignore[no-untyped-call]

    def close(self) -> None:
        """Write the final scene, the summary and the footer, and close the file (and release
        its lock). After a failed write only the file is closed: it ends at its last complete
        chunk, which the reader reads."""
        if self._closed:
            return
        try:
            if self._failed is None:
                if self._scene.last_ms != self._last_ms:
                    self._publish_scene(self._last_ms)
                with self._writing():
                    self._writer.finish()  # type: ignore[no-untyped-call]
        finally:
            self._closed = True
            self._close_file()

    def _close_file(self) -> None:
        try:
            self._file.close()
        except OSError as e:  # the buffer's last bytes: the same full disk, say
            if self._failed is None:
                self._failed = LogWriteError(self._path, e)
                raise self._failed from None
