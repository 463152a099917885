"""The syntax tree of a scenario file: what was written, where, before any meaning is given."""

from __future__ import annotations

from dataclasses import dataclass

from atcctl.diagnostics import Span


def join(a: Span, b: Span) -> Span:
    return Span(a.path, a.line, a.column, b.end_line, b.end_column)


@dataclass(frozen=True)
class Number:
    value: float
    text: str
    unit: str | None
    span: Span  # the number and its unit
    number_span: Span
    unit_span: Span | None


@dataclass(frozen=True)
class Vector:
    x: Number
    y: Number
    unit: str | None  # a unit after the parenthesis applies to both coordinates
    unit_span: Span | None
    span: Span


@dataclass(frozen=True)
class RangeValue:
    low: Number
    high: Number
    plus_minus: bool  # written ±X: low is -X
    span: Span


@dataclass(frozen=True)
class Word:
    name: str
    span: Span


Value = Number | Vector | RangeValue | Word


@dataclass(frozen=True)
class Body:
    settings: tuple[Setting, ...]
    span: Span  # from '{' to '}'


@dataclass(frozen=True)
class Setting:
    key: str
    key_span: Span
    value: Value | Body
    span: Span


@dataclass(frozen=True)
class Block:
    kind: str
    kind_span: Span
    name: str | None
    name_span: Span | None
    title: str | None  # the scenario block's quoted title
    extends: str | None
    extends_span: Span | None
    body: Body
    span: Span

    @property
    def head_span(self) -> Span:
        """The block's name (or its kind when it has none): where diagnostics about it point."""
        return self.name_span or self.kind_span

    @property
    def label(self) -> str:
        return f"{self.kind} {self.name}" if self.name else self.kind
