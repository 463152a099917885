"""One ``atcctl run`` in a process of its own, with this checkout's code, stopped at a budget:
the points of benchmarks/saving.py and benchmarks/traffic.py.

A run still going after its budget is asked to stop as Ctrl-C does (it ends its current
instant, closes its log and prints the figures of what ran) and reported as over budget; one
that has not stopped :data:`GRACE_S` later is killed. Ctrl-C at the terminal reaches the
benchmark only (the run has a session of its own), which stops the run the same way: the
outcome is then "interrupted", for the benchmark to write what ran and stop.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from atcctl.model.results import ResultDocument

ROOT = Path(__file__).resolve().parents[1]
GRACE_S = 60.0  # after the budget, how long a run may take to stop and print what ran

# this checkout's command line, whichever atcctl the environment has installed
ENTRY = "from atcctl.cli import main; main()"


def environment() -> dict[str, str]:
    """This process's environment with this checkout first on the path and BLAS on one
    thread."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


@dataclass(frozen=True)
class Outcome:
    status: str  # ok, over budget, failed, interrupted
    wall_s: float  # the process's, start to end
    result: ResultDocument | None  # None when the run printed nothing
    message: str  # the last line on stderr when not ok or nothing printed


def command(file: Path, controller: str, log: Path, extra: Sequence[str] = ()) -> list[str]:
    return [
        sys.executable,
        "-c",
        ENTRY,
        "run",
        str(file),
        "--controller",
        controller,
        *extra,
        "--json",
        "--out",
        str(log),
    ]


def run_atcctl(
    file: Path, controller: str, log: Path, budget_s: float, extra: Sequence[str] = ()
) -> Outcome:
    """``atcctl run FILE --controller C [EXTRA] --json --out LOG``; after ``budget_s`` it is
    asked to stop; on Ctrl-C too, and the outcome is "interrupted"."""
    start = time.perf_counter()
    # a session of its own: Ctrl-C at the terminal reaches this script only, which passes it on
    child = subprocess.Popen(
        command(file, controller, log, extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=environment(),
        start_new_session=True,
    )
    status = "ok"
    try:
        out, err = child.communicate(timeout=budget_s)
    except (subprocess.TimeoutExpired, KeyboardInterrupt) as e:
        status = "over budget" if isinstance(e, subprocess.TimeoutExpired) else "interrupted"
        out, err = _stop(child)
    wall_s = time.perf_counter() - start
    result = _document(out)
    if status == "ok" and child.returncode != 0:
        status = "failed"
    message = ""
    if status != "ok" or result is None:
        lines = [line for line in err.splitlines() if line.strip()]
        message = lines[-1].strip() if lines else f"exit status {child.returncode}"
    return Outcome(status, wall_s, result, message)


def _stop(child: subprocess.Popen[str]) -> tuple[str, str]:
    """Ask the run to stop as Ctrl-C does; kill it if it has not after :data:`GRACE_S`."""
    child.send_signal(signal.SIGINT)
    try:
        return child.communicate(timeout=GRACE_S)
    except subprocess.TimeoutExpired:
        child.kill()
        return child.communicate()


def _document(out: str) -> ResultDocument | None:
    try:
        doc = json.loads(out)
        return ResultDocument.from_json(doc["results"][0])
    except (ValueError, KeyError, IndexError, TypeError):
        return None
