"""JSON values for the log: finite floats (NaN and ±inf become ``null``), numpy values as Python
ones, one encoder; and the compiled model as JSON."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from enum import Enum
from typing import Any, Final

import numpy as np

from atcctl.model.records import finite_lists
from atcctl.model.scenario import BiLevel, Reactive, Scenario


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data: non-finite floats become None, numpy values Python ones."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            return finite_lists(value)
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"log documents need str keys, found {type(k).__name__} {k!r}")
            out[k] = jsonable(v)
        return out
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    raise TypeError(
        f"cannot log a {type(value).__name__}: expected JSON data "
        "(None, bool, int, float, str, lists, str-keyed mappings or numpy arrays)"
    )


# What json.dumps(allow_nan=False, ensure_ascii=False, separators=(",", ":")) builds on each
# call; made once, as it is stateless.
_ENCODER: Final = json.JSONEncoder(allow_nan=False, ensure_ascii=False, separators=(",", ":"))


def json_text(value: Any) -> str:
    return _ENCODER.encode(value)


def encode(document: Mapping[str, Any]) -> bytes:
    return json_text(document).encode()


def model_value(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # Spans and back-references are compare=False: they are not part of the model's value.
        return {
            f.name: model_value(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.compare
        }
    if isinstance(value, tuple | list):
        return [model_value(v) for v in value]
    return jsonable(value)


def scenario_to_json(scenario: Scenario) -> dict[str, Any]:
    """The compiled model as JSON: field names as in ``atcctl.model.scenario``, SI units, times
    in ms, positions as ``{"x", "y"}`` in m, ranges as ``{"low", "high"}``; controllers carry
    ``"kind": "single" | "bilevel"``, or a reactive controller's own kind (``"mvp" | "none"``)."""
    settings = model_value(scenario.settings)
    settings["duration_cap_ms"] = scenario.settings.duration_cap_ms
    controllers = []
    for c in scenario.controllers:
        if isinstance(c, Reactive):
            controllers.append(model_value(c))  # its kind is a field of its own
            continue
        kind = "bilevel" if isinstance(c, BiLevel) else "single"
        controllers.append({"kind": kind, **model_value(c)})
    return {
        "path": scenario.path,
        "settings": settings,
        "aircraft": model_value(scenario.aircraft),
        "forbidden": model_value(scenario.forbidden),
        "layers": model_value(scenario.layers),
        "controllers": controllers,
    }
