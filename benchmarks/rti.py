"""Is real-time iteration worth having? Runs every controller of every example twice, with the
layers' SQP as written and in RTI mode, and compares the flown paths, the losses of separation and
the solver's CPU time: run by hand,

    python benchmarks/rti.py
    python benchmarks/rti.py --examples head_on scenario5_two_aircraft --controllers blc sl-ac
    python benchmarks/rti.py --json /tmp/rti.json

The controllers of an example are those it defines, in the file's order, then those it can derive
(sl-ac, sl-rc, sl-dc from its only bi-level controller) that it does not define. The RTI run is the
same compiled controller with every layer's ``sqp`` settings at ``mode rti`` (docs/control.md,
"Real-time iteration"): one QP per solve, no retries. Nothing else changes, and both runs are
deterministic.

Per run: each aircraft's flown path length (on the plant path, as `atcctl run` reports it), the
largest relative path difference RTI against full over the aircraft, the LoS interval and
intrusion counts, arrivals, the solves and SQP iterations (a solve of independent conflict
clusters iterates each cluster: RTI's one QP is per cluster), the solving thread's CPU time of
each mode, and the CPU ratio RTI/full. A run passes when every aircraft's path is within 1 % of
full's and RTI has no more LoS intervals than full. CPU times are this shared machine's; the
ratio is the figure.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from checkout import describe

from atcctl.check import check_file
from atcctl.model.resolve import DERIVABLE, derive_controller
from atcctl.model.scenario import BiLevel, Controller, Layer, Scenario, SingleLevel, SqpMode
from atcctl.sim.run import RunResult, run

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
PATH_TOLERANCE = 0.01  # RTI's paths within 1 % of full's


def controller_names(scenario: Scenario) -> list[str]:
    """The controllers the file defines, then those it can derive and does not define."""
    names = [c.name for c in scenario.controllers]
    derived = [n for n in DERIVABLE if n not in names and derive_controller(scenario, n)]
    return names + derived


def rti_layer(layer: Layer) -> Layer:
    return replace(layer, sqp=replace(layer.sqp, mode=SqpMode.RTI))


def with_rti(spec: Controller) -> Controller:
    """``spec`` with every layer's SQP in real-time-iteration mode."""
    if isinstance(spec, SingleLevel):
        return replace(spec, layer=rti_layer(spec.layer))
    assert isinstance(spec, BiLevel)
    return replace(
        spec, global_layer=rti_layer(spec.global_layer), local_layer=rti_layer(spec.local_layer)
    )


@dataclass(frozen=True)
class Figures:
    """One closed-loop run's figures."""

    modes: tuple[str, ...]  # each layer's sqp mode, as run
    paths_m: tuple[float, ...]  # each aircraft's flown path length
    los: int  # loss-of-separation intervals
    intrusions: int  # intervals inside a forbidden area
    arrived: int
    aircraft: int
    qps: int  # SQP iterations over all solves (each cluster of a solve its own)
    solves: int
    cpu_s: float  # CPU time of the solving thread, all solves
    wall_s: float  # the whole run's wall time
    interrupted: bool


def figures(result: RunResult, wall_s: float) -> Figures:
    m = result.metrics
    return Figures(
        modes=tuple(str(layer.sqp.mode) for layer in result.controller.layers),
        paths_m=tuple(a.path_length_m for a in m.aircraft),
        los=len(m.los_events),
        intrusions=len(m.intrusions),
        arrived=sum(a.arrival_time_s is not None for a in m.aircraft),
        aircraft=len(m.aircraft),
        qps=sum(layer.sqp_iterations for layer in m.compute.layers),
        solves=m.compute.solves,
        cpu_s=m.compute.cpu_total_s,
        wall_s=wall_s,
        interrupted=m.interrupted or result.interrupted,
    )


def relative_difference(full_m: float, rti_m: float) -> float:
    if full_m == rti_m:
        return 0.0
    return abs(rti_m - full_m) / full_m if full_m > 0 else math.inf


@dataclass(frozen=True)
class Comparison:
    example: str
    controller: str
    full: Figures | None
    rti: Figures | None
    error: str | None = None  # why a run did not produce figures

    @property
    def path_difference(self) -> float:
        """The largest relative path difference RTI against full over the aircraft."""
        if self.full is None or self.rti is None:
            return math.nan
        pairs = zip(self.full.paths_m, self.rti.paths_m, strict=True)
        return max((relative_difference(a, b) for a, b in pairs), default=0.0)

    @property
    def new_los(self) -> int:
        """LoS intervals RTI has beyond full's."""
        if self.full is None or self.rti is None:
            return 0
        return max(0, self.rti.los - self.full.los)

    @property
    def cpu_ratio(self) -> float:
        if self.full is None or self.rti is None or not self.full.cpu_s > 0:
            return math.nan
        return self.rti.cpu_s / self.full.cpu_s

    @property
    def passes(self) -> bool:
        return (
            self.error is None
            and self.path_difference <= PATH_TOLERANCE
            and self.new_los == 0
            and not (self.full and self.full.interrupted)
            and not (self.rti and self.rti.interrupted)
        )

    def verdict(self) -> str:
        label = f"{self.example} {self.controller}"
        if self.error is not None:
            return f"  {label}: did not run ({self.error}): within 1 % of path and no new LoS: no"
        assert self.full is not None and self.rti is not None
        notes = []
        if self.rti.arrived < self.full.arrived:
            notes.append(f"{self.full.arrived - self.rti.arrived} fewer arrived")
        if self.rti.intrusions > self.full.intrusions:
            notes.append(f"{self.rti.intrusions - self.full.intrusions} more intrusions")
        if self.full.interrupted or self.rti.interrupted:
            notes.append("interrupted")
        return (
            f"  {label}: largest path difference {100 * self.path_difference:.3f} %, "
            f"{self.new_los} new LoS, CPU RTI/full {self.cpu_ratio:.2f}: within 1 % of path and "
            f"no new LoS: {'yes' if self.passes else 'no'}"
            + (f" ({'; '.join(notes)})" if notes else "")
        )

    def to_json(self) -> dict[str, Any]:
        def finite(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "example": self.example,
            "controller": self.controller,
            "full": None if self.full is None else asdict(self.full),
            "rti": None if self.rti is None else asdict(self.rti),
            "error": self.error,
            "path_difference": finite(self.path_difference),
            "new_los": self.new_los,
            "cpu_ratio": finite(self.cpu_ratio),
            "passes": self.passes,
        }


