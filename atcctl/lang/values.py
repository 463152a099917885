"""A block's settings read as typed SI values: one accessor per kind of value in the schema.

Each accessor takes a key of the block's schema (atcctl/lang/schema.py) and gives the value in
its precise type, converted to SI units (atcctl/units.py), or None when the key is absent or its
value is broken; a broken value has had its diagnostic reported by then, so a block builder only
decides what a missing value means. How values are written is described in docs/language.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType
from typing import NamedTuple, Protocol, TypeVar

from atcctl.diagnostics import Span, did_you_mean
from atcctl.lang import ast
from atcctl.lang.schema import SCHEMAS, Key, ValueKind, article
from atcctl.model.scenario import Range, Vec2
from atcctl.units import EXAMPLES, UNITS, Dimension

# The shapes of value for which a kind takes only that one shape (ranges and switches take two).
V = TypeVar("V", ast.Number, ast.Vector, ast.Word)

MAX_MILLISECONDS = 10**12  # about 31 years: beyond any scenario, far below float precision loss

# The largest magnitude of a quantity in SI units, after unit conversion, and how messages say it.
# Far beyond any scenario, and small enough that the design rules' arithmetic (squares of
# speed × period, sums of lengths) stays far from overflow: 10⁹ m squared is 10¹⁸.
MAX_SI: Mapping[Dimension, tuple[float, str]] = MappingProxyType(
    {
        Dimension.LENGTH: (1e9, "10⁹ m (1,000,000 km)"),
        Dimension.TIME: (1e9, "10⁹ s (about 31 years)"),
        Dimension.ANGLE: (1e6, "10⁶ rad"),
        Dimension.SPEED: (1e6, "10⁶ m/s (1,000 km/s)"),
        Dimension.ACCELERATION: (1e6, "10⁶ m/s2"),
        Dimension.TURN_RATE: (1e6, "10⁶ rad/s"),
    }
)
MAX_COUNT = 10**9  # horizons, counts, iterations: E203 refuses far smaller ones with its reason


@dataclass(frozen=True)
class Nested:
    """A nested block setting (weights, sqp, setpoints) after ``extends`` merging."""

    entries: Mapping[str, ast.Setting]
    setting: ast.Setting


# A block's settings by key, as atcctl/lang/settings.py collects them.
Raw = dict[str, "ast.Setting | Nested"]


class Reporter(Protocol):
    """Where diagnostics go (the compilation's Collector): a protocol, so that reading values
    needs nothing from the module that collects them."""

    def error(self, code: str, message: str, span: Span | None, hint: str | None = None) -> None:
        """Report an error diagnostic."""


class Bound(Enum):
    """Which numbers a setting allows; the value is how the diagnostic says it."""

    ANY = "any"
    NON_NEGATIVE = "non-negative"
    POSITIVE = "positive"


class Switch(NamedTuple):
    """``on``, ``off``, ``samples`` (on, at the samples only) or a length (which also means on,
    with that value)."""

    on: bool
    length: float | None
    samples: bool = False


@dataclass(frozen=True)
class Values:
    """The settings ``raw`` of one block (schema ``schema``, called ``owner`` in messages)."""

    report: Reporter
    raw: Raw
    schema: str
    owner: str

    def __contains__(self, key: str) -> bool:
        return key in self.raw

    def setting(self, key: str) -> ast.Setting:
        """The setting as written (for its spans); the key must be present."""
        s = self.raw[key]
        return s.setting if isinstance(s, Nested) else s

    def broken(self, read: Mapping[str, object]) -> bool:
        """Whether a key read (with the value it gave) is written but gave none: its diagnostic
        has said why, and the block cannot be built."""
        return any(key in self.raw and value is None for key, value in read.items())

    def spans(self) -> Mapping[str, Span]:
        return MappingProxyType({k: self.setting(k).span for k in self.raw})

    # --- the accessors, one per kind of value ---

    def quantity(self, key: str, bound: Bound = Bound.ANY) -> float | None:
        found = self._read(key, ValueKind.QUANTITY, ast.Number)
        if found is None:
            return None
        spec, num = found
        return self._bounded(key, self._quantity(spec, num), bound)

    def millis(self, key: str) -> int | None:
        """A positive time as exact integer milliseconds (the scheduler's clock)."""
        return self._whole_ms(key, self.quantity(key, Bound.POSITIVE))

    def _whole_ms(self, key: str, seconds: float | None) -> int | None:
        if seconds is None:
            return None
        ms = seconds * 1000.0
        whole = round(ms)
        if abs(ms - whole) > 1e-6 or whole < 1 or whole > MAX_MILLISECONDS:
            s = self.setting(key)
            self.report.error(
                "E112",
                f"'{key}' in {self.owner} must be a whole number of milliseconds from 1 ms to "
                f"{MAX_MILLISECONDS // 3_600_000:,} h, found {shown(s)}",
                s.value.span,
                "time is exact in atcctl: round it to the millisecond",
            )
            return None
        return whole

    def range(self, key: str) -> Range | None:
        """LOW .. HIGH or ±X; a single quantity is the range of that one value."""
        found = self._written(key, ValueKind.RANGE)
        if found is None:
            return None
        spec, value = found
        if isinstance(value, ast.Number):
            q = self._quantity(spec, value)
            return None if q is None else Range(q, q)
        if not isinstance(value, ast.RangeValue):
            self._wrong_kind(spec, value)
            return None
        return self._range(spec, value)

    def vector(self, key: str) -> Vec2 | None:
        found = self._read(key, ValueKind.VECTOR, ast.Vector)
        return None if found is None else self._vector(*found)

    def count(self, key: str) -> int | None:
        """A positive whole number."""
        found = self._read(key, ValueKind.COUNT, ast.Number)
        num = None if found is None else self._plain_number(*found)
        if found is None or num is None:
            return None
        if not float(num.value).is_integer() or num.value < 1 or num.value > MAX_COUNT:
            self.report.error(
                "E112",
                f"'{key}' in {self.owner} must be a positive whole number"
                + (f" up to {MAX_COUNT:,}" if num.value > MAX_COUNT else "")
                + f", found {num.text}",
                num.span,
                f"e.g. {found[0].example}",
            )
            return None
        return int(num.value)

    def whole(self, key: str) -> int | None:
        """A whole number, 0 or more (a seed, a count that may be none)."""
        found = self._read(key, ValueKind.WHOLE, ast.Number)
        num = None if found is None else self._plain_number(*found)
        if found is None or num is None:
            return None
        if not float(num.value).is_integer() or num.value < 0 or num.value > MAX_COUNT:
            self.report.error(
                "E112",
                f"'{key}' in {self.owner} must be a whole number from 0"
                + (f" to {MAX_COUNT:,}" if num.value > MAX_COUNT else "")
                + f", found {num.text}",
                num.span,
                f"e.g. {found[0].example}",
            )
            return None
        return int(num.value)

    def number(self, key: str, bound: Bound = Bound.ANY) -> float | None:
        """A number without a unit."""
        found = self._read(key, ValueKind.NUMBER, ast.Number)
        num = None if found is None else self._plain_number(*found)
        return None if num is None else self._bounded(key, float(num.value), bound)

    def flag(self, key: str) -> bool | None:
        """``on`` or ``off``."""
        found = self._read(key, ValueKind.BOOL, ast.Word)
        return None if found is None else self._on_off(*found)

    def switch(self, key: str) -> Switch | None:
        """``on``, ``off`` or a length."""
        found = self._written(key, ValueKind.SWITCH)
        if found is None:
            return None
        spec, value = found
        if isinstance(value, ast.Number):
            length = self._quantity(spec, value)
            if length is None:
                return None
            if not (length > 0 and math.isfinite(length)):
                self.report.error(
                    "E112",
                    f"'{key}' in {self.owner} must be positive, found "
                    f"{value.text} {value.unit or ''}".rstrip(),
                    value.span,
                    f"use a length greater than zero, or write {key} off",
                )
                return None
            return Switch(True, length)
        if not isinstance(value, ast.Word):
            self._wrong_kind(spec, value)
            return None
        if value.name == "samples":
            return Switch(True, None, samples=True)
        on = self._on_off(spec, value)
        return None if on is None else Switch(on, None)

    def word_or_millis(self, key: str) -> str | int | None:
        """One of the schema's words for the key, or a positive time as exact integer ms."""
        found = self._written(key, ValueKind.WORD_OR_TIME)
        if found is None:
            return None
        spec, value = found
        if isinstance(value, ast.Word):
            if value.name in spec.choices:
                return value.name
            guess = did_you_mean(value.name, spec.choices)
            words = ", ".join(f"{key} {c}" for c in spec.choices)
            self.report.error(
                "E114",
                f"'{key}' in {self.owner} is {spec.expects()}, found '{value.name}'",
                value.span,
                (
                    f"did you mean '{guess}'?"
                    if guess
                    else f"write {words}, or a time: {spec.example}"
                ),
            )
            return None
        if not isinstance(value, ast.Number):
            self._wrong_kind(spec, value)
            return None
        seconds = self._quantity(spec, value)
        if seconds is None:
            return None
        if not seconds > 0:
            self.report.error(
                "E112",
                f"'{key}' in {self.owner} must be positive, found "
                f"{value.text} {value.unit or ''}".rstrip(),
                value.span,
                f"use a time greater than zero, or write {key} {spec.choices[0]}",
            )
            return None
        return self._whole_ms(key, seconds)

    def choice(self, key: str) -> str | None:
        """One of the schema's words for the key."""
        found = self._read(key, ValueKind.CHOICE, ast.Word)
        if found is None:
            return None
        spec, word = found
        if word.name in spec.choices:
            return word.name
        guess = did_you_mean(word.name, spec.choices)
        self.report.error(
            "E114",
            f"'{key}' in {self.owner} is {spec.expects()}, found '{word.name}'",
            word.span,
            f"did you mean '{guess}'?" if guess else f"write {spec.example}",
        )
        return None

    def word(self, key: str) -> str | None:
        """Any name (the QP solver's, checked when a solver is made)."""
        found = self._read(key, ValueKind.WORD, ast.Word)
        return None if found is None else found[1].name

    def ref(self, key: str) -> str | None:
        """The name of a layer, not yet looked up."""
        found = self._read(key, ValueKind.REF, ast.Word)
        return None if found is None else found[1].name

    def nested(self, key: str) -> Values:
        """The settings of a nested block; none when it is absent."""
        spec = SCHEMAS[self.schema][key]
        assert spec.kind is ValueKind.BLOCK and spec.block is not None
        n = self.raw.get(key)
        entries: Raw = dict(n.entries) if isinstance(n, Nested) else {}
        return Values(self.report, entries, spec.block, f"{key} of {self.owner}")

    # --- reading one value ---

    def _written(self, key: str, kind: ValueKind) -> tuple[Key, ast.Value] | None:
        s = self.raw.get(key)
        if s is None or isinstance(s, Nested):
            return None
        spec = SCHEMAS[self.schema][key]
        assert spec.kind is kind, f"{self.schema}.{key} is {spec.kind}, read as {kind}"
        assert not isinstance(s.value, ast.Body)
        return spec, s.value

    def _read(self, key: str, kind: ValueKind, shape: type[V]) -> tuple[Key, V] | None:
        """The written value when it has the one ``shape`` the kind takes."""
        found = self._written(key, kind)
        if found is None:
            return None
        spec, value = found
        if not isinstance(value, shape):
            self._wrong_kind(spec, value)
            return None
        return spec, value

    def _wrong_kind(self, spec: Key, value: ast.Value) -> None:
        found = {
            ast.Number: "a single number",
            ast.Vector: "a vector",
            ast.RangeValue: "a range",
            ast.Word: "a name",
        }[type(value)]
        if isinstance(value, ast.Word):
            found = f"the name '{value.name}'"
        self.report.error(
            "E106",
            f"'{spec.name}' in {self.owner} expects {spec.expects()}, found {found}",
            value.span,
            f"write {spec.example}",
        )

    def _on_off(self, spec: Key, value: ast.Word) -> bool | None:
        if value.name in ("on", "off"):
            return value.name == "on"
        n = spec.name
        choices = (
            f"{n} on, {n} off, {n} samples, or a length: {n} 11 km"
            if spec.kind is ValueKind.SWITCH
            else f"{n} on, or {n} off"
        )
        self.report.error(
            "E114",
            f"'{spec.name}' in {self.owner} is {spec.kind.value}, found '{value.name}'",
            value.span,
            f"write {choices}",
        )
        return None

    def _plain_number(self, spec: Key, num: ast.Number) -> ast.Number | None:
        if not self._finite(spec, num):
            return None
        if num.unit is not None:
            self.report.error(
                "E103",
                f"'{spec.name}' in {self.owner} is a plain number, found the unit '{num.unit}'",
                num.unit_span,
                f"remove the unit: {spec.name} {num.text}",
            )
            return None
        return num

    def _bounded(self, key: str, value: float | None, bound: Bound) -> float | None:
        if value is None or bound is Bound.ANY:
            return value
        allow_zero = bound is Bound.NON_NEGATIVE
        if value < 0 or (value == 0 and not allow_zero) or not math.isfinite(value):
            s = self.setting(key)
            self.report.error(
                "E112",
                f"'{key}' in {self.owner} must be {bound.value}, found {shown(s)}",
                s.value.span,
                "use 0 or more" if allow_zero else "use a value greater than zero",
            )
            return None
        return value

    def _finite(self, spec: Key, num: ast.Number) -> bool:
        if math.isfinite(num.value) and abs(num.value) < 1e300:
            return True
        self.report.error(
            "E112",
            f"'{spec.name}' in {self.owner}: {num.text} is not a finite number",
            num.number_span,
            f"e.g. {spec.example}",
        )
        return False

    # --- units ---

    def _quantity(self, spec: Key, num: ast.Number) -> float | None:
        return self._si(spec, num, num.unit, num.unit_span)

    def _si(
        self, spec: Key, num: ast.Number, unit: str | None, unit_span: Span | None
    ) -> float | None:
        """SI value of ``num`` in ``unit``, checking the unit's dimension against the key's."""
        dim = spec.dimension
        if not self._finite(spec, num):
            return None
        if unit is None:
            # the value as written with the example's unit (a range's bound alone would be
            # half the fix: there the example stands)
            unit_of_example = spec.example.split()[-1]
            fix = (
                f"{spec.name} {num.text} {unit_of_example}"
                if spec.kind is ValueKind.QUANTITY and unit_of_example in UNITS
                else spec.example
            )
            self.report.error(
                "E104",
                f"expected a unit after {num.text}, e.g. {EXAMPLES[dim]}",
                num.number_span,
                f"'{spec.name}' in {self.owner} is {article(str(dim))}: write {fix}",
            )
            return None
        u = UNITS.get(unit)
        if u is None:
            guess = did_you_mean(unit, [n for n, x in UNITS.items() if x.dimension is dim])
            self.report.error(
                "E105",
                f"'{unit}' is not a unit: expected {article(str(dim))} unit after {num.text}, "
                f"e.g. {EXAMPLES[dim]}",
                unit_span,
                f"did you mean '{guess}'?" if guess else f"write {spec.example}",
            )
            return None
        if u.dimension is not dim:
            self.report.error(
                "E103",
                f"'{spec.name}' in {self.owner} expects {article(str(dim))}, found '{unit}' "
                f"({article(str(u.dimension))})",
                unit_span,
                f"use {article(str(dim))} unit: {EXAMPLES[dim]}",
            )
            return None
        si = u.to_si(num.value)
        limit, said = MAX_SI[dim]
        if not abs(si) <= limit:
            self.report.error(
                "E112",
                f"'{spec.name}' in {self.owner}: {num.text} {unit} is beyond the largest "
                f"{dim} atcctl handles, {said}",
                num.span,
                f"check the exponent and the unit: e.g. {spec.example}",
            )
            return None
        return si

    def _vector(self, spec: Key, v: ast.Vector) -> Vec2 | None:
        if v.unit is not None and (v.x.unit is not None or v.y.unit is not None):
            self.report.error(
                "E106",
                f"'{spec.name}' in {self.owner} has units both inside and after the parentheses",
                v.span,
                "write (x, y) UNIT or (x UNIT, y UNIT)",
            )
            return None
        x = self._si(spec, v.x, v.x.unit or v.unit, v.x.unit_span or v.unit_span)
        y = self._si(spec, v.y, v.y.unit or v.unit, v.y.unit_span or v.unit_span)
        return None if x is None or y is None else Vec2(x, y)

    def _range(self, spec: Key, r: ast.RangeValue) -> Range | None:
        if r.plus_minus and r.high.text[:1] in "+-":
            self.report.error(
                "E112",
                f"'{spec.name}' in {self.owner}: ± takes an unsigned number, found ±{r.high.text}",
                r.span,
                f"write ±{r.high.text.lstrip('+-')}, or LOW .. HIGH",
            )
            return None
        # "180 .. 220 m/s": a unit written once at the end applies to both ends.
        low = self._si(spec, r.low, r.low.unit or r.high.unit, r.low.unit_span or r.high.unit_span)
        high = self._si(
            spec, r.high, r.high.unit or r.low.unit, r.high.unit_span or r.low.unit_span
        )
        if low is None or high is None:
            return None
        if low > high:
            self.report.error(
                "E113",
                f"'{spec.name}' in {self.owner} is an empty range: {r.low.text} > {r.high.text}",
                r.span,
                "write the lower bound first: LOW .. HIGH",
            )
            return None
        return Range(low, high)


def shown(s: ast.Setting) -> str:
    """A value as a message quotes it back."""
    v = s.value
    if isinstance(v, ast.Number):
        return f"{v.text} {v.unit}" if v.unit else v.text
    if isinstance(v, ast.RangeValue):
        return f"{v.low.text} .. {v.high.text}" + (f" {v.high.unit}" if v.high.unit else "")
    return "this value"
