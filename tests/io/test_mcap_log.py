"""The run log: round trips of every topic, killed runs, the Foxglove scene, determinism."""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from atcctl.io.mcap_log import (
    CHUNK_SIZE,
    SCENE_PERIOD_MS,
    TOPICS,
    LogError,
    LoggedRun,
    LogWriter,
    read_log,
    scenario_to_json,
    topic_schema,
)
from atcctl.lang.compile import compile_source
from atcctl.model.records import Event, EventKind, LayerInfo, SolveStats
from atcctl.model.results import AircraftMetrics, Compute, LayerCompute, RunMetrics, SeparationLoss
from atcctl.model.scenario import Scenario

SOURCE = """
scenario "Log test" { duration 2 min  step 5 s  separation 5 nm }
aircraft AC1 { position (0, 0) km   heading 90 deg   speed 200 m/s  destination (40, 0) km }
aircraft AC2 { position (40, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
forbidden hill { center (20, 15) km  radius 5 km }
layer rough {
    period 30 s;  horizon 4
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
    separation on
}
layer detailed extends rough { period 10 s;  horizon 6  separation off }
controller blc   { global rough  local detailed  setpoints { count 2  radius 2 km } }
controller sl-rc { layer rough }
"""

LAYERS = (
    LayerInfo("rough", "global", 30_000, 4),
    LayerInfo("detailed", "local", 10_000, 6),
)
NAMES = ["AC1", "AC2"]
STEP_MS = 5_000


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    result = compile_source(SOURCE, "tests/io/log_test.atc")
    assert result.scenario is not None, [d.message for d in result.diagnostics]
    return result.scenario


def stats(k: int) -> dict[str, Any]:
    return {
        "status": "converged",
        "iterations": 3 + k % 4,
        "objective": 1.25 * k,
        "violation": 0.0,
        "kkt": 1e-9 * (k + 1),
        "build_time_s": 0.001,
        "solve_time_s": 0.002,
        "total_time_s": 0.003,
        "build_cpu_s": 0.001,
        "solve_cpu_s": 0.0015,
        "total_cpu_s": 0.0025,
        "elastic": False,
        "backend": "piqp",
        "failed": False,
    }


def solve_stats(
    t_ms: int, layer: str, role: str, names: list[str], statistics: dict[str, Any]
) -> SolveStats:
    return SolveStats(t_ms=t_ms, layer=layer, role=role, aircraft=tuple(names), **statistics)


METRICS = RunMetrics(
    simulated_s=120.0,
    max_intrusion_m=0.0,
    intrusions=(),
    min_separation_m=10234.5,
    los_events=(SeparationLoss(("AC1", "AC2"), 60.0, 65.5, 9000.25),),
    aircraft=(AircraftMetrics("AC1", 4e4, 12.5, None, 812.5),),
    compute=Compute(
        0.5,
        (
            LayerCompute(
                "rough", "global", 30.0, 4, 4, 12, 0.5, 0.125, 0.25, 1, 0, 0.008, 0.4, 0.1, 0.2
            ),
        ),
        0.4,
    ),
    interrupted=False,
)


def write_run(
    path: Path,
    scenario: Scenario,
    steps: int,
    *,
    arrive_at: int | None = None,
    metrics: bool = True,
    close: bool = True,
) -> LogWriter:
    """A bi-level run of ``steps`` plant steps with random states; AC1 leaves at step
    ``arrive_at``. Deterministic: the generator is seeded."""
    rng = np.random.default_rng(7)
    log = LogWriter(path, scenario, "blc", None, LAYERS)
    for k in range(steps):
        t = k * STEP_MS
        names = NAMES if arrive_at is None or k < arrive_at else NAMES[1:]
        n = len(names)
        if t % 30_000 == 0:
            log.plan(
                t,
                "rough",
                "global",
                names,
                rng.normal(size=(n, 5, 4)),
                rng.normal(size=(n, 4, 2)),
                30_000,
            )
            log.solve(solve_stats(t, "rough", "global", names, stats(k)))
            times = np.array([t + 30_000, t + 60_000], dtype=np.int64)
            log.setpoints(t, names, times, rng.normal(size=(n, 2, 2)) * 1e4, 2000.0)
        if t % 10_000 == 0:
            for name in names:
                states = rng.normal(size=(1, 7, 4))
                log.plan(t, "detailed", "local", [name], states, rng.normal(size=(1, 6, 2)), 10_000)
                log.solve(solve_stats(t, "detailed", "local", [name], stats(k)))
        if arrive_at is not None and k == arrive_at:
            log.event(t, EventKind.ARRIVAL, {"aircraft": "AC1", "distance_m": 4999.5})
        log.plant(t, names, rng.normal(size=(n, 4)) * 1e4, rng.normal(size=(n, 2)))
    if metrics:
        log.metrics(METRICS)
    if close:
        log.close()
    return log


