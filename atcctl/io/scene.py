"""The Foxglove picture of a run (``/foxglove/scene``, foxglove.SceneUpdate as JSON). Scene units
are km (Foxglove's default camera and far plane suit tens to hundreds of units, not the 10⁵ m of
a scenario); x east, y north, z up."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from atcctl.io.format import NS_PER_MS
from atcctl.io.jsonenc import json_text
from atcctl.model.scenario import Aircraft, ForbiddenArea, Scenario

FloatArray = NDArray[np.float64]

_KM: Final = 1000.0
_FRAME: Final = "world"
_TRAIL_MAX: Final = 128  # points per aircraft trail; older points are thinned past this
PALETTE: Final = (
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
    return {"sec": t_ms // 1000, "nsec": (t_ms % 1000) * NS_PER_MS}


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
    return json_text(entity)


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
class Scene:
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
            self.colors[name] = PALETTE[len(self.colors) % len(PALETTE)]
        return self.colors[name]

    def sample_trails(self) -> None:
        for name, s in self.present.items():
            if not np.isfinite(s[:2]).all():
                continue
            trail = self.trails.setdefault(name, [])
            trail.append(json_text(_vec(_km(float(s[0])), _km(float(s[1])))))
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
        seek. The text is that of the whole document encoded at once (:func:`json_text`)."""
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
        stamp = json_text(_stamp(t_ms))
        entities = ",".join(_stamped(stamp, rest) for rest in rests if rest is not None)
        deletions = json_text([{"timestamp": _stamp(t_ms), "type": 1, "id": ""}])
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
