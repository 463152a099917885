"""The run log: one MCAP file per run, JSON messages with a JSON schema per topic.

Topics (fields and units in docs/LOG.md):

    /atcctl/run        once, first: format version, controller, layers, scenario source and model
    /atcctl/plant      every plant step: the states of the aircraft present and the inputs applied
    /atcctl/plan       every plan of every layer (the predicted trajectory and its inputs)
    /atcctl/setpoints  every setpoint update of a bi-level controller
    /atcctl/solve      every solve's statistics
    /atcctl/event      loss of separation, intrusion, arrival, solver failure, interruption, …
    /atcctl/metrics    once, last: the final metrics document
    /foxglove/scene    foxglove.SceneUpdate, at most every 10 s of simulated time, so that the
                       file opens in Foxglove as a picture (coordinates in km there)

Log and publish times are nanoseconds of *simulated* time, so the same calls always give the
same bytes. Chunks are small and each is flushed to the file as soon as it is complete, and a
chunk is also closed at every scene update: a killed run loses at most the last chunk, and
:func:`read_log` reads such a file (no footer, a partial last record) up to its last complete
chunk.

Floats are written finite: NaN and ±inf become ``null``. In the arrays of the plant, plan and
setpoint topics and in the numeric solver statistics, ``null`` reads back as NaN; in events
and metrics it stays ``None`` (there it usually means "none", e.g. no arrival time).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from functools import partial
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import IO, Any, Final

import numpy as np
from mcap.records import Channel, Footer, Message
from mcap.stream_reader import StreamReader
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from numpy.typing import NDArray

from atcctl import __version__
from atcctl.model.scenario import Aircraft, BiLevel, ForbiddenArea, Scenario

__all__ = [
    "CHUNK_SIZE",
    "FORMAT_VERSION",
    "SCENE_PERIOD_MS",
    "TOPICS",
    "LogError",
    "LogWriter",
    "LoggedRun",
    "read_log",
    "scenario_to_json",
    "topic_schema",
]

FORMAT_VERSION: Final = 1
CHUNK_SIZE: Final = 32 * 1024  # bytes of uncompressed records per chunk
SCENE_PERIOD_MS: Final = 10_000  # at most one scene update per 10 s of simulated time

TOPIC_RUN: Final = "/atcctl/run"
TOPIC_PLANT: Final = "/atcctl/plant"
TOPIC_PLAN: Final = "/atcctl/plan"
TOPIC_SETPOINTS: Final = "/atcctl/setpoints"
TOPIC_SOLVE: Final = "/atcctl/solve"
TOPIC_EVENT: Final = "/atcctl/event"
TOPIC_METRICS: Final = "/atcctl/metrics"
TOPIC_SCENE: Final = "/foxglove/scene"
TOPICS: Final = (
    TOPIC_RUN,
    TOPIC_PLANT,
    TOPIC_PLAN,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_SCENE,
)

_MAGIC: Final = b"\x89MCAP0\r\n"
_NS_PER_MS: Final = 1_000_000
_SOLVE_KEYS: Final = ("t_ms", "layer", "role", "aircraft")
# Solver statistics that are floats: their nulls read back as NaN.
_SOLVE_FLOATS: Final = (
    "objective",
    "violation",
    "kkt",
    "build_time_s",
    "solve_time_s",
    "total_time_s",
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class LogError(Exception):
    """A file that is not an atcctl run log, or one this version cannot read."""


# --------------------------------------------------------------------------------------------
# JSON values


def _json_array(values: NDArray[Any]) -> Any:
    """A float array as nested lists, with non-finite entries as None."""
    a = np.asarray(values, dtype=np.float64)
    if np.isfinite(a).all():
        return a.tolist()  # the same Python floats, without the object array
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def _jsonable(value: Any) -> Any:
    """``value`` as plain JSON data: non-finite floats become None, numpy values Python ones."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, Enum):
        return _jsonable(value.value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            return _json_array(value)
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"log documents need str keys, found {type(k).__name__} {k!r}")
            out[k] = _jsonable(v)
        return out
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    raise TypeError(
        f"cannot log a {type(value).__name__}: expected JSON data "
        "(None, bool, int, float, str, lists, str-keyed mappings or numpy arrays)"
    )