def run_once(scenario: Scenario, spec: Controller) -> Figures:
    start = time.perf_counter()
    result = run(scenario, spec)
    return figures(result, time.perf_counter() - start)


def compare(example: str, scenario: Scenario, name: str) -> Comparison:
    spec = derive_controller(scenario, name)
    if spec is None:
        return Comparison(example, name, None, None, "no such controller")
    try:
        full = run_once(scenario, spec)
        rti = run_once(scenario, with_rti(spec))
    except Exception as e:  # a failed run is a figure here, not the end of the benchmark
        return Comparison(example, name, None, None, f"{type(e).__name__}: {e}")
    return Comparison(example, name, full, rti)


def header(width: int) -> str:
    return (
        f"{'example':<24} {'controller':<{width}} {'mode':<5} {'paths (km)':<36} {'LoS':>4} "
        f"{'intr':>4} {'arrived':>7} {'solves':>6} {'iters':>6} {'CPU (s)':>8}"
    )


def rows(c: Comparison, width: int) -> list[str]:
    out = []
    for mode, f in (("full", c.full), ("rti", c.rti)):
        if f is None:
            continue
        paths = " ".join(f"{p / 1000:.3f}" for p in f.paths_m)
        first = mode == "full"
        out.append(
            f"{c.example if first else '':<24} {c.controller if first else '':<{width}} "
            f"{mode:<5} {paths:<36} {f.los:>4} {f.intrusions:>4} "
            f"{f'{f.arrived}/{f.aircraft}':>7} {f.solves:>6} {f.qps:>6} {f.cpu_s:>8.2f}"
        )
    return out


def examples_chosen(only: Sequence[str] | None) -> list[Path]:
    found = sorted(EXAMPLES.glob("*.atc"))
    if not only:
        return found
    wanted = {Path(n).stem for n in only}
    unknown = wanted - {e.stem for e in found}
    if unknown:
        raise SystemExit(f"no such example: {', '.join(sorted(unknown))}")
    return [e for e in found if e.stem in wanted]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--examples", nargs="+", help="example names (head_on or head_on.atc)")
    parser.add_argument("--controllers", nargs="+", help="only these controllers")
    parser.add_argument("--json", metavar="OUT", help="write the figures as JSON to OUT")
    args = parser.parse_args(argv)
    commit = describe(ROOT)
    start = time.perf_counter()
    cases: list[tuple[str, Scenario, str]] = []
    for path in examples_chosen(args.examples):
        report = check_file(path)
        if report.scenario is None:
            print(f"{path.name} does not compile", file=sys.stderr)
            return 2
        cases += [
            (path.stem, report.scenario, name)
            for name in controller_names(report.scenario)
            if not args.controllers or name in args.controllers
        ]
    width = max([len("controller"), *(len(name) for _, _, name in cases)])
    top = header(width)
    print(top)
    print("-" * len(top))
    comparisons: list[Comparison] = []
    for example, scenario, name in cases:
        c = compare(example, scenario, name)
        comparisons.append(c)
        for line in rows(c, width):
            print(line)
        print(c.verdict(), flush=True)
    total = time.perf_counter() - start
    passed = [c for c in comparisons if c.passes]
    print("-" * len(top))
    print(
        f"{len(passed)} of {len(comparisons)} runs within 1 % of path and no new LoS under RTI "
        f"({total:.0f} s on {os.cpu_count()} cores, {platform.machine()}, "
        f"Python {platform.python_version()}, commit {commit})"
    )
    failed = [c for c in comparisons if not c.passes]
    if failed:
        print("not passing: " + ", ".join(f"{c.example} {c.controller}" for c in failed))
    ratios = [c.cpu_ratio for c in comparisons if math.isfinite(c.cpu_ratio)]
    if ratios:
        full = sum(c.full.cpu_s for c in comparisons if c.full and c.rti)
        rti = sum(c.rti.cpu_s for c in comparisons if c.full and c.rti)
        print(
            f"CPU RTI/full: {min(ratios):.2f} to {max(ratios):.2f} per run, "
            f"{rti:.1f} s against {full:.1f} s in all ({rti / full:.2f})"
        )
    if args.json:
        doc = {
            "commit": commit,
            "seconds": total,
            "path_tolerance": PATH_TOLERANCE,
            "runs": [c.to_json() for c in comparisons],
            "passed": len(passed),
        }
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
