"""A parameter sweep: one controller over a grid of ``--set NAME.KEY=V1,V2,…`` values, each point
in its own process, with SL-AC's compute as the reference of eq. 29.

Like ``atcctl.check``, this sits above the layers it joins: each point is compiled and linted
(``lang``, ``lint``) and then run (``sim``).

The points are independent runs of the same file with some settings replaced (``Override``), so
the grid can run in parallel; results come back in grid order whatever order they finish in.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atcctl.check import check_source
from atcctl.lang.compile import Override
from atcctl.model.resolve import derive_controller
from atcctl.sim.results import reduction, result_document
from atcctl.sim.run import run

REFERENCE = "sl-ac"


class SweepError(Exception):
    """A --set that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class Axis:
    name: str  # the block: a layer, controller, aircraft or forbidden area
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
    result: dict[str, Any] | None  # the result document, None when the point failed
    errors: list[str] = field(default_factory=list)  # why it failed


def run_point(
    source: str, path: str, controller: str, point: Point, log: Path | None
) -> PointResult:
    """One grid point, in a worker process: its own scenario, its own run, its own log."""
    report = check_source(source, path, point.overrides)
    if report.scenario is None:
        return PointResult(
            point, None, [f"{d.code}: {d.message}" for d in report.diagnostics if d.is_error]
        )
    spec = derive_controller(report.scenario, controller)
    if spec is None:
        return PointResult(point, None, [f"no controller '{controller}' at this point"])
    outcome = run(
        report.scenario,
        spec,
        log,
        overrides=[
            {"name": o.name, "keys": list(o.keys), "value": o.value} for o in point.overrides
        ],
    )
    doc = result_document(outcome.metrics, spec.name, spec.derived_from, str(log) if log else None)
    return PointResult(point, doc, [])


@dataclass(frozen=True)
class SweepResult:
    axes: list[Axis]
    points: list[PointResult]  # in grid order; an interrupted sweep lists those that ran
    references: dict[str, PointResult]  # by SL-AC configuration
    interrupted: bool = False


def _reference_key(source: str, path: str, point: Point) -> str | None:
    report = check_source(source, path, point.overrides)
    if report.scenario is None:
        return None
    reference = derive_controller(report.scenario, REFERENCE)
    return repr(reference.layers) if reference is not None else None


def sweep(
    source: str,
    path: str,
    controller: str,
    axes: Sequence[Axis],
    jobs: int,
    log_dir: Path | None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """The grid's points and their SL-AC references, all in one pool: they run under the same
    load, so eq. 29 compares like with like. Ctrl-C cancels what has not started; the runs that
    are going stop at their next instant (their logs are finished) and the sweep returns what
    it has, marked interrupted."""
    points = grid(axes)
    stem = Path(path).stem

    def log_for(name: str, point: Point) -> Path | None:
        return log_dir / f"{stem}.sweep.{name}.{point.index:03d}.mcap" if log_dir else None

    keys = {p.index: _reference_key(source, path, p) for p in points}
    wanted: dict[str, Point] = {}
    for p in points:
        key = keys[p.index]
        if key is not None and key not in wanted:
            wanted[key] = p
    results: dict[int, PointResult] = {}
    references: dict[str, PointResult] = {}
    interrupted = False
    pool = ProcessPoolExecutor(max_workers=max(1, jobs))
    try:
        futures: dict[Future[PointResult], tuple[str, Any]] = {}
        for p in points:
            futures[pool.submit(run_point, source, path, controller, p, log_for(controller, p))] = (
                "point",
                p.index,
            )
        if controller != REFERENCE:
            for key, p in wanted.items():
                futures[
                    pool.submit(run_point, source, path, REFERENCE, p, log_for(REFERENCE, p))
                ] = ("reference", key)
        for done, future in enumerate(as_completed(futures), start=1):
            kind, key = futures[future]
            r = future.result()
            if kind == "point":
                results[key] = r
            else:
                references[key] = r
            if progress is not None:
                progress(done, len(futures))
    except KeyboardInterrupt:
        interrupted = True
        pool.shutdown(wait=True, cancel_futures=True)
        for future, (kind, key) in futures.items():
            if future.done() and not future.cancelled() and future.exception() is None:
                (results if kind == "point" else references)[key] = future.result()
    finally:
        pool.shutdown(wait=True)
    if controller == REFERENCE:
        for key, p in wanted.items():
            if p.index in results:
                references[key] = results[p.index]
    ordered = [results[p.index] for p in points if p.index in results]
    for r in ordered:
        ref = references.get(keys[r.point.index] or "")
        if r.result is not None and ref is not None and ref.result is not None:
            r.result["reduction_vs_sl_ac"] = reduction(
                ref.result["compute"]["total_s"], r.result["compute"]["total_s"]
            )
    return SweepResult(list(axes), ordered, references, interrupted)
