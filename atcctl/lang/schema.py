"""What each block of the language may hold: the settings, their kinds of value and dimensions.

The grammar accepts any ``key value``; this table gives them meaning, so the compiler can say
"unknown setting 'hedding' in aircraft AC1 — did you mean 'heading'?". docs/language.md
("Blocks and settings") is this table for users.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from atcctl.units import Dimension


class ValueKind(Enum):
    QUANTITY = "a quantity"
    VECTOR = "a vector such as (0, 0) km"
    RANGE = "a range such as 180 .. 220 m/s or ±0.5 deg/s"
    COUNT = "a whole number"
    WHOLE = "a whole number, 0 or more"
    NUMBER = "a number"
    BOOL = "on or off"
    SWITCH = "on, off, samples or a length"
    WORD_OR_TIME = "one of the listed words or a time"
    CHOICE = "one of the listed words"
    REF = "a layer name"
    WORD = "a name"
    BLOCK = "a block { … }"


@dataclass(frozen=True)
class Key:
    name: str
    kind: ValueKind
    example: str
    dimension: Dimension = Dimension.NONE
    required: bool = False
    choices: tuple[str, ...] = ()
    block: str | None = None  # the schema of a nested block

    def expects(self) -> str:
        if self.kind is ValueKind.QUANTITY:
            return article(str(self.dimension))
        if self.kind is ValueKind.VECTOR:
            return f"a vector of {self.dimension}s"
        if self.kind is ValueKind.RANGE:
            return f"{article(str(self.dimension))} or {article(str(self.dimension))} range"
        if self.kind is ValueKind.CHOICE:
            return " or ".join(f"'{c}'" for c in self.choices)
        if self.kind is ValueKind.WORD_OR_TIME:
            return ", ".join(f"'{c}'" for c in self.choices) + " or a time"
        return str(self.kind.value)


def article(noun: str) -> str:
    """ "a speed", "an acceleration"."""
    return f"{'an' if noun[:1] in 'aeiou' else 'a'} {noun}"


def setting_of(schema: str, keys: Sequence[str]) -> Key | None:
    """The setting that ``keys`` name in a ``schema`` block, nested blocks first (``setpoints``,
    ``radius``); a key that is not a nested block leaves the path in the block it is in."""
    for key in keys[:-1]:
        spec = SCHEMAS[schema].get(key)
        schema = spec.block if spec is not None and spec.block else schema
    return SCHEMAS[schema].get(keys[-1])


def required_keys(schema: str) -> tuple[str, ...]:
    return tuple(k for k, spec in SCHEMAS[schema].items() if spec.required)


def _keys(*keys: Key) -> dict[str, Key]:
    return {k.name: k for k in keys}


_Q, _V, _R = ValueKind.QUANTITY, ValueKind.VECTOR, ValueKind.RANGE
_L, _T, _A = Dimension.LENGTH, Dimension.TIME, Dimension.ANGLE

SCHEMAS: dict[str, dict[str, Key]] = {
    "scenario": _keys(
        Key("duration", _Q, "duration 3 h", _T),
        Key("step", _Q, "step 1 s", _T),
        Key("separation", _Q, "separation 5 nm", _L),
        Key("arrival", _Q, "arrival 5 km", _L),
    ),
    "aircraft": _keys(
        Key("position", _V, "position (0, 0) km", _L, required=True),
        Key("heading", _Q, "heading 90 deg", _A, required=True),
        Key("speed", _Q, "speed 250 m/s", Dimension.SPEED, required=True),
        Key("destination", _V, "destination (2500, 0) km", _L, required=True),
    ),
    "forbidden": _keys(
        Key("center", _V, "center (400, 25) km", _L, required=True),
        Key("radius", _Q, "radius 50 km", _L, required=True),
    ),
    "layer": _keys(
        Key("period", _Q, "period 60 s", _T, required=True),
        Key("horizon", ValueKind.COUNT, "horizon 16"),
        Key("lookahead", _Q, "lookahead 30 min", _T),
        Key("speed", _R, "speed 180 .. 200 m/s", Dimension.SPEED, required=True),
        Key("accel", _R, "accel ±0.1 m/s2", Dimension.ACCELERATION),
        Key("turn", _R, "turn ±0.5 deg/s", Dimension.TURN_RATE, required=True),
        Key("weights", ValueKind.BLOCK, "weights { destination 1e-4 }", block="weights"),
        Key("separation", ValueKind.SWITCH, "separation 11 km", _L),
        Key("model", ValueKind.CHOICE, "model exact", choices=("exact", "euler")),
        Key("closest_approach", ValueKind.BOOL, "closest_approach on"),
        Key("right_of_way", ValueKind.BOOL, "right_of_way off"),
        Key("delay", ValueKind.WORD_OR_TIME, "delay 2 s", _T, choices=("off", "measured")),
        Key("sqp", ValueKind.BLOCK, "sqp { mode full  tolerance 1e-6 }", block="sqp"),
    ),
    "weights": _keys(
        Key("destination", ValueKind.NUMBER, "destination 1e-4"),
        Key("accel", ValueKind.NUMBER, "accel 10"),
        Key("turn", ValueKind.NUMBER, "turn 10"),
        Key("accel_change", ValueKind.NUMBER, "accel_change 10"),
        Key("turn_change", ValueKind.NUMBER, "turn_change 10"),
    ),
    "sqp": _keys(
        Key("mode", ValueKind.CHOICE, "mode full", choices=("full", "rti")),
        Key("tolerance", ValueKind.NUMBER, "tolerance 1e-6"),
        Key("max_iterations", ValueKind.COUNT, "max_iterations 50"),
        Key("qp", ValueKind.WORD, "qp clarabel"),
    ),
    # The generators (atcctl/lang/generators.py): blocks that compile to ordinary aircraft (and
    # forbidden areas), docs/language.md "Generated scenarios".
    "encounter": _keys(
        Key("aircraft", ValueKind.COUNT, "aircraft 2"),
        Key("angle", _Q, "angle 90 deg", _A, required=True),
        Key("speed", _R, "speed 200 m/s", Dimension.SPEED, required=True),
        Key("time_to_conflict", _Q, "time_to_conflict 10 min", _T, required=True),
        Key("offset", _Q, "offset 0 nm", _L),
        Key("center", _V, "center (0, 0) km", _L),
        Key("heading", _Q, "heading 90 deg", _A),
    ),
    "circle": _keys(
        Key("aircraft", ValueKind.COUNT, "aircraft 8", required=True),
        Key("radius", _Q, "radius 100 km", _L, required=True),
        Key("speed", _Q, "speed 200 m/s", Dimension.SPEED, required=True),
        Key("center", _V, "center (0, 0) km", _L),
        Key("heading", _Q, "heading 90 deg", _A),
    ),
    "traffic": _keys(
        Key("aircraft", ValueKind.COUNT, "aircraft 10", required=True),
        Key("radius", _Q, "radius 150 km", _L, required=True),
        Key("speed", _R, "speed 190 .. 210 m/s", Dimension.SPEED, required=True),
        Key("seed", ValueKind.WHOLE, "seed 3"),
        Key("spacing", _Q, "spacing 10 nm", _L),
        Key("entry", _R, "entry 0 .. 20 min", _T),
        Key("interval", _Q, "interval 2 min", _T),
        Key("center", _V, "center (0, 0) km", _L),
        Key("areas", ValueKind.BLOCK, "areas { count 3  radius 10 .. 30 km }", block="areas"),
    ),
    "areas": _keys(
        Key("count", ValueKind.WHOLE, "count 3", required=True),
        Key("radius", _R, "radius 10 .. 30 km", _L, required=True),
    ),
    "controller": _keys(
        Key("layer", ValueKind.REF, "layer accurate"),
        Key("global", ValueKind.REF, "global rough"),
        Key("local", ValueKind.REF, "local detailed"),
        Key("setpoints", ValueKind.BLOCK, "setpoints { count 2  radius 10 km }", block="setpoints"),
        # a reactive controller (atcctl/lang/controllers.py, reactive): no layers
        Key("kind", ValueKind.CHOICE, "kind mvp", choices=("mvp", "none")),
        Key("period", _Q, "period 1 s", _T),
        Key("lookahead", _Q, "lookahead 5 min", _T),
        Key("margin", ValueKind.NUMBER, "margin 1.05"),
        Key("resolve", ValueKind.CHOICE, "resolve both", choices=("both", "heading", "speed")),
        Key("speed", _R, "speed 180 .. 220 m/s", Dimension.SPEED),
        Key("accel", _R, "accel ±0.1 m/s2", Dimension.ACCELERATION),
        Key("turn", _R, "turn ±0.5 deg/s", Dimension.TURN_RATE),
    ),
    "setpoints": _keys(
        Key("count", ValueKind.COUNT, "count 2"),
        Key("every", _Q, "every 120 s", _T),
        Key("radius", _Q, "radius 10 km", _L, required=True),
        Key("target", ValueKind.CHOICE, "target final", choices=("final", "next")),
        Key("feedback", ValueKind.BOOL, "feedback off"),
    ),
}

GENERATOR_KINDS = ("encounter", "circle", "traffic")

BLOCK_KINDS = ("scenario", "aircraft", "forbidden", "layer", "controller", *GENERATOR_KINDS)

ALL_KEYS: frozenset[str] = frozenset(k for schema in SCHEMAS.values() for k in schema)

BLOCK_EXAMPLES = {
    "scenario": 'scenario "title" { duration 1 h }',
    "aircraft": "aircraft AC1 { position (0, 0) km  heading 90 deg  speed 200 m/s"
    "  destination (100, 0) km }",
    "forbidden": "forbidden F1 { center (50, 0) km  radius 10 km }",
    "layer": "layer rough { period 60 s  horizon 8  speed 200 m/s  turn ±0.5 deg/s }",
    "controller": "controller blc { global rough  local detailed  setpoints { radius 2 km } }",
    "encounter": "encounter pair { angle 90 deg  speed 200 m/s  time_to_conflict 10 min }",
    "circle": "circle ring { aircraft 8  radius 100 km  speed 200 m/s }",
    "traffic": "traffic sector { aircraft 10  radius 150 km  speed 200 m/s  seed 1 }",
}
