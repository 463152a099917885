"""The builders of the generator blocks (``encounter``, ``circle``, ``traffic``): each reads its
block's settings into a spec (atcctl/model/generators.py), checks what the schema cannot say
alone, and makes the spec's aircraft and areas. A refusal of the generator (an impossible
request, or draws that found no placement) is a diagnostic at the setting it names.
"""

from __future__ import annotations

from atcctl.lang import ast
from atcctl.lang.settings import Collector
from atcctl.lang.values import MAX_SI, Bound, Values, shown
from atcctl.model.generators import (
    AT_ONCE,
    EAST,
    MAX_GENERATED,
    ORIGIN,
    Circle,
    Encounter,
    Generated,
    GeneratorSpec,
    Refusal,
    Traffic,
    circle,
    encounter,
)
from atcctl.model.scenario import Range, Settings
from atcctl.units import Dimension


def generator(c: Collector, b: ast.Block, settings: Settings) -> Generated | None:
    """The block's aircraft and areas; None when the block is broken (reported by then)."""
    spec = _spec(c, b, settings)
    if spec is None:
        return None
    made = _generate(spec)
    if isinstance(made, Refusal):
        c.error(made.code, made.message, spec.spans.get(made.key, spec.span), made.hint)
        return None
    return made if _within_reach(c, made) else None


# What makes a generator's aircraft start (and end) far from its centre.
_REACH = {
    "encounter": "a shorter time_to_conflict or a lower speed",
    "circle": "a smaller radius",
    "traffic": "a smaller radius, earlier entry times or a shorter interval",
}


def _within_reach(c: Collector, made: Generated) -> bool:
    """Whether every point made is within the lengths a file may write (E112): an expanded file
    must compile, and the design rules' arithmetic stay far from overflow."""
    limit, said = MAX_SI[Dimension.LENGTH]
    points = [p for a in made.aircraft for p in (a.position, a.destination)]
    points += [f.center for f in made.forbidden]
    far = max((max(abs(p.x), abs(p.y)) for p in points), default=0.0)
    if far <= limit:  # (not NaN either)
        return True
    spec = made.spec
    c.error(
        "E112",
        f"{spec.kind} {spec.name} would place aircraft {far:.3g} m from the origin, beyond the "
        f"largest length atcctl handles, {said}",
        spec.span,
        f"bring the centre closer to the origin, or use {_REACH[spec.kind]}",
    )
    return False


def _generate(spec: GeneratorSpec) -> Generated | Refusal:
    if isinstance(spec, Encounter):
        return encounter(spec)
    if isinstance(spec, Circle):
        return circle(spec)
    # numpy only for random traffic: a file without it lints without loading numpy
    from atcctl.model.traffic import traffic

    return traffic(spec)


def _spec(c: Collector, b: ast.Block, settings: Settings) -> GeneratorSpec | None:
    assert b.name is not None
    owner = f"{b.kind} {b.name}"
    v = c.values(c.collect(b.body, b.kind, owner, b.name), b.kind, owner)
    complete = c.require(v, b.head_span)
    if b.kind == "encounter":
        return _encounter(c, b, v, complete)
    if b.kind == "circle":
        return _circle(c, b, v, complete)
    return _traffic(c, b, v, complete, settings)


def _count(c: Collector, v: Values, least: int = 1) -> int | None:
    """The ``aircraft`` count, within ``least`` and what one block may make (E203)."""
    n = v.count("aircraft")
    if n is None:
        return None
    s = v.setting("aircraft")
    if n < least:
        c.error(
            "E112",
            f"'aircraft' in {v.owner} must be at least {least}, found {n}",
            s.value.span,
            f"an {v.schema} needs two or more aircraft: aircraft {least}",
        )
        return None
    if n > MAX_GENERATED:
        c.error(
            "E203",
            f"{v.owner} would make {n:,} aircraft; the limit is {MAX_GENERATED} per file",
            s.value.span,
            f"make at most {MAX_GENERATED} aircraft, or split the traffic into several scenarios",
        )
        return None
    return n


def _positive_speeds(c: Collector, v: Values, speeds: Range | None) -> Range | None:
    if speeds is not None and speeds.low <= 0:
        c.error(
            "E112",
            f"'speed' in {v.owner} must be positive, found {shown(v.setting('speed'))}",
            v.setting("speed").value.span,
            "the aircraft model needs a positive airspeed",
        )
        return None
    return speeds


