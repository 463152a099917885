"""Calibration of lint's problem-size estimate (atcctl/model/size.py, lint codes W260 and E261):
run by hand,

    python benchmarks/size.py            # every case, each in a process of its own (~3 min)
    python benchmarks/size.py --case 3   # one case, in this process

Each case is a generated scenario (``scenario_text``): aircraft on a circle converging on its
centre, optionally with separation and a grid of forbidden circles. The case runs its layer for a
few periods through ``atcctl.sim.run`` (warm solves, as a run does them) and prints the measured
mean solve time and peak resident memory beside the estimate. A case that is estimated beyond
lint's hard memory limit is not run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as benchmarks/sqp.py: 2 shared cores

import argparse
import json
import math
import resource
import subprocess
import sys
from dataclasses import dataclass

from atcctl.check import check_source
from atcctl.model.size import layer_size


@dataclass(frozen=True)
class Case:
    aircraft: int
    horizon: int
    separation: bool
    circles: int = 0
    periods: int = 4  # solves per aircraft group

    @property
    def name(self) -> str:
        sep = " sep" if self.separation else ""
        circles = f" {self.circles} circles" if self.circles else ""
        return f"{self.aircraft} ac N={self.horizon}{sep}{circles}"


def scenario_text(
    aircraft: int,
    horizon: int,
    separation: bool,
    circles: int = 0,
    period: str = "30 s",
    duration: str = "",
) -> str:
    """``aircraft`` on a circle of max(40 km, 2 km per aircraft) flying through its centre (to
    twice as far beyond it), a layer of ``horizon`` steps, and ``circles`` forbidden circles of
    1 km on a 4 km grid east of every path and destination."""
    radius = max(40.0, 2.0 * aircraft)
    length = f"duration {duration}" if duration else ""
    lines = [f'scenario "size" {{ step 1 s  separation 5 nm  {length} }}']
    for i in range(aircraft):
        bearing = 2 * math.pi * i / aircraft
        x, y = radius * math.sin(bearing), radius * math.cos(bearing)
        heading = (math.degrees(bearing) + 180) % 360
        lines.append(
            f"aircraft A{i} {{ position ({x:.3f}, {y:.3f}) km  heading {heading:.3f} deg  "
            f"speed 200 m/s  destination ({-2 * x:.3f}, {-2 * y:.3f}) km }}"
        )
    side = math.ceil(math.sqrt(circles))
    for c in range(circles):
        cx, cy = 2 * radius + 20 + 4 * (c % side), 4 * (c // side) - 2 * side
        lines.append(f"forbidden F{c} {{ center ({cx}, {cy}) km  radius 1 km }}")
    lines.append(
        f"layer main {{ period {period}  horizon {horizon}  speed 180..200 m/s  accel ±0.25 m/s2 "
        f"turn ±0.5 deg/s  weights {{ destination 1e-4 }}  "
        f"separation {'on' if separation else 'off'} }}"
    )
    lines.append("controller main { layer main }")
    return "\n".join(lines) + "\n"


CASES = (
    Case(1, 15, False),
    Case(1, 60, False),
    Case(1, 200, False),
    Case(10, 15, True),
    Case(10, 60, True),
    Case(30, 15, True),
    Case(20, 60, True),
    Case(50, 15, True, periods=2),
    Case(1, 15, False, circles=100),
    Case(1, 15, False, circles=400),
    Case(1, 30, False, circles=1000, periods=1),
)


def measure(case: Case) -> dict[str, float | str]:
    from atcctl.sim.run import run

    text = scenario_text(case.aircraft, case.horizon, case.separation, case.circles)
    report = check_source(text, "size.atc")
    scenario = report.scenario
    assert scenario is not None, [d.message for d in report.diagnostics]
    spec = scenario.controllers[0]
    estimate = layer_size(scenario, spec, spec.layers[0])
    assert estimate is not None
    period_ms = spec.layers[0].period_ms
    duration = f"{case.periods * period_ms // 1000} s"
    scenario = check_source(
        scenario_text(case.aircraft, case.horizon, case.separation, case.circles, "30 s", duration),
        "size.atc",
    ).scenario
    assert scenario is not None
    result = run(scenario, scenario.controllers[0])
    times = [s.total_time_s for s in result.solves]
    iterations = [s.iterations for s in result.solves]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    return {
        "case": case.name,
        "kkt": estimate.kkt_nonzeros,
        "fill": estimate.fill,
        "est_s": estimate.seconds,
        "meas_s": max(times),
        "mean_s": sum(times) / len(times),
        "qps": sum(iterations) / len(iterations),
        "est_mib": estimate.memory_bytes / 2**20,
        "meas_mib": peak / 2**20,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", type=int)
    args = parser.parse_args()
    if args.case is not None:
        print(json.dumps(measure(CASES[args.case])))
        return
    print(
        f"{'case':28} {'KKT nnz':>10} {'fill':>10} {'est s':>8} {'mean s':>8} {'max s':>8} "
        f"{'QPs':>5} {'est MiB':>8} {'peak MiB':>8}"
    )
    for i in range(len(CASES)):
        out = subprocess.run(
            [sys.executable, __file__, "--case", str(i)], capture_output=True, text=True
        )
        if out.returncode:
            print(f"{CASES[i].name:28} failed: {out.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(out.stdout)
        print(
            f"{r['case']:28} {r['kkt']:>10,} {r['fill']:>10,} {r['est_s']:>8.3f} "
            f"{r['mean_s']:>8.3f} {r['meas_s']:>8.3f} {r['qps']:>5.1f} {r['est_mib']:>8.0f} "
            f"{r['meas_mib']:>8.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
