"""Wall-clock benchmark of whole runs, split into solver time and everything else: run by hand,

    python benchmarks/wall.py                  # each case 3 times, after one warm-up run
    python benchmarks/wall.py -n 5             # 5 times
    python benchmarks/wall.py --profile        # then cProfile one run of each case

Each repetition is one call of :func:`atcctl.sim.run.run` with an MCAP log (the scenario is
compiled once, outside the timing), as ``atcctl run FILE --controller NAME --out LOG`` does it.
The solver time of a run is the sum of ``total_time_s`` over its ``/atcctl/solve`` messages (read
back from the log); the rest is the wall time of the run minus that: the plant, the log, the
scene updates and the metrics. Medians over the repetitions are printed per case.

The machine may be shared and noisy: compare numbers from runs in one session only.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from atcctl.check import check_file
from atcctl.io.mcap_log import read_log
from atcctl.model.resolve import derive_controller
from atcctl.model.scenario import Controller, Scenario
from atcctl.sim.run import run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CASES: tuple[tuple[str, str], ...] = (
    ("scenario1_static.atc", "blc"),
    ("scenario1_static.atc", "sl-rc"),
    ("head_on.atc", "blc-sep"),
)


@dataclass(frozen=True)
class Timing:
    wall_s: float
    solver_s: float

    @property
    def rest_s(self) -> float:
        return self.wall_s - self.solver_s


def _load(file: str, controller: str) -> tuple[Scenario, Controller]:
    report = check_file(EXAMPLES / file)
    if report.scenario is None:
        raise SystemExit(f"{file} does not compile")
    spec = derive_controller(report.scenario, controller)
    if spec is None:
        raise SystemExit(f"{file} has no controller {controller}")
    return report.scenario, spec


def _once(scenario: Scenario, spec: Controller, log: Path) -> Timing:
    start = time.perf_counter()
    run(scenario, spec, log)
    wall = time.perf_counter() - start
    solver = sum(float(s.total_time_s) for s in read_log(log).solves)
    return Timing(wall, solver)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=3, help="repetitions per case (default 3)")
    parser.add_argument("--profile", action="store_true", help="cProfile one run of each case")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run.mcap"
        loaded = [(f"{file} {name}", *_load(file, name)) for file, name in CASES]
        _once(loaded[-1][1], loaded[-1][2], log)  # warm-up: imports, caches
        print(f"{'case':<28} {'wall s':>8} {'solver s':>9} {'rest s':>8}   (median of {args.n})")
        for label, scenario, spec in loaded:
            timings = [_once(scenario, spec, log) for _ in range(args.n)]
            wall = statistics.median(t.wall_s for t in timings)
            solver = statistics.median(t.solver_s for t in timings)
            rest = statistics.median(t.rest_s for t in timings)
            print(f"{label:<28} {wall:8.3f} {solver:9.3f} {rest:8.3f}", flush=True)
        if args.profile:
            for label, scenario, spec in loaded:
                profiler = cProfile.Profile()
                profiler.runcall(run, scenario, spec, log)
                out = io.StringIO()
                pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(30)
                print(f"\n--- {label}\n{out.getvalue()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