# What json.dumps(allow_nan=False, ensure_ascii=False, separators=(",", ":")) builds on each
# call; made once, as it is stateless.
_ENCODER: Final = json.JSONEncoder(allow_nan=False, ensure_ascii=False, separators=(",", ":"))


def _json_text(value: Any) -> str:
    return _ENCODER.encode(value)


def _encode(document: Mapping[str, Any]) -> bytes:
    return _json_text(document).encode()


# --------------------------------------------------------------------------------------------
# The compiled model as JSON


def _model_value(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # Spans and back-references are compare=False: they are not part of the model's value.
        return {
            f.name: _model_value(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.compare
        }
    if isinstance(value, tuple | list):
        return [_model_value(v) for v in value]
    return _jsonable(value)


def scenario_to_json(scenario: Scenario) -> dict[str, Any]:
    """The compiled model as JSON: field names as in ``atcctl.model.scenario``, SI units, times
    in ms, positions as ``{"x", "y"}`` in m, ranges as ``{"low", "high"}``; controllers carry
    ``"kind": "single" | "bilevel"``."""
    settings = _model_value(scenario.settings)
    settings["duration_cap_ms"] = scenario.settings.duration_cap_ms
    controllers = []
    for c in scenario.controllers:
        kind = "bilevel" if isinstance(c, BiLevel) else "single"
        controllers.append({"kind": kind, **_model_value(c)})
    return {
        "path": scenario.path,
        "settings": settings,
        "aircraft": _model_value(scenario.aircraft),
        "forbidden": _model_value(scenario.forbidden),
        "layers": _model_value(scenario.layers),
        "controllers": controllers,
    }


# --------------------------------------------------------------------------------------------
# Schemas. Built on each call: no mutable module-level state.


def _obj(properties: Mapping[str, Any], *, extra: bool = False) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": dict(properties),
        "required": list(properties),
        "additionalProperties": extra,
    }


def _arr(items: Any, length: int | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "array", "items": items}
    if length is not None:
        out["minItems"] = out["maxItems"] = length
    return out


def _num(description: str) -> dict[str, Any]:
    return {"type": ["number", "null"], "description": description}


def _int(description: str) -> dict[str, Any]:
    return {"type": "integer", "description": description}


def _str(description: str) -> dict[str, Any]:
    return {"type": "string", "description": description}


def _names() -> dict[str, Any]:
    return {**_arr({"type": "string"}), "description": "aircraft names, in array order"}


def _state() -> dict[str, Any]:
    return _arr(_num("x m, y m, v m/s, heading rad clockwise from north"), 4)


def _input() -> dict[str, Any]:
    return _arr(_num("α m/s², β rad/s"), 2)


def _atcctl_schema(title: str, description: str, properties: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        **_obj(properties),
    }


def _run_schema() -> dict[str, Any]:
    layer = _obj(
        {
            "layer": _str("layer name"),
            "role": {"enum": ["global", "local", "single"]},
            "period_ms": _int("sampling period, ms"),
            "horizon": _int("prediction horizon, steps"),
        },
        extra=True,
    )
    return _atcctl_schema(
        "atcctl.Run",
        "What ran: written once, first.",
        {
            "format": {"const": "atcctl-log"},
            "version": _int("log format version"),
            "atcctl": _str("atcctl version that wrote the log"),
            "controller": _str("controller name"),
            "derived_from": {"type": ["string", "null"], "description": "bi-level controller"},
            "layers": _arr(layer),
            "path": _str("the scenario file's path as given"),
            "source": _str("the scenario source text"),
            "overrides": _arr(
                _obj(
                    {
                        "name": _str("block"),
                        "keys": _arr(_str("setting")),
                        "value": _str("value as written"),
                    }
                ),
            ),
            "model": {"type": "object", "description": "the compiled model, SI units, ms"},
        },
    )


def _plant_schema() -> dict[str, Any]:
    return _atcctl_schema(
        "atcctl.Plant",
        "One plant step: the aircraft present, their states and the inputs held from t on.",
        {
            "t_ms": _int("simulated time, ms"),
            "names": _names(),
            "states": _arr(_state()),
            "inputs": _arr(_input()),
        },
    )


def _plan_schema() -> dict[str, Any]:
    return _atcctl_schema(
        "atcctl.Plan",
        "One layer's plan: predicted states at t + k·period_ms, k = 0…N, and inputs k = 0…N-1.",
        {
            "t_ms": _int("simulated time of the solve, ms"),
            "layer": _str("layer name"),
            "role": {"enum": ["global", "local", "single"]},
            "period_ms": _int("the layer's period, ms"),
            "names": _names(),
            "states": _arr(_arr(_state())),
            "inputs": _arr(_arr(_input())),
        },
    )


def _setpoints_schema() -> dict[str, Any]:
    return _atcctl_schema(
        "atcctl.Setpoints",
        "The setpoints handed to the local layer: circles of radius_m around positions.",
        {
            "t_ms": _int("simulated time, ms"),
            "names": _names(),
            "times_ms": _arr(_int("setpoint time, ms")),
            "positions": _arr(_arr(_arr(_num("x, y m"), 2))),
            "radius_m": _num("setpoint radius, m"),
        },
    )


def _solve_schema() -> dict[str, Any]:
    properties = {
        "t_ms": _int("simulated time of the solve, ms"),
        "layer": _str("layer name"),
        "role": {"enum": ["global", "local", "single"]},
        "aircraft": _names(),
        "status": _str("solver status"),
        "iterations": _int("SQP iterations"),
        "objective": _num("objective value"),
        "violation": _num("constraint violation"),
        "kkt": _num("KKT residual"),
        "build_time_s": _num("wall time building the QPs, s"),
        "solve_time_s": _num("wall time in the QP backend, s"),
        "total_time_s": _num("wall time of the solve, s"),
        "elastic": {"type": ["boolean", "integer"], "description": "elastic mode used"},
        "backend": {"type": ["string", "null"], "description": "QP backend"},
        "failed": {"type": "boolean", "description": "the solve failed"},
    }
    schema = _atcctl_schema("atcctl.Solve", "One solve's statistics.", properties)
    schema["required"] = list(_SOLVE_KEYS)
    schema["additionalProperties"] = True
    return schema


def _event_schema() -> dict[str, Any]:
    return _atcctl_schema(
        "atcctl.Event",
        "Something that happened: loss_of_separation, intrusion, arrival, solver_failure, …",
        {
            "t_ms": _int("simulated time, ms"),
            "kind": _str("event kind"),
            "data": {"type": "object", "description": "kind-specific fields"},
        },
    )


def _metrics_schema() -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "atcctl.Metrics",
        "description": "The final metrics document, written once at the end of the run.",
        "type": "object",
    }


