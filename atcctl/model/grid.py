"""A sweep's grid and what it gives, as data: the ``--set NAME.KEY=V1,V2,…`` axes, their points
(each the scenario with some settings replaced) and each point's result. The runner is
atcctl/sweep.py; the sweep plot and the CLI read these."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from atcctl.diagnostics import did_you_mean
from atcctl.model.overrides import Override
from atcctl.model.results import ResultDocument
from atcctl.model.scenario import Aircraft, ForbiddenArea, Scenario

REFERENCE = "sl-ac"  # the controller eq. 29 compares every point with


class SweepError(Exception):
    """A --set that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class Axis:
    name: str  # the block: a layer, controller, aircraft, forbidden area or generator
    keys: tuple[str, ...]  # the setting's path in it
    values: tuple[str, ...]

    @property
    def label(self) -> str:
        return f"{self.name}.{'.'.join(self.keys)}"


def split_values(text: str) -> list[str]:
    """``60,90,120`` → three values; commas inside parentheses belong to a vector."""
    values, depth, current = [], 0, ""
    for char in text:
        if char == "," and depth == 0:
            values.append(current.strip())
            current = ""
            continue
        depth += {"(": 1, ")": -1}.get(char, 0)
        current += char
    values.append(current.strip())
    return [v for v in values if v]


def parse_axis(text: str) -> Axis:
    target, sep, values = text.partition("=")
    parts = target.strip().split(".")
    if not sep or len(parts) < 2 or not all(parts) or not split_values(values):
        raise SweepError(
            f"--set {text!r}: expected NAME.KEY=V1,V2,… (e.g. rough.period=60,120 or "
            "blc.setpoints.radius=5km,10km)"
        )
    return Axis(parts[0], tuple(parts[1:]), tuple(split_values(values)))


def parse_axes(texts: Sequence[str]) -> list[Axis]:
    """Every ``--set`` of a sweep: each axis once, each value once on its axis."""
    axes = [parse_axis(t) for t in texts]
    labels = [a.label for a in axes]
    if len(set(labels)) < len(labels):
        twice = next(label for label in labels if labels.count(label) > 1)
        raise SweepError(f"--set {twice} is given twice; give its values once, comma-separated")
    for axis in axes:
        if len(set(axis.values)) < len(axis.values):
            raise SweepError(f"--set {axis.label} repeats a value: {', '.join(axis.values)}")
    return axes


def check_names(axes: Iterable[Axis], scenario: Scenario) -> None:
    """Each axis names a block of ``scenario``: a layer, controller, aircraft, forbidden area or
    generator; not an aircraft or area a generator made, which has no block to set."""
    made = {id(one): g.spec for g in scenario.generators for one in (*g.aircraft, *g.forbidden)}
    declared: list[Aircraft | ForbiddenArea] = [*scenario.aircraft, *scenario.forbidden]
    by_name = {one.name: made[id(one)] for one in declared if id(one) in made}
    names = {b.name for b in scenario.layers} | {c.name for c in scenario.controllers}
    names |= {one.name for one in declared if id(one) not in made}
    names |= {g.spec.name for g in scenario.generators}
    for axis in axes:
        spec = by_name.get(axis.name)
        if spec is not None and axis.name not in names:
            raise SweepError(
                f"--set {axis.label}: {axis.name} is made by {spec.kind} {spec.name}, which has "
                f"the settings: set {spec.name}.KEY (e.g. {spec.name}.speed), or write the "
                f"aircraft out with atcctl expand"
            )
        if axis.name not in names:
            guess = did_you_mean(axis.name, names)
            raise SweepError(
                f"--set {axis.label}: the file has no block named '{axis.name}'"
                + (f"; did you mean '{guess}'?" if guess else "")
            )


@dataclass(frozen=True)
class Point:
    index: int
    settings: tuple[tuple[str, str], ...]  # (axis label, value)
    overrides: tuple[Override, ...]


def grid(axes: Sequence[Axis]) -> list[Point]:
    points = []
    for index, combo in enumerate(itertools.product(*(a.values for a in axes))):
        points.append(
            Point(
                index,
                tuple((a.label, v) for a, v in zip(axes, combo, strict=True)),
                tuple(Override(a.name, a.keys, v) for a, v in zip(axes, combo, strict=True)),
            )
        )
    return points


@dataclass(frozen=True)
class PointResult:
    point: Point
    result: ResultDocument | None  # None when the point failed
    errors: list[str] = field(default_factory=list)  # why it failed


@dataclass(frozen=True)
class SweepResult:
    axes: list[Axis]
    points: list[PointResult]  # in grid order; an interrupted sweep lists those that ran
    references: dict[str, PointResult]  # by SL-AC configuration
    interrupted: bool = False