def messages(path: Path) -> Iterator[tuple[str, Schema, Message]]:
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    for record in StreamReader(str(path)).records:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels[record.channel_id]
            yield channel.topic, schemas[channel.schema_id], record


# ---------------------------------------------------------------------------- round trips


def test_round_trip_of_every_topic(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    plant_x = np.array([[1.5, -2.25, 200.0, math.pi / 3], [4e4, 1e-300, 199.9, -1.0]])
    plant_u = np.array([[0.0, 0.001], [-0.5, -0.0087]])
    plan_x = np.arange(2 * 5 * 4, dtype=np.float64).reshape(2, 5, 4) / 7
    plan_x[1, 4, 2] = np.nan
    plan_u = np.arange(2 * 4 * 2, dtype=np.float64).reshape(2, 4, 2) / 3
    sp_times = np.array([30_000, 60_000], dtype=np.int64)
    sp_pos = np.array([[[6e3, 1e2], [1.2e4, 3e2]], [[3.4e4, -1e2], [2.8e4, -3e2]]])
    failed = {**stats(0), "status": "max_iterations", "objective": math.inf, "failed": True}
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        log.plan(0, "rough", "global", NAMES, plan_x, plan_u, 30_000)
        log.setpoints(0, NAMES, sp_times, sp_pos, 2000.0)
        log.solve(solve_stats(0, "rough", "global", NAMES, failed))
        log.event(0, EventKind.SOLVER_FAILURE, {"layer": "rough", "status": "max_iterations"})
        log.plant(0, NAMES, plant_x, plant_u)
        log.plant(5_000, NAMES, plant_x + 1, plant_u * 2)
        log.metrics(METRICS)
    run = read_log(path)

    assert isinstance(run, LoggedRun) and run.complete
    assert (run.source, run.path) == (SOURCE, "tests/io/log_test.atc")
    assert (run.controller, run.derived_from, run.layers) == ("blc", None, LAYERS)
    assert run.model == json.loads(json.dumps(scenario_to_json(scenario)))
    assert run.model["forbidden"][0] == {
        "name": "hill",
        "center": {"x": 20_000.0, "y": 15_000.0},
        "radius_m": 5000.0,
    }
    assert [c["kind"] for c in run.model["controllers"]] == ["bilevel", "single"]
    assert run.names == NAMES
    assert run.plant_times_ms.dtype == np.int64
    assert run.plant_times_ms.tolist() == [0, 5_000]
    np.testing.assert_array_equal(run.states, np.stack([plant_x, plant_x + 1]))
    np.testing.assert_array_equal(run.inputs, np.stack([plant_u, plant_u * 2]))

    (plan,) = run.plans
    assert (plan.t_ms, plan.layer, plan.role, plan.names, plan.period_ms) == (
        0,
        "rough",
        "global",
        tuple(NAMES),
        30_000,
    )
    np.testing.assert_array_equal(plan.states, plan_x)  # NaN where NaN was
    np.testing.assert_array_equal(plan.inputs, plan_u)

    (sp,) = run.setpoints
    assert (sp.t_ms, sp.names, sp.times_ms, sp.radius_m) == (
        0,
        tuple(NAMES),
        (30_000, 60_000),
        2000.0,
    )
    np.testing.assert_array_equal(sp.positions, sp_pos)

    (solve,) = run.solves
    assert math.isnan(solve.objective)  # inf was written as null
    assert solve == dataclasses.replace(
        solve_stats(0, "rough", "global", NAMES, failed), objective=solve.objective
    )
    assert run.events == [
        Event(0, "solver_failure", {"layer": "rough", "status": "max_iterations"})
    ]
    assert run.metrics == METRICS


def test_numpy_values_in_documents_are_plain_json(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    with LogWriter(path, scenario, "sl-rc", "blc", LAYERS[:1]) as log:
        log.solve(
            solve_stats(0, "rough", "single", ["AC1"], {**stats(1), "iterations": np.int64(4)})
        )
        log.event(
            0, EventKind.INTRUSION, {"depth_m": np.float64(12.5), "where": np.array([1.0, np.nan])}
        )
        log.metrics(
            dataclasses.replace(
                METRICS, min_separation_m=np.float64(np.nan), simulated_s=np.float64(85.0)
            )
        )
    run = read_log(path)
    assert run.derived_from == "blc"
    assert run.solves[0].iterations == 4
    assert run.events[0].data == {"depth_m": 12.5, "where": [1.0, None]}
    assert run.metrics == dataclasses.replace(METRICS, min_separation_m=None, simulated_s=85.0)
    assert type(run.metrics.simulated_s) is float


def test_non_finite_numbers_are_written_as_null(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    states = np.array([[np.inf, -np.inf, np.nan, 0.5], [1.0, 2.0, 3.0, 4.0]])
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        log.plant(0, NAMES, states, np.zeros((2, 2)))
    raw = next(m.data for topic, _, m in messages(path) if topic == "/atcctl/plant")
    assert json.loads(raw)["states"][0] == [None, None, None, 0.5]
    assert b"NaN" not in raw and b"Infinity" not in raw
    run = read_log(path)
    assert np.isnan(run.states[0, 0, :3]).all() and run.states[0, 0, 3] == 0.5


def test_aircraft_that_leave_have_nan_rows_after(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, scenario, 10, arrive_at=6)
    run = read_log(path)
    assert run.names == NAMES
    assert run.states.shape == (10, 2, 4) and run.inputs.shape == (10, 2, 2)
    assert np.isfinite(run.states[:6]).all() and np.isfinite(run.inputs[:6]).all()
    assert np.isnan(run.states[6:, 0]).all() and np.isnan(run.inputs[6:, 0]).all()
    assert np.isfinite(run.states[6:, 1]).all()
    assert [e.kind for e in run.events] == ["arrival"]


def test_a_step_with_no_aircraft_left(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        log.plant(0, NAMES, np.ones((2, 4)), np.zeros((2, 2)))
        log.plant(5_000, [], np.zeros((0, 4)), np.zeros((0, 2)))
    run = read_log(path)
    assert run.states.shape == (2, 2, 4)
    assert np.isnan(run.states[1]).all()


# ---------------------------------------------------------------------------- killed runs


def test_metrics_are_none_when_absent(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, scenario, 4, metrics=False)
    run = read_log(path)
    assert run.complete and run.metrics is None


def test_a_writer_that_was_never_closed(tmp_path: Path, scenario: Scenario) -> None:
    """The process is killed: the file holds what the writer flushed, without a footer."""
    path = tmp_path / "run.mcap"
    log = write_run(path, scenario, 5, metrics=False, close=False)  # t = 0 … 20 s
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(path.read_bytes())
    log.close()

    run = read_log(killed)
    assert not run.complete
    assert (run.source, run.controller, run.names) == (SOURCE, "blc", NAMES)
    # A scene update closes a chunk: everything up to the one at 20 s is on disk.
    assert run.plant_times_ms.tolist() == [0, 5_000, 10_000, 15_000, 20_000]
    full = read_log(path)
    np.testing.assert_array_equal(run.states, full.states)
    assert run.plans == full.plans and run.solves == full.solves


def record_starts(data: bytes, opcodes: set[int]) -> list[int]:
    """Offsets of the top-level records with these opcodes (MCAP: opcode u8, length u64)."""
    starts, pos = [], 8
    while pos + 9 <= len(data) - 8:
        if data[pos] in opcodes:
            starts.append(pos)
        pos += 9 + int.from_bytes(data[pos + 1 : pos + 9], "little")
    return starts


def test_truncation_at_any_offset_reads_the_complete_prefix(
    tmp_path: Path, scenario: Scenario
) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, scenario, 40, arrive_at=25)
    data = path.read_bytes()
    full = read_log(path)
    assert full.complete
    chunks = record_starts(data, {0x06})  # Chunk
    data_end = record_starts(data, {0x0F})  # DataEnd: the summary follows
    assert len(chunks) > 10
    lengths = [int.from_bytes(data[start + 1 : start + 9], "little") for start in chunks]
    assert max(lengths) < CHUNK_SIZE + 4096  # small chunks: a kill loses little
    # Cuts inside the header, around every chunk's start (in its opcode and length too), in
    # the summary and the footer, and evenly through the rest.
    offsets = {*range(0, 40), *range(len(data) - 40, len(data)), *range(0, len(data), 997)}
    for start in chunks + data_end:
        offsets |= {start - 1, start, start + 1, start + 9, start + 30}
    cut = tmp_path / "cut.mcap"
    seen_lengths = set()
    for offset in sorted(offsets):
        cut.write_bytes(data[:offset])
        run = read_log(cut)  # never raises
        assert not run.complete, offset
        t = len(run.plant_times_ms)
        seen_lengths.add(t)
        if not run.source:  # cut before the end of the first chunk, which holds /atcctl/run
            assert (t, run.names, run.model, run.metrics) == (0, [], {}, None)
            continue
        assert (run.path, run.model, run.names) == (full.path, full.model, NAMES)
        np.testing.assert_array_equal(run.plant_times_ms, full.plant_times_ms[:t])
        np.testing.assert_array_equal(run.states, full.states[:t])
        np.testing.assert_array_equal(run.inputs, full.inputs[:t])
        assert run.solves == full.solves[: len(run.solves)]
        assert run.plans == full.plans[: len(run.plans)]
        assert run.events == full.events[: len(run.events)]
        assert run.metrics in (None, full.metrics)
    assert len(seen_lengths) > 10  # the cuts landed in many chunks
    # The last cut, one byte short of the closing magic, still has every chunk.
    assert run.metrics == full.metrics and len(run.plant_times_ms) == len(full.plant_times_ms)


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("scenario {}\n")
    with pytest.raises(LogError, match="not an MCAP file"):
        read_log(path)


# ---------------------------------------------------------------------------- Foxglove


def _type_ok(expected: str, value: Any) -> bool:
    checks: dict[str, Any] = {
        "object": lambda v: isinstance(v, dict),
        "array": lambda v: isinstance(v, list),
        "string": lambda v: isinstance(v, str),
        "boolean": lambda v: isinstance(v, bool),
        "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
        "null": lambda v: v is None,
    }
    return bool(checks[expected](value))


def check_by_hand(schema: dict[str, Any], value: Any, where: str = "$") -> None:
    """The part of JSON Schema the log's schemas use, for when jsonschema is not installed."""
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        assert any(_type_ok(t, value) for t in types), f"{where}: {value!r} is not {types}"
    if "enum" in schema:
        assert value in schema["enum"], f"{where}: {value!r} not in {schema['enum']}"
    if "const" in schema:
        assert value == schema["const"], where
    if isinstance(value, dict):
        for key in schema.get("required", []):
            assert key in value, f"{where}: missing {key!r}"
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                check_by_hand(sub, value[key], f"{where}.{key}")
        if schema.get("additionalProperties") is False:
            extra = set(value) - set(schema.get("properties", {}))
            assert not extra, f"{where}: unexpected {extra}"
    if isinstance(value, list):
        assert schema.get("minItems", 0) <= len(value) <= schema.get("maxItems", len(value))
        for i, item in enumerate(value):
            check_by_hand(schema.get("items", {}), item, f"{where}[{i}]")


def validator(schema: dict[str, Any]) -> Any:
    """A validating function: jsonschema's when it is installed, with the check by hand."""
    try:
        jsonschema = importlib.import_module("jsonschema")
    except ImportError:
        return lambda value: check_by_hand(schema, value)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    full = cls(schema)

    def check(value: Any) -> None:
        check_by_hand(schema, value)
        full.validate(value)

    return check


def test_every_message_matches_its_topic_schema(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, scenario, 30, arrive_at=20)
    validators: dict[str, Any] = {}
    for topic, schema, message in messages(path):
        if topic not in validators:
            assert schema.encoding == "jsonschema"
            assert (schema.name, json.loads(schema.data)) == topic_schema(topic)
            validators[topic] = validator(json.loads(schema.data))
        validators[topic](json.loads(message.data))
    assert set(validators) == set(TOPICS)


def test_a_reactive_plan_s_commands_and_mvp_s_events_round_trip(
    tmp_path: Path, scenario: Scenario
) -> None:
    """A reactive controller's plan carries the heading and speed it tracks (optional in the
    schema: the other plans have none), and MVP's conflict and resume events."""
    path = tmp_path / "run.mcap"
    states = np.arange(2 * 2 * 4, dtype=np.float64).reshape(2, 2, 4)
    inputs = np.array([[[0.0, 0.0087]], [[-0.1, -0.0087]]])
    commands = np.array([[1.5, 200.0], [-1.6, np.nan]])
    conflict = {"pair": NAMES, "tcpa_s": 323.0, "dcpa_m": 0.0, "tlos_s": 299.85}
    with LogWriter(path, scenario, "mvp", "blc", LAYERS) as log:
        log.plan(0, "mvp", "single", NAMES, states, inputs, 1000, 0, commands)
        log.plan(1000, "mvp", "single", NAMES, states, inputs, 1000)
        log.event(0, EventKind.CONFLICT, conflict)
        log.event(1000, EventKind.RESUME, {"aircraft": "AC1"})
        log.plant(0, NAMES, states[:, 0], inputs[:, 0])
    run = read_log(path)
    with_commands, without = run.plans
    assert with_commands.commands is not None and without.commands is None
    np.testing.assert_array_equal(with_commands.commands, commands)  # NaN where NaN was
    assert "commands" not in without.to_json()
    assert [(e.kind, dict(e.data)) for e in run.events] == [
        ("conflict", conflict),
        ("resume", {"aircraft": "AC1"}),
    ]
    for topic, schema, message in messages(path):
        if topic == "/atcctl/plan":
            validator(json.loads(schema.data))(json.loads(message.data))


def test_scene_shows_areas_aircraft_plans_and_setpoints(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    write_run(path, scenario, 30, arrive_at=20)  # t = 0 … 145 s
    scenes = [
        (m.log_time, json.loads(m.data)) for t, _, m in messages(path) if t == "/foxglove/scene"
    ]
    times_ms = [ns // 1_000_000 for ns, _ in scenes]
    assert times_ms == [*range(0, 145_000, SCENE_PERIOD_MS), 145_000]  # and once at the end
    for ns, scene in scenes:
        assert scene["deletions"] == [
            {"timestamp": scene["deletions"][0]["timestamp"], "type": 1, "id": ""}
        ]
        assert all(
            e["timestamp"]["sec"] * 10**9 + e["timestamp"]["nsec"] == ns for e in scene["entities"]
        )
    first = {e["id"]: e for e in scenes[0][1]["entities"]}
    assert {"forbidden/hill", "aircraft/AC1", "aircraft/AC2", "plan/rough/AC1"} <= set(first)
    assert {"plan/detailed/AC2", "setpoints/AC1", "destination/AC1"} <= set(first)
    hill = first["forbidden/hill"]["cylinders"][0]
    assert hill["pose"]["position"] == {"x": 20.0, "y": 15.0, "z": 0.0}  # km
    assert (hill["size"]["x"], hill["size"]["y"]) == (10.0, 10.0)
    assert first["aircraft/AC1"]["texts"][0]["text"] == "AC1"
    assert len(first["setpoints/AC1"]["cylinders"]) == 2  # one disc per setpoint
    last = {e["id"] for e in scenes[-1][1]["entities"]}
    assert "aircraft/AC2" in last and not any(
        i.endswith("/AC1") and "destination" not in i for i in last
    )
    assert "trail/AC2" in last


def test_scene_text_is_the_encoding_of_its_document(tmp_path: Path, scenario: Scenario) -> None:
    """The scene is composed from cached entity texts: each message must be exactly what
    json.dumps gives for the document it holds (over trail thinning, plans that change or are
    not drawn, setpoints with NaN, an aircraft that leaves)."""
    path = tmp_path / "run.mcap"
    steps = 300  # 150 scene updates: the trails are thinned past 128 points
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        for k in range(steps):
            t = k * STEP_MS
            names = NAMES if k < 200 else NAMES[1:]
            n = len(names)
            states = np.array(
                [[1e3 * k + 17.3, -2e3 * i + 0.1 * k, 200.0, 0.01 * k] for i in range(n)]
            )
            if t % 30_000 == 0:
                plan = np.full((n, 5, 4), 1234.5 + k)
                if k % 12 == 6:  # every other plan, the last one too
                    plan[:, 1:] = np.nan  # one finite point: the plan is not drawn
                log.plan(t, "rough", "global", names, plan, np.zeros((n, 4, 2)), 30_000)
                positions = np.full((n, 2, 2), 5e3 + k)
                positions[:, 0] = np.nan
                log.setpoints(t, names, np.array([t, t + 30_000], dtype=np.int64), positions, 2e3)
            log.plant(t, names, states, np.zeros((n, 2)))
    scenes = [m.data for t, _, m in messages(path) if t == "/foxglove/scene"]
    assert len(scenes) == steps // 2 + 1
    for data in scenes:
        assert (
            json.dumps(
                json.loads(data), allow_nan=False, ensure_ascii=False, separators=(",", ":")
            ).encode()
            == data
        )
    last = {e["id"]: e for e in json.loads(scenes[-1])["entities"]}
    assert 64 < len(last["trail/AC2"]["lines"][0]["points"]) < 128  # 150 samples, thinned once
    assert "plan/rough/AC2" not in last  # its last plan had one finite point


def test_arrow_points_along_the_heading(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    east, north = [0.0, 0.0, 200.0, math.pi / 2], [1000.0, 2000.0, 200.0, 0.0]
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        log.plant(0, NAMES, np.array([east, north]), np.zeros((2, 2)))
    scene = next(json.loads(m.data) for t, _, m in messages(path) if t == "/foxglove/scene")
    arrows = {e["id"]: e["arrows"][0]["pose"] for e in scene["entities"] if e["arrows"]}
    q_east, q_north = arrows["aircraft/AC1"]["orientation"], arrows["aircraft/AC2"]["orientation"]
    assert q_east["z"] == pytest.approx(0.0) and q_east["w"] == pytest.approx(1.0)  # yaw 0: +x
    assert q_north["z"] == pytest.approx(math.sqrt(0.5))  # yaw 90°: +y
    assert arrows["aircraft/AC2"]["position"] == {"x": 1.0, "y": 2.0, "z": 0.0}


# ---------------------------------------------------------------------------- the writer


def test_identical_calls_give_identical_bytes(tmp_path: Path, scenario: Scenario) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_run(a, scenario, 40, arrive_at=25)
    write_run(b, scenario, 40, arrive_at=25)
    assert a.read_bytes() == b.read_bytes()


def test_close_is_idempotent_and_writing_after_it_fails(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    log = write_run(path, scenario, 2)
    log.close()
    assert read_log(path).complete
    with pytest.raises(ValueError, match="closed"):
        log.event(5_000, EventKind.INTERRUPTED, {})


def test_a_context_manager_closes_on_error(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "run.mcap"
    with pytest.raises(KeyboardInterrupt), LogWriter(path, scenario, "blc", None, LAYERS) as log:
        log.plant(0, NAMES, np.zeros((2, 4)), np.zeros((2, 2)))
        raise KeyboardInterrupt
    run = read_log(path)
    assert run.complete and run.plant_times_ms.tolist() == [0]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda log: log.plant(0, NAMES, np.zeros((3, 4)), np.zeros((2, 2))), r"shape \(2, 4\)"),
        (lambda log: log.plant(-5, NAMES, np.zeros((2, 4)), np.zeros((2, 2))), "ms ≥ 0"),
        (lambda log: log.plant(2.5, NAMES, np.zeros((2, 4)), np.zeros((2, 2))), "integer ms"),
        (
            lambda log: log.plan(
                0, "rough", "global", NAMES, np.zeros((2, 5, 4)), np.zeros((2, 5, 2)), 1
            ),
            r"shape \(2, 4, 2\)",
        ),
        (
            lambda log: log.setpoints(0, NAMES, np.array([1.5]), np.zeros((2, 1, 2)), 1.0),
            "integer ms",
        ),
        (lambda log: log.solve(solve_stats(-1, "rough", "global", NAMES, stats(0))), "ms ≥ 0"),
    ],
)
def test_bad_arguments_say_what_was_expected(
    tmp_path: Path, scenario: Scenario, call: Any, message: str
) -> None:
    with (
        LogWriter(tmp_path / "run.mcap", scenario, "blc", None, LAYERS) as log,
        pytest.raises(ValueError, match=message),
    ):
        call(log)


def test_unloggable_values_are_refused(tmp_path: Path, scenario: Scenario) -> None:
    with (
        LogWriter(tmp_path / "run.mcap", scenario, "blc", None, LAYERS) as log,
        pytest.raises(TypeError, match="cannot log a set"),
    ):
        log.event(0, EventKind.ARRIVAL, {"aircraft": {"AC1"}})


def test_an_mcap_file_that_is_not_a_run_log(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/chatter", "json", 0)
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()  # type: ignore[no-untyped-call]
    with pytest.raises(LogError, match="not an atcctl run log"):
        read_log(path)


# ---------------------------------------------------------------------------- logs from elsewhere


def spoofed(path: Path, scenario: Scenario, messages: list[tuple[str, bytes]]) -> None:
    """A log whose messages are these (topic, data) after a proper run record; topics that are
    not atcctl's get channels of their own, with binary data."""
    with LogWriter(path, scenario, "blc", None, LAYERS) as log:
        writer = log._writer  # the same MCAP writer: the messages land among atcctl's
        channels = dict(log._channels)
        for topic, data in messages:
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, "cdr", 0)
            writer.add_message(channels[topic], 5_000_000_000, data, 5_000_000_000)


def test_a_foreign_binary_topic_is_skipped(tmp_path: Path, scenario: Scenario) -> None:
    path = tmp_path / "camera.mcap"
    spoofed(path, scenario, [("/camera/image", bytes(range(256)) * 4)])
    run = read_log(path)
    assert run.complete and run.controller == "blc"


@pytest.mark.parametrize(
    ("topic", "document", "message"),
    [
        (
            "/atcctl/plant",
            {"t_ms": 5000, "states": [[0, 0, 200, 0]], "inputs": [[0, 0]]},
            r"message \d+ on /atcctl/plant \(t = 5000 ms\): an /atcctl/plant message: no field "
            "'names'",
        ),
        (
            "/atcctl/plant",
            {"t_ms": 5000, "names": ["AC1"], "states": [[0, 0, 200]], "inputs": [[0, 0]]},
            r"field 'states' should be numbers of shape \(1, 4\)",
        ),
        ("/atcctl/solve", [1, 2], "an /atcctl/solve message: expected an object, found list"),
        ("/atcctl/event", {"t_ms": 1, "kind": 3, "data": {}}, "field 'kind' should be a string"),
        ("/atcctl/metrics", {"simulated_s": 1.0}, "the /atcctl/metrics message: no field"),
    ],
)
def test_a_record_that_is_not_its_topics_is_named(
    tmp_path: Path, scenario: Scenario, topic: str, document: Any, message: str
) -> None:
    path = tmp_path / "spoofed.mcap"
    spoofed(path, scenario, [(topic, json.dumps(document).encode())])
    with pytest.raises(LogError, match=message):
        read_log(path)


def only_a_run_message(path: Path, document: Any) -> None:
    """An MCAP file whose one message is ``document`` on /atcctl/run."""
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/atcctl/run", "json", 0)
        writer.add_message(channel, 0, json.dumps(document).encode(), 0)
        writer.finish()  # type: ignore[no-untyped-call]


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ([1, 2, 3], "the /atcctl/run message: expected an object, found list"),
        ({"format": "atcctl-log", "version": 1}, "run message: no field 'derived_from'"),
        ({"format": "other", "version": 1}, "field 'format' should be 'atcctl-log'"),
    ],
)
def test_a_run_record_that_is_not_one_is_named(tmp_path: Path, document: Any, message: str) -> None:
    path = tmp_path / "run.mcap"
    only_a_run_message(path, document)
    with pytest.raises(LogError, match=message):
        read_log(path)


def test_a_model_without_what_the_readers_take_is_named(tmp_path: Path, scenario: Scenario) -> None:
    """report and plot read the aircraft's starts and destinations, the areas and δ from the
    logged model: a model without them is named, not a KeyError in a picture."""
    good = tmp_path / "good.mcap"
    write_run(good, scenario, 2)
    header = next(json.loads(m.data) for t, _, m in messages(good) if t == "/atcctl/run")
    del header["model"]["aircraft"][1]["destination"]
    path = tmp_path / "bad.mcap"
    only_a_run_message(path, header)
    with pytest.raises(LogError, match="model: aircraft AC2: no field 'destination'"):
        read_log(path)
