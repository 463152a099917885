"""The processes that solve one period's independent layer problems at once (``--workers N``).

Given the setpoints, a local layer with separation off (and a single-level layer without it)
solves one problem per aircraft each period, and none of them depends on another. A
:class:`SolvePool` solves such a batch on worker processes. The SQP is a pure function of what
it is given (the problem, the warm start, the options, the costates), so a worker returns the
bits this process would have computed: the warm starts stay with the caller's ``LayerSolver``,
and the results come back in the order of the batch, whichever worker finished first.

A layer with separation on is one problem for all its aircraft, solved in this process; but
``sqp.solve`` splits it into independent conflict clusters, and each round of those is a batch
too (:meth:`SolvePool.solve_clusters`, given to ``sqp.solve`` as its ``clusters``): the SQP puts
the clusters' results together here, in their order. With one worker, or a batch of one problem,
nothing leaves this process.

The pool is made once per run and closed at its end; its processes start with the first batch
that needs them. They start by ``fork`` where there is one (at once, from this process as it
is), else by ``spawn``; what they run is module-level and what they are sent pickles (the
``Ocp`` dataclass, numpy arrays, the options), so either works. BLAS stays single-threaded in
them: a forked worker is this process, whose BLAS ``atcctl/__init__.py`` configured, and a
spawned one inherits the environment variable that does it.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing.connection import wait
from types import TracebackType

from atcctl.control.ocp import Array, Ocp
from atcctl.control.sqp import ClusterJob, SqpOptions, SqpResult, solve, solve_cluster

_Job = tuple[Ocp, Array | None, Array | None]  # a problem, its start plan and costates
# sqp.solve, or sqp.solve_cluster: (problem, start plan, options, costates) → result
_Solve = Callable[[Ocp, Array | None, SqpOptions, Array | None], SqpResult]


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class SolveJob:
    """One problem of a batch: what ``sqp.solve`` is called with, the options aside."""

    ocp: Ocp
    guess: Array | None
    costates: Array | None


class WorkerLost(Exception):
    """A worker process ended in the middle of a solve (killed, say by the out-of-memory killer,
    or crashed in a QP backend's native code)."""


def _start_worker() -> None:
    """Each worker's start: Ctrl-C is the parent's to handle (it reaches the whole process
    group, and the run decides when to stop; a worker that took it would break the pool); the
    standard streams are the real ones, not a progress bar's wrappers inherited by fork; and
    the worker ends when its parent does, however the parent ended (a pool's idle workers
    otherwise wait for work forever once the parent is killed)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_end_with, args=(parent.sentinel,), daemon=True).start()


def _end_with(sentinel: int) -> None:
    wait([sentinel])
    os._exit(1)


class SolvePool:
    """Solves batches of independent problems on ``workers`` processes, in this process when
    ``workers`` is 1. A context manager: leaving it ends the processes."""

    def __init__(self, workers: int = 1, start_method: str | None = None) -> None:
        if workers < 1:
            raise ValueError(f"expected at least 1 worker, found {workers}")
        self.workers = workers
        forks = "fork" in multiprocessing.get_all_start_methods()
        self.start_method = start_method or ("fork" if forks else "spawn")
        self._executor: ProcessPoolExecutor | None = None

    @property
    def serial(self) -> bool:
        return self.workers == 1

    def solve_all(self, jobs: Sequence[SolveJob], options: SqpOptions) -> list[SqpResult]:
        """Every job's result (``sqp.solve``), in the jobs' order. An exception a solve raises
        (MemoryError, say) is raised here, at the first job that raised it, as a solve in this
        process would have; the jobs after it are cancelled where they have not started."""
        return self._map(solve, [(j.ocp, j.guess, j.costates) for j in jobs], options)

    def solve_clusters(self, jobs: Sequence[ClusterJob], options: SqpOptions) -> list[SqpResult]:
        """The conflict clusters of one round of ``sqp.solve`` (its ``clusters``), each solved
        by ``sqp.solve_cluster``, as :meth:`solve_all` solves its jobs."""
        return self._map(solve_cluster, jobs, options)

    def _map(self, function: _Solve, jobs: Sequence[_Job], options: SqpOptions) -> list[SqpResult]:
        if self.serial or len(jobs) < 2:
            return [function(ocp, guess, options, costates) for ocp, guess, costates in jobs]
        executor = self._started()
        futures: list[Future[SqpResult]] = [
            executor.submit(function, ocp, guess, options, costates)
            for ocp, guess, costates in jobs
        ]
        try:
            return [future.result() for future in futures]
        except BrokenProcessPool:
            raise WorkerLost(
                "a solver process ended in the middle of a solve (killed, or crashed in a QP "
                "backend)"
            ) from None
        finally:
            for future in futures:
                future.cancel()

    def _started(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context(self.start_method),
                initializer=_start_worker,
            )
        return self._executor

    def close(self) -> None:
        """End the processes, once the solves they are running have finished (a later batch
        would start new ones)."""
        executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> SolvePool:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