def _encounter(c: Collector, b: ast.Block, v: Values, complete: bool) -> Encounter | None:
    assert b.name is not None
    n = _count(c, v, least=2) if "aircraft" in v else 2
    angle = v.quantity("angle")
    speeds = _positive_speeds(c, v, v.range("speed"))
    time = v.quantity("time_to_conflict", Bound.POSITIVE)
    offset = v.quantity("offset")
    center = v.vector("center")
    heading = v.quantity("heading")
    read = {"offset": offset, "center": center, "heading": heading}
    if not complete or n is None or angle is None or speeds is None or time is None:
        return None
    if v.broken(read):
        return None
    return Encounter(
        name=b.name,
        count=n,
        angle_rad=angle,
        speed=speeds,
        time_to_conflict_s=time,
        offset_m=offset if offset is not None else 0.0,
        center=center if center is not None else ORIGIN,
        heading_rad=heading if heading is not None else EAST,
        span=b.head_span,
        spans=v.spans(),
    )


def _circle(c: Collector, b: ast.Block, v: Values, complete: bool) -> Circle | None:
    assert b.name is not None
    n = _count(c, v)
    radius = v.quantity("radius", Bound.POSITIVE)
    speed = v.quantity("speed", Bound.POSITIVE)
    center = v.vector("center")
    heading = v.quantity("heading")
    if not complete or n is None or radius is None or speed is None:
        return None
    if v.broken({"center": center, "heading": heading}):
        return None
    return Circle(
        name=b.name,
        count=n,
        radius_m=radius,
        speed_mps=speed,
        center=center if center is not None else ORIGIN,
        heading_rad=heading if heading is not None else EAST,
        span=b.head_span,
        spans=v.spans(),
    )


def _traffic(
    c: Collector, b: ast.Block, v: Values, complete: bool, settings: Settings
) -> Traffic | None:
    assert b.name is not None
    n = _count(c, v)
    radius = v.quantity("radius", Bound.POSITIVE)
    speeds = _positive_speeds(c, v, v.range("speed"))
    seed = v.whole("seed")
    spacing = v.quantity("spacing", Bound.POSITIVE)
    entry = v.range("entry")
    interval = v.quantity("interval", Bound.POSITIVE)
    center = v.vector("center")
    areas = v.nested("areas")
    area_count = areas.whole("count")
    area_radius = areas.range("radius")
    areas_complete = "areas" not in v or c.require(areas, v.setting("areas").key_span)
    if entry is not None and entry.low < 0:
        c.error(
            "E112",
            f"'entry' in {v.owner} must be 0 s or later, found {shown(v.setting('entry'))}",
            v.setting("entry").value.span,
            "entry times count from the start of the run: e.g. entry 0 .. 20 min",
        )
        entry = None
    if area_radius is not None and area_radius.low <= 0:
        c.error(
            "E112",
            f"'radius' in {areas.owner} must be positive, found {shown(areas.setting('radius'))}",
            areas.setting("radius").value.span,
            "e.g. radius 10 .. 30 km",
        )
        area_radius = None
    if area_count is not None and area_count > MAX_GENERATED:
        c.error(
            "E203",
            f"{areas.owner} asks for {area_count:,} forbidden areas; the limit is {MAX_GENERATED}",
            areas.setting("count").value.span,
            f"place at most {MAX_GENERATED} areas",
        )
        area_count = None
    if "entry" in v and "interval" in v:
        c.error(
            "E119",
            f"{v.owner} sets both 'entry' and 'interval'",
            v.setting("interval").key_span,
            "keep one: entry LOW .. HIGH draws each entry time in the range, interval T makes "
            "a stream with gaps of T on average",
        )
        return None
    read: dict[str, object] = {"seed": seed, "spacing": spacing, "entry": entry}
    read |= {"interval": interval, "center": center}
    if not complete or n is None or radius is None or speeds is None or v.broken(read):
        return None
    if not areas_complete or areas.broken({"count": area_count, "radius": area_radius}):
        return None
    return Traffic(
        name=b.name,
        count=n,
        radius_m=radius,
        speed=speeds,
        spacing_m=spacing if spacing is not None else settings.separation_m,
        seed=seed if seed is not None else 0,
        entry=entry if entry is not None else AT_ONCE,
        interval_s=interval,
        center=center if center is not None else ORIGIN,
        areas=area_count if area_count is not None else 0,
        area_radius=area_radius if area_radius is not None else AT_ONCE,
        span=b.head_span,
        spans=v.spans(),
    )