def _scene_schema() -> dict[str, Any]:
    """foxglove.SceneUpdate, reduced to the fields written here (all of which Foxglove's
    schema requires); the primitive kinds not used are arrays that stay empty."""
    number = {"type": "number"}
    vec3 = _obj({"x": number, "y": number, "z": number})
    quat = _obj({"x": number, "y": number, "z": number, "w": number})
    pose = _obj({"position": vec3, "orientation": quat})
    color = _obj({"r": number, "g": number, "b": number, "a": number})
    nonneg = {"type": "integer", "minimum": 0}
    time = _obj({"sec": nonneg, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}})
    duration = _obj({"sec": {"type": "integer"}, "nsec": time["properties"]["nsec"]})
    arrow = _obj(
        {
            "pose": pose,
            "shaft_length": number,
            "shaft_diameter": number,
            "head_length": number,
            "head_diameter": number,
            "color": color,
        }
    )
    sphere = _obj({"pose": pose, "size": vec3, "color": color})
    cylinder = _obj(
        {"pose": pose, "size": vec3, "bottom_scale": number, "top_scale": number, "color": color}
    )
    line = _obj(
        {
            "type": {"enum": [0, 1, 2], "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
            "pose": pose,
            "thickness": number,
            "scale_invariant": {"type": "boolean"},
            "points": _arr(vec3),
            "color": color,
            "colors": _arr(color),
            "indices": _arr(nonneg),
        }
    )
    text = _obj(
        {
            "pose": pose,
            "billboard": {"type": "boolean"},
            "font_size": number,
            "scale_invariant": {"type": "boolean"},
            "color": color,
            "text": {"type": "string"},
        }
    )
    unused = _arr({"type": "object"}, 0)
    entity = _obj(
        {
            "timestamp": time,
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": duration,
            "frame_locked": {"type": "boolean"},
            "metadata": _arr(_obj({"key": {"type": "string"}, "value": {"type": "string"}})),
            "arrows": _arr(arrow),
            "cubes": unused,
            "spheres": _arr(sphere),
            "cylinders": _arr(cylinder),
            "lines": _arr(line),
            "triangles": unused,
            "texts": _arr(text),
            "models": unused,
        }
    )
    deletion = _obj(
        {
            "timestamp": time,
            "type": {"enum": [0, 1], "description": "0 MATCHING_ID, 1 ALL"},
            "id": {"type": "string"},
        }
    )
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        **_obj({"deletions": _arr(deletion), "entities": _arr(entity)}),
    }


