"""The JSON schema of each log topic (docs/LOG.md lists the fields). Built on each call: no
mutable module-level state."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Final

from atcctl.io.format import (
    SOLVE_KEYS,
    TOPIC_EVENT,
    TOPIC_METRICS,
    TOPIC_PLAN,
    TOPIC_PLANT,
    TOPIC_RUN,
    TOPIC_SCENE,
    TOPIC_SETPOINTS,
    TOPIC_SOLVE,
    TOPICS,
)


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
    schema = _atcctl_schema(
        "atcctl.Plan",
        "One layer's plan: predicted states at t + k·period_ms, k = 0…N, and inputs k = 0…N-1.",
        {
            "t_ms": _int("simulated time of the solve, ms: the state the plan was computed from"),
            "effective_ms": {
                "type": ["integer", "null"],
                "description": "when the plan took effect, ms (t_ms + the layer's delay); "
                "null: never (it arrived after the layer's next solve had started)",
            },
            "layer": _str("layer name"),
            "role": {"enum": ["global", "local", "single"]},
            "period_ms": _int("the layer's period, ms"),
            "names": _names(),
            "states": _arr(_arr(_state())),
            "inputs": _arr(_arr(_input())),
            "commands": {
                **_arr(_arr(_num("heading rad, speed m/s"), 2)),
                "description": "a reactive controller's only: the heading and speed its inputs "
                "track, per aircraft",
            },
        },
    )
    schema["required"].remove("commands")
    return schema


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
        "build_cpu_s": _num("CPU time of the solving thread building the QPs, s"),
        "solve_cpu_s": _num("CPU time of the solving thread in the QP backend, s"),
        "total_cpu_s": _num("CPU time of the solving thread over the solve, s"),
        "elastic": {"type": ["boolean", "integer"], "description": "elastic mode used"},
        "backend": {"type": ["string", "null"], "description": "QP backend"},
        "failed": {"type": "boolean", "description": "the solve failed"},
    }
    schema = _atcctl_schema("atcctl.Solve", "One solve's statistics.", properties)
    schema["required"] = list(SOLVE_KEYS)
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
