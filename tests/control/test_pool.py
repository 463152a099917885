"""The solver processes of ``--workers``: the bits a solve in this process gives, in the batch's
order; a solve's error raised where a serial solve would raise it; nothing left running."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from atcctl.control import pool as pool_module
from atcctl.control.pool import SolveJob, SolvePool, WorkerLost, usable_cores
from atcctl.control.sqp import SqpOptions, SqpResult, solve
from tests.control.conftest import EAST, KM, WEST, make_ocp

TIMES = {f.name for f in fields(SqpResult) if f.name.endswith("_time")}
OPTIONS = SqpOptions()
# three aircraft alone, each toward a forbidden area in its way: a few SQP iterations each
JOBS = [
    SolveJob(
        make_ocp(
            [0.0, y * KM, 200.0, EAST],
            [300 * KM, y * KM],
            horizon=8,
            centers=[[40 * KM, (y + 2) * KM]],
            radii=[10 * KM],
        ),
        None,
        None,
    )
    for y in (0.0, 40.0, 80.0)
]


def assert_same_bits(a: SqpResult, b: SqpResult) -> None:
    """Equal in every field but the measured times, arrays to the last bit."""
    for f in fields(SqpResult):
        if f.name in TIMES:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


def _out_of_memory_on_the_second(ocp: Any, guess: Any, options: Any, costates: Any) -> SqpResult:
    """In place of sqp.solve in a worker (module-level: it is sent by name)."""
    if ocp.x0[0, 1] == 40 * KM:
        raise MemoryError("Unable to allocate 7.70 GiB for an array")
    return solve(ocp, guess, options, costates)


def _die(ocp: Any, guess: Any, options: Any, costates: Any) -> SqpResult:
    os._exit(1)


def _blas_threads() -> str | None:
    return os.environ.get("OPENBLAS_NUM_THREADS")


def _ctrl_c_ignored() -> bool:
    return signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_a_pool_needs_a_worker() -> None:
    for n in (0, -1):
        with pytest.raises(ValueError, match=f"expected at least 1 worker, found {n}"):
            SolvePool(n)
    assert usable_cores() >= 1


def test_one_worker_solves_in_this_process() -> None:
    with SolvePool(1) as pool:
        results = pool.solve_all(JOBS, OPTIONS)
        assert not multiprocessing.active_children()
    for job, result in zip(JOBS, results, strict=True):
        assert_same_bits(result, solve(job.ocp, job.guess, OPTIONS, job.costates))


def test_a_batch_of_one_is_solved_in_this_process() -> None:
    with SolvePool(2) as pool:
        (result,) = pool.solve_all(JOBS[:1], OPTIONS)
        assert not multiprocessing.active_children()
    assert_same_bits(result, solve(JOBS[0].ocp, None, OPTIONS, None))


@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_workers_give_the_bits_of_a_solve_here_in_the_batch_s_order(start_method: str) -> None:
    """Under spawn too: what a worker runs and is sent pickles, and a fresh interpreter gives
    the same bits."""
    if start_method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {start_method} here")
    here = [solve(job.ocp, job.guess, OPTIONS, job.costates) for job in JOBS]
    assert all(r.ok for r in here) and max(r.iterations for r in here) > 1
    with SolvePool(2, start_method) as pool:
        there = pool.solve_all(JOBS, OPTIONS)
        again = pool.solve_all(JOBS[::-1], OPTIONS)
        assert len(multiprocessing.active_children()) == 2
    assert not multiprocessing.active_children()
    for a, b, c in zip(here, there, again[::-1], strict=True):
        assert_same_bits(a, b)
        assert_same_bits(a, c)


def two_head_on_pairs(gap_km: float) -> Any:
    """One problem with separation: two head-on pairs, the second ``gap_km`` north of the
    first (as tests/control/test_sqp.py's)."""
    x0 = [[0, 0, 200, EAST], [100 * KM, 0, 200, WEST]]
    x0 += [[x, y + gap_km * KM, v, h] for x, y, v, h in x0]
    targets = [[100 * KM, 0.0], [0.0, 0.0], [100 * KM, gap_km * KM], [0.0, gap_km * KM]]
    return make_ocp(x0, targets, horizon=12, separation_m=9260.0)


def test_one_problem_s_conflict_clusters_are_solved_on_the_workers_to_the_same_bits() -> None:
    """sqp.solve's clusters, each round a batch: the two pairs far apart are two clusters, one
    to each worker, and the result is the bits of the clusters solved here."""
    ocp = two_head_on_pairs(200.0)
    here = solve(ocp, None, OPTIONS)
    sizes: list[int] = []
    with SolvePool(2) as pool:

        def clusters(jobs: Any, options: SqpOptions) -> list[SqpResult]:
            sizes.append(len(jobs))
            return pool.solve_clusters(jobs, options)

        there = solve(ocp, None, OPTIONS, None, clusters)
        assert len(multiprocessing.active_children()) == 2
    assert sizes == [2] and here.ok and here.iterations > 2
    assert_same_bits(here, there)


def test_workers_keep_blas_single_threaded_and_leave_ctrl_c_to_the_parent() -> None:
    with SolvePool(2) as pool:
        executor = pool._started()
        assert executor.submit(_blas_threads).result() == "1"
        assert executor.submit(_ctrl_c_ignored).result()


def test_a_solve_s_error_is_raised_at_its_job(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pool_module, "solve", _out_of_memory_on_the_second)
    with SolvePool(2) as pool, pytest.raises(MemoryError, match=r"7\.70 GiB"):
        pool.solve_all(JOBS, OPTIONS)
    assert not multiprocessing.active_children()


def test_a_worker_that_dies_is_a_lost_worker(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pool_module, "solve", _die)
    with SolvePool(2) as pool, pytest.raises(WorkerLost, match="ended in the middle of a solve"):
        pool.solve_all(JOBS, OPTIONS)
    assert not multiprocessing.active_children()


KILLED_PARENT = """
import os, signal
from atcctl.control.pool import SolvePool
from atcctl.control.sqp import SqpOptions
from tests.control.test_pool import JOBS
pool = SolvePool(2)
pool.solve_all(JOBS, SqpOptions())
print(" ".join(str(p) for p in pool._started()._processes), flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def _gone(pid: int) -> bool:
    """Ended (a zombie no parent has reaped yet counts as ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_workers_end_when_their_parent_is_killed() -> None:
    root = Path(__file__).resolve().parents[2]
    env = os.environ | {"PYTHONPATH": str(root)}
    done = subprocess.run(
        [sys.executable, "-c", KILLED_PARENT], capture_output=True, text=True, env=env, cwd=root
    )
    assert done.returncode == -signal.SIGKILL, done.stderr
    pids = [int(p) for p in done.stdout.split()]
    assert len(pids) == 2
    deadline = time.monotonic() + 10
    while not all(_gone(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(_gone(p) for p in pids)