_SCHEMA_BUILDERS: Final = MappingProxyType(
    {
        TOPIC_RUN: ("atcctl.Run", _run_schema),
        TOPIC_PLANT: ("atcctl.Plant", _plant_schema),
        TOPIC_PLAN: ("atcctl.Plan", _plan_schema),
        TOPIC_SETPOINTS: ("atcctl.Setpoints", _setpoints_schema),
        TOPIC_SOLVE: ("atcctl.Solve", _solve_schema),
        TOPIC_EVENT: ("atcctl.Event", _event_schema),
        TOPIC_METRICS: ("atcctl.Metrics", _metrics_schema),
        TOPIC_SCENE: ("foxglove.SceneUpdate", _scene_schema),
    }
)


def topic_schema(topic: str) -> tuple[str, dict[str, Any]]:
    """The schema name and JSON schema of one of :data:`TOPICS`."""
    try:
        name, build = _SCHEMA_BUILDERS[topic]
    except KeyError:
        raise KeyError(f"unknown log topic {topic!r}; the topics are {', '.join(TOPICS)}") from None
    return name, build()


# --------------------------------------------------------------------------------------------
# The Foxglove picture. Scene units are km (Foxglove's default camera and far plane suit tens to
# hundreds of units, not the 10⁵ m of a scenario); x east, y north, z up.

_KM: Final = 1000.0
_FRAME: Final = "world"
_TRAIL_MAX: Final = 128  # points per aircraft trail; older points are thinned past this
_PALETTE: Final = (
    (0.12, 0.47, 0.71),
    (0.17, 0.63, 0.17),
    (0.58, 0.40, 0.74),
    (0.55, 0.34, 0.29),
    (0.89, 0.47, 0.76),
    (0.09, 0.75, 0.81),
    (0.74, 0.74, 0.13),
    (0.50, 0.50, 0.50),
)
_ROLE_COLORS: Final = MappingProxyType(
    {
        "global": (1.0, 0.50, 0.05, 0.9),
        "local": (0.10, 0.75, 0.95, 0.9),
        "single": (0.20, 0.80, 0.30, 0.9),
    }
)
_FORBIDDEN_COLOR: Final = (0.84, 0.15, 0.16, 0.35)


def _km(v: float) -> float:
    return round(v / _KM, 3)  # to the metre: the picture needs no more


def _vec(x: float, y: float, z: float = 0.0) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _rgba(c: tuple[float, ...], a: float | None = None) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3] if a is None else a}


def _pose(x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> dict[str, Any]:
    return {
        "position": _vec(x, y),
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
    }


def _stamp(t_ms: int) -> dict[str, int]:
    return {"sec": t_ms // 1000, "nsec": (t_ms % 1000) * _NS_PER_MS}


def _line(
    points: Sequence[tuple[float, float]],
    color: dict[str, float],
    *,
    loop: bool = False,
    thickness: float = 2.0,
) -> dict[str, Any]:
    return {
        "type": 1 if loop else 0,
        "pose": _pose(),
        "thickness": thickness,
        "scale_invariant": True,  # thickness in pixels
        "points": [_vec(_km(x), _km(y)) for x, y in points],
        "color": color,
        "colors": [],
        "indices": [],
    }


def _disc(x: float, y: float, radius: float, color: dict[str, float], z: float) -> dict[str, Any]:
    """A flat cylinder: one primitive per circle keeps scene updates small. Each kind of disc
    sits at its own small height ``z`` (km), so that overlapping discs do not flicker."""
    pose = _pose(_km(x), _km(y))
    pose["position"]["z"] = z
    return {
        "pose": pose,
        "size": _vec(_km(2 * radius), _km(2 * radius), 0.005),
        "bottom_scale": 1.0,
        "top_scale": 1.0,
        "color": color,
    }


def _entity(t_ms: int, entity_id: str, **primitives: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "timestamp": _stamp(t_ms),
        "frame_id": _FRAME,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},  # until replaced or deleted
        "frame_locked": False,
        "metadata": [],
        "arrows": primitives.get("arrows", []),
        "cubes": [],
        "spheres": primitives.get("spheres", []),
        "cylinders": primitives.get("cylinders", []),
        "lines": primitives.get("lines", []),
        "triangles": [],
        "texts": primitives.get("texts", []),
        "models": [],
    }


def _finite_points(xy: FloatArray) -> list[tuple[float, float]]:
    keep = np.isfinite(xy).all(axis=1)
    return [(float(x), float(y)) for x, y in xy[keep]]


def _entity_rest(entity_id: str, **primitives: list[dict[str, Any]]) -> str:
    """The JSON text of an entity without its timestamp (an object), for :func:`_stamped`."""
    entity = _entity(0, entity_id, **primitives)
    del entity["timestamp"]
    return _json_text(entity)


def _stamped(stamp: str, rest: str) -> str:
    """An entity's JSON text from that of its timestamp and that of its other fields: the
    timestamp is the entity's first field."""
    return '{"timestamp":' + stamp + "," + rest[1:]


_NO_POINTS: Final = '"points":[]'


def _with_points(rest: str, points: Sequence[str]) -> str:
    """``rest``, the JSON text of an entity with one line that has no points, with ``points`` (the
    JSON texts of the line's points) in that line."""
    head, marker, tail = rest.partition(_NO_POINTS)
    if not marker:
        raise ValueError("the entity has no line without points")
    return head + '"points":[' + ",".join(points) + "]" + tail


Primitives = dict[str, list[dict[str, Any]]]


def _plan(role: str, xy: FloatArray) -> Primitives | None:
    points = _finite_points(xy)
    if len(points) < 2:
        return None
    color = _rgba(_ROLE_COLORS.get(role, _ROLE_COLORS["single"]))
    return {"lines": [_line(points, color)]}


@dataclass
class _Scene:
    """What the picture shows: the latest of everything, and the aircraft's trails.

    A scene update is written whole, but most of its entities do not change from one update to
    the next (the areas, the destinations, a plan until the next solve): their JSON text is kept
    and only re-stamped, so that an update costs about what the aircraft and the trails add."""

    scenario: Scenario
    colors: dict[str, tuple[float, float, float]]
    present: dict[str, FloatArray] = field(default_factory=dict)  # name → state (4,)
    trails: dict[str, list[str]] = field(default_factory=dict)  # name → points, as JSON (km)
    plans: dict[tuple[str, str], tuple[str, FloatArray]] = field(default_factory=dict)
    setpoints: dict[str, tuple[FloatArray, float]] = field(default_factory=dict)
    last_ms: int | None = None
    # Entity id → (what it was drawn from, its JSON text without the timestamp, or None when it
    # is not drawn). The source is compared by identity: plan() and setpoints() replace it.
    _texts: dict[str, tuple[object, str | None]] = field(default_factory=dict)

    def color(self, name: str) -> tuple[float, float, float]:
        if name not in self.colors:
            self.colors[name] = _PALETTE[len(self.colors) % len(_PALETTE)]
        return self.colors[name]

    def sample_trails(self) -> None:
        for name, s in self.present.items():
            if not np.isfinite(s[:2]).all():
                continue
            trail = self.trails.setdefault(name, [])
            trail.append(_json_text(_vec(_km(float(s[0])), _km(float(s[1])))))
            if len(trail) > _TRAIL_MAX:
                # Thin the old part and keep the newest point: the size stays bounded.
                trail[:] = [*trail[:-1:2], trail[-1]]

    def _cached(
        self, entity_id: str, source: object, build: Callable[[], Primitives | None]
    ) -> str | None:
        """The JSON text (without timestamp) of the entity drawn from ``source`` by ``build``
        (None: not drawn), built again only when the source is another object."""
        hit = self._texts.get(entity_id)
        if hit is None or hit[0] is not source:
            primitives = build()
            text = None if primitives is None else _entity_rest(entity_id, **primitives)
            hit = self._texts[entity_id] = (source, text)
        return hit[1]

    def update_json(self, t_ms: int) -> str:
        """A self-contained SceneUpdate, as JSON text: Foxglove shows only the latest one after a
        seek. The text is that of the whole document encoded at once (:func:`_json_text`)."""
        settings = self.scenario.settings
        rests: list[str | None] = []
        for area in self.scenario.forbidden:
            rests.append(
                self._cached(f"forbidden/{area.name}", area, partial(self._forbidden, area))
            )
        for ac in self.scenario.aircraft:
            rests.append(self._cached(f"destination/{ac.name}", ac, partial(self._destination, ac)))
        for name, points in self.trails.items():
            if name in self.present and len(points) >= 2:
                color = self.color(name)
                rest = self._cached(f"trail/{name}", color, partial(self._trail, color))
                rests.append(None if rest is None else _with_points(rest, points))
        for (layer, name), plan in sorted(self.plans.items()):
            if name in self.present:
                rests.append(self._cached(f"plan/{layer}/{name}", plan, partial(_plan, *plan)))
        for name, setpoints in self.setpoints.items():
            if name in self.present:
                build = partial(self._setpoint_discs, name, *setpoints)
                rests.append(self._cached(f"setpoints/{name}", setpoints, build))
        for name, s in self.present.items():
            if np.isfinite(s).all():
                rests.append(self._aircraft(name, s, settings.separation_m))
        stamp = _json_text(_stamp(t_ms))
        entities = ",".join(_stamped(stamp, rest) for rest in rests if rest is not None)
        deletions = _json_text([{"timestamp": _stamp(t_ms), "type": 1, "id": ""}])
        return '{"deletions":' + deletions + ',"entities":[' + entities + "]}"

    def _forbidden(self, area: ForbiddenArea) -> Primitives:
        c = area.center
        disc = _disc(c.x, c.y, area.radius_m, _rgba(_FORBIDDEN_COLOR), 0.0)
        label = self._text(c.x, c.y, area.name, (0.84, 0.15, 0.16))
        return {"cylinders": [disc], "texts": [label]}

    def _destination(self, ac: Aircraft) -> Primitives:
        d = ac.destination
        color = _rgba(self.color(ac.name), 0.25)
        return {"cylinders": [_disc(d.x, d.y, self.scenario.settings.arrival_m, color, 0.01)]}

    def _trail(self, rgb: tuple[float, float, float]) -> Primitives:
        return {"lines": [_line([], _rgba(rgb, 0.8))]}  # the points are spliced in

    def _setpoint_discs(self, name: str, positions: FloatArray, radius: float) -> Primitives | None:
        color = _rgba(self.color(name), 0.35)
        discs = [_disc(x, y, radius, color, 0.02) for x, y in _finite_points(positions)]
        return {"cylinders": discs} if discs else None

    def _text(
        self, x: float, y: float, text: str, rgb: tuple[float, float, float]
    ) -> dict[str, Any]:
        return {
            "pose": _pose(_km(x), _km(y)),
            "billboard": True,
            "font_size": 14.0,
            "scale_invariant": True,  # font size in pixels
            "color": _rgba((*rgb, 1.0)),
            "text": text,
        }

    def _aircraft(self, name: str, s: FloatArray, separation_m: float) -> str:
        """The aircraft's entity, as JSON text without the timestamp."""
        x, y, _, heading = (float(v) for v in s)
        rgb = self.color(name)
        arrow = {
            # Foxglove's yaw is counterclockwise from +x (east); heading is clockwise from north.
            "pose": _pose(_km(x), _km(y), math.pi / 2 - heading),
            "shaft_length": 2.0,
            "shaft_diameter": 0.4,
            "head_length": 1.2,
            "head_diameter": 1.2,
            "color": _rgba((*rgb, 1.0)),
        }
        sphere = {
            "pose": _pose(_km(x), _km(y)),
            "size": _vec(0.8, 0.8, 0.8),
            "color": arrow["color"],
        }
        # Two aircraft whose discs of radius δ/2 overlap have lost separation.
        half_sep = _disc(x, y, separation_m / 2, _rgba((*rgb, 0.12)), 0.03)
        label = self._text(x, y + 3 * _KM, name, rgb)
        return _entity_rest(
            f"aircraft/{name}",
            arrows=[arrow],
            spheres=[sphere],
            cylinders=[half_sep],
            texts=[label],
        )


# --------------------------------------------------------------------------------------------
# Writing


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


class LogWriter:
    """Writes one run's log. Use as a context manager, or call :meth:`close` (idempotent)."""

    def __init__(
        self,
        path: Path,
        scenario: Scenario,
        controller: str,
        derived_from: str | None,
        layers: list[dict[str, Any]],
        overrides: Sequence[Mapping[str, Any]] = (),
    ) -> None:
        """``overrides``: settings given outside the file (a sweep's ``--set``), as
        ``{"name", "keys", "value"}``; `report` applies them again to the logged source."""
        self._file: IO[bytes] = open(path, "wb")  # noqa: SIM115 - closed by close()
        self._closed = False
        self._last_ms = 0
        self._scene = _Scene(
            scenario, {a.name: _PALETTE[i % len(_PALETTE)] for i, a in enumerate(scenario.aircraft)}
        )
        try:
            self._start(scenario, controller, derived_from, layers, overrides)
        except BaseException:
            self._closed = True
            self._file.close()
            raise

    def _start(
        self,
        scenario: Scenario,
        controller: str,
        derived_from: str | None,
        layers: list[dict[str, Any]],
        overrides: Sequence[Mapping[str, Any]],
    ) -> None:
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(library=f"atcctl/{__version__} {LIBRARY_IDENTIFIER}")
        self._channels: dict[str, int] = {}
        for topic in TOPICS:
            name, schema = topic_schema(topic)
            schema_id = self._writer.register_schema(
                name=name, encoding="jsonschema", data=_encode(schema)
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
        self._write(
            TOPIC_RUN,
            0,
            {
                "format": "atcctl-log",
                "version": FORMAT_VERSION,
                "atcctl": __version__,
                "controller": controller,
                "derived_from": derived_from,
                "layers": _jsonable(layers),
                "path": scenario.path,
                "source": scenario.source,
                "overrides": [
                    {
                        "name": str(o["name"]),
                        "keys": [str(k) for k in o["keys"]],
                        "value": str(o["value"]),
                    }
                    for o in overrides
                ],
                "model": scenario_to_json(scenario),
            },
        )
        # What ran is on disk before the first step.
        self._writer.flush()  # type: ignore[no-untyped-call]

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
        self._write_json(topic, t_ms, _json_text(document))

    def _write_json(self, topic: str, t_ms: int, text: str) -> None:
        """Write a message given as its JSON text."""
        if self._closed:
            raise ValueError(f"the log is closed: cannot write to {topic}")
        self._last_ms = max(self._last_ms, t_ms)
        ns = t_ms * _NS_PER_MS
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=ns, publish_time=ns, data=text.encode()
        )
        # The writer hands over whole chunks only: this puts each one on disk when it is done.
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
        self._write(
            TOPIC_PLANT,
            t_ms,
            {
                "t_ms": t_ms,
                "names": list(names),
                "states": _json_array(s),
                "inputs": _json_array(u),
            },
        )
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
    ) -> None:
        """One layer's plan: predicted states ``(n, N+1, 4)`` and inputs ``(n, N, 2)``."""
        t_ms = _check_time(t_ms)
        n = len(names)
        s = _check_shape("plan states", states, (n, None, 4))
        u = _check_shape("plan inputs", inputs, (n, s.shape[1] - 1, 2))
        self._write(
            TOPIC_PLAN,
            t_ms,
            {
                "t_ms": t_ms,
                "layer": layer,
                "role": str(role),
                "period_ms": int(period_ms),
                "names": list(names),
                "states": _json_array(s),
                "inputs": _json_array(u),
            },
        )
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
        self._write(
            TOPIC_SETPOINTS,
            t_ms,
            {
                "t_ms": t_ms,
                "names": list(names),
                "times_ms": [int(v) for v in times],
                "positions": _json_array(p),
                "radius_m": _jsonable(float(radius_m)),
            },
        )
        for i, name in enumerate(names):
            self._scene.setpoints[name] = (p[i].copy(), float(radius_m))

    def solve(
        self,
        t_ms: int,
        layer: str,
        role: str,
        aircraft: Sequence[str],
        stats: Mapping[str, Any],
    ) -> None:
        """One solve's statistics (status, iterations, objective, violation, kkt, build_time_s,
        solve_time_s, total_time_s, elastic, backend, failed, and any others)."""
        t_ms = _check_time(t_ms)
        clash = [k for k in _SOLVE_KEYS if k in stats]
        if clash:
            raise ValueError(f"solver statistics may not use the reserved keys {clash}")
        document = {"t_ms": t_ms, "layer": layer, "role": str(role), "aircraft": list(aircraft)}
        document.update(_jsonable(stats))
        self._write(TOPIC_SOLVE, t_ms, document)

    def event(self, t_ms: int, kind: str, data: Mapping[str, Any]) -> None:
        """Something that happened at ``t_ms``: ``kind`` and its fields."""
        t_ms = _check_time(t_ms)
        self._write(TOPIC_EVENT, t_ms, {"t_ms": t_ms, "kind": kind, "data": _jsonable(data)})

    def metrics(self, data: Mapping[str, Any]) -> None:
        """The final metrics document, stamped with the latest time logged."""
        self._write(TOPIC_METRICS, self._last_ms, _jsonable(data))

    def _publish_scene(self, t_ms: int) -> None:
        self._scene.sample_trails()
        self._scene.last_ms = t_ms
        self._write_json(TOPIC_SCENE, t_ms, self._scene.update_json(t_ms))
        # A chunk boundary at every scene update bounds what a kill loses in simulated time.
        self._writer.flush()  # type: ignore[no-untyped-call]

    def close(self) -> None:
        """Write the final scene, the summary and the footer, and close the file."""
        if self._closed:
            return
        try:
            if self._scene.last_ms != self._last_ms:
                self._publish_scene(self._last_ms)
            self._writer.finish()  # type: ignore[no-untyped-call]
        finally:
            self._closed = True
            self._file.close()


# --------------------------------------------------------------------------------------------
# Reading


@dataclass(frozen=True)
class LoggedRun:
    """A run as its log tells it. ``complete`` is False when the file ends early (a killed run):
    everything up to the last complete chunk is here, and ``metrics`` is None if they were not
    written."""

    source: str
    path: str
    overrides: list[dict[str, Any]]  # settings given outside the file (a sweep's --set)
    controller: str
    derived_from: str | None
    layers: list[dict[str, Any]]
    model: dict[str, Any]
    plant_times_ms: IntArray
    names: list[str]
    states: FloatArray  # (T, n, 4), NaN where an aircraft was absent
    inputs: FloatArray  # (T, n, 2), likewise
    plans: list[dict[str, Any]]
    setpoints: list[dict[str, Any]]
    solves: list[dict[str, Any]]
    events: list[dict[str, Any]]
    metrics: dict[str, Any] | None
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


def _nan_lists(values: Any) -> Any:
    """Nested JSON lists with None for non-finite numbers → the same lists with NaN."""
    if values is None:
        return math.nan
    if isinstance(values, list):
        return [_nan_lists(v) for v in values]
    return float(values)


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
        head = f.read(len(_MAGIC))
        if head != _MAGIC[: len(head)]:
            raise LogError(f"{path} is not an MCAP file (its first bytes are {head!r})")
        if len(head) < len(_MAGIC):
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
    for doc in collected.plans:
        doc["states"] = _nan_lists(doc["states"])
        doc["inputs"] = _nan_lists(doc["inputs"])
    for doc in collected.setpoints:
        doc["positions"] = _nan_lists(doc["positions"])
        doc["radius_m"] = _nan_lists(doc["radius_m"])
    for doc in collected.solves:
        for key in _SOLVE_FLOATS:
            if key in doc and doc[key] is None:
                doc[key] = math.nan
    return LoggedRun(
        source=str(run.get("source", "")),
        path=str(run.get("path", "")),
        overrides=list(run.get("overrides", [])),
        controller=str(run.get("controller", "")),
        derived_from=run.get("derived_from"),
        layers=list(run.get("layers", [])),
        model=model,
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
