"""A parameter sweep: one controller over a grid of ``--set NAME.KEY=V1,V2,…`` values, each point
in its own process, with SL-AC's compute as the reference of eq. 29.

Like ``atcctl.check``, this sits above the layers it joins: each point is compiled and linted
(``lang``, ``lint``) and then run (``sim``).

The points are independent runs of the same file with some settings replaced (``Override``), so
the grid can run in parallel; results come back in grid order whatever order they finish in.
Who runs them is an :data:`Executor`: here, a fresh process forked for each point (the default);
``atcctl.sweep_dask``, tasks on a Dask cluster (``--executor dask``). Both run the same
:func:`run_point` on the same arguments, so they give the same results, compute aside.
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path
from types import FrameType
from typing import Any, cast

from atcctl.check import check_source
from atcctl.model.comparison import merge_repeats, with_reduction
from atcctl.model.grid import REFERENCE, Axis, Point, PointResult, SweepResult, grid
from atcctl.model.resolve import derive_controller
from atcctl.model.results import ResultDocument
from atcctl.sim.run import on_sigint, run


def run_point(
    source: str, path: str, controller: str, point: Point, log: Path | None, workers: int = 1
) -> PointResult:
    """One grid point, in a worker process: its own scenario, its own run, its own log (and
    ``workers`` processes of its own for its independent solves, atcctl.control.pool)."""
    report = check_source(source, path, point.overrides)
    if report.scenario is None:
        return PointResult(
            point, None, [f"{d.code}: {d.message}" for d in report.diagnostics if d.is_error]
        )
    spec = derive_controller(report.scenario, controller)
    if spec is None:
        return PointResult(point, None, [f"no controller '{controller}' at this point"])
    outcome = run(report.scenario, spec, log, overrides=point.overrides, workers=workers)
    doc = ResultDocument(spec.name, spec.derived_from, str(log) if log else None, outcome.metrics)
    return PointResult(point, doc, [])


def _reference_key(source: str, path: str, point: Point) -> str | None:
    report = check_source(source, path, point.overrides)
    if report.scenario is None:
        return None
    reference = derive_controller(report.scenario, REFERENCE)
    return repr(reference.layers) if reference is not None else None


@dataclass(frozen=True)
class Task:
    """One run of the sweep: a point's, or an SL-AC reference's, in one round of ``--repeat``."""

    kind: str  # "point" or "reference"
    key: Any  # the point's index, or the reference's SL-AC configuration
    args: tuple[str, str, str, Point, Path | None]  # run_point's


Progress = Callable[[int, int], None]  # (runs finished, runs in all)
# Runs the tasks, each with ``workers`` solver processes, reporting progress as each finishes:
# (the tasks that ran with their results, in any order; whether Ctrl-C stopped the sweep)
Executor = Callable[
    [Sequence[Task], Progress | None, int], tuple[list[tuple[Task, PointResult]], bool]
]

EXECUTORS = ("local", "dask", "dask://HOST:PORT")


class ExecutorError(Exception):
    """The executor cannot run the sweep (not installed, not reachable): the message says why
    and what to do; nothing has run."""


def parse_executor(text: str) -> str | None:
    """``--executor``'s value: None for the local processes, else the Dask scheduler's address
    (``""``: a LocalCluster of this machine's; ``dask://HOST:PORT``: ``tcp://HOST:PORT``)."""
    if text == "local":
        return None
    if text == "dask":
        return ""
    host, colon, port = text.removeprefix("dask://").rpartition(":")
    if text.startswith("dask://") and colon and host and port.isdigit():
        return f"tcp://{host}:{port}"
    raise ExecutorError(f"--executor must be one of {', '.join(EXECUTORS)}; found '{text}'")


def _merged(repeats: Sequence[PointResult]) -> PointResult:
    """A point's repeats as one result: a repeat that failed fails the point (with its errors);
    otherwise one document with every repeat's compute (atcctl.model.results.merge_repeats)."""
    for r in repeats:
        if r.result is None:
            return r
    docs = [r.result for r in repeats if r.result is not None]
    return replace(repeats[0], result=merge_repeats(docs))


def _child(conn: Connection, args: tuple[str, str, str, Point, Path | None], workers: int) -> None:
    """One point in its own (forked) process: its result, or None when Ctrl-C came before its
    run started; a crash is the point's failure, not the sweep's."""
    # the parent's SIGINT handler and any wrapped standard streams (a progress bar's) stay there
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
    result: PointResult | None
    try:
        result = run_point(*args, workers=workers)
    except KeyboardInterrupt:
        result = None
    except Exception as e:
        result = PointResult(args[3], None, [f"{type(e).__name__}: {e}"])
    conn.send(result)
    conn.close()


def _ended(process: BaseProcess) -> str:
    code = process.exitcode
    if code is not None and code < 0:
        return f"killed by signal {signal.Signals(-code).name}"
    return f"exit status {code}"


@contextmanager
def ctrl_c_counted(on_second: Callable[[], None]) -> Iterator[Callable[[], bool]]:
    """While the sweep runs, Ctrl-C is counted, not raised: the first starts nothing more (the
    running points get it too and stop at their next instant); the second calls
    ``on_second``. Yields whether Ctrl-C was pressed."""
    presses = [0]

    def handler(signum: int, frame: FrameType | None) -> None:
        presses[0] += 1
        if presses[0] > 1:
            on_second()

    with on_sigint(handler):
        yield lambda: presses[0] > 0


def local_executor(jobs: int) -> Executor:
    """The default executor: each task in a process forked for it, ``jobs`` at once."""

    def execute(
        tasks: Sequence[Task], progress: Progress | None, workers: int
    ) -> tuple[list[tuple[Task, PointResult]], bool]:
        return _run_each_in_its_own_process(tasks, jobs, progress, workers)

    return execute


def _run_each_in_its_own_process(
    tasks: Sequence[Task],
    jobs: int,
    progress: Progress | None,
    workers: int = 1,
) -> tuple[list[tuple[Task, PointResult]], bool]:
    """Every task in a fresh process forked for it, ``jobs`` at once, each with ``workers``
    solver processes: each point starts from the same state (no caches or allocations left by
    another point). A first Ctrl-C (which reaches the running points too) starts nothing more;
    the running points stop at their next instant and their results are kept. A second one ends
    the running points at once. Returns (the tasks that ran with their results, interrupted)."""
    # fork: a child starts from this process as it is, at once; where there is none, spawn
    forks = "fork" in multiprocessing.get_all_start_methods()
    context: Any = multiprocessing.get_context("fork" if forks else "spawn")
    pending = list(tasks)
    running: dict[Connection, tuple[BaseProcess, Task]] = {}
    finished: list[tuple[Task, PointResult]] = []
    done = 0

    def end_running() -> None:
        for child, _ in running.values():
            child.terminate()

    with ctrl_c_counted(end_running) as pressed:
        try:
            while running or (pending and not pressed()):
                while pending and len(running) < jobs and not pressed():
                    task = pending.pop(0)
                    here, there = context.Pipe(duplex=False)
                    # not daemonic, which would forbid a point its solver processes: the finally
                    # below ends the points, as a daemonic process is ended when the sweep is
                    child = context.Process(target=_child, args=(there, task.args, workers))
                    child.start()
                    there.close()
                    running[here] = (child, task)
                for ready in wait(list(running)):
                    conn = cast(Connection, ready)
                    process, task = running.pop(conn)
                    try:
                        result = cast(PointResult | None, conn.recv())
                    except EOFError:
                        process.join()
                        result = PointResult(
                            task.args[3],
                            None,
                            [f"the point's process ended without a result ({_ended(process)})"],
                        )
                    conn.close()
                    process.join()
                    done += 1
                    if result is not None:
                        finished.append((task, result))
                    if progress is not None:
                        progress(done, len(tasks))
        finally:  # an exception here: no point outlives the sweep
            end_running()
            for child, _ in running.values():
                child.join()
        return finished, pressed()


def sweep(
    source: str,
    path: str,
    controller: str,
    axes: Sequence[Axis],
    jobs: int,
    log_dir: Path | None,
    progress: Progress | None = None,
    repeat: int = 1,
    workers: int = 1,
    executor: Executor | None = None,
) -> SweepResult:
    """The grid's points and their SL-AC references, each in its own process, ``jobs`` at once:
    they run under the same load, so eq. 29 compares like with like. With ``repeat`` N, all of
    them N times, one round after another (so a change of load falls on every point alike), and
    each point's compute is the repeats' medians. Ctrl-C starts nothing more; the runs that are
    going stop at their next instant (their logs are finished) and the sweep returns what it
    has, marked interrupted. Each run has ``workers`` solver processes of its own (1: none;
    the points already run ``jobs`` at once). ``executor`` runs them (default: the local
    processes, ``jobs`` at once; another decides how many run at once itself)."""
    points = grid(axes)
    stem = Path(path).stem

    def log_for(name: str, point: Point, k: int) -> Path | None:
        again = f".r{k}" if k > 1 else ""  # the first repeat's log is named as a single run's
        return log_dir / f"{stem}.sweep.{name}.{point.index:03d}{again}.mcap" if log_dir else None

    keys = {p.index: _reference_key(source, path, p) for p in points}
    wanted: dict[str, Point] = {}
    for p in points:
        key = keys[p.index]
        if key is not None and key not in wanted:
            wanted[key] = p
    # the references first: a sweep stopped early keeps them for the points that ran
    tasks: list[Task] = []
    for k in range(1, max(1, repeat) + 1):
        if controller != REFERENCE:
            tasks += [
                Task("reference", (key, k), (source, path, REFERENCE, p, log_for(REFERENCE, p, k)))
                for key, p in wanted.items()
            ]
        tasks += [
            Task("point", (p.index, k), (source, path, controller, p, log_for(controller, p, k)))
            for p in points
        ]
    execute = executor or local_executor(max(1, jobs))
    finished, interrupted = execute(tasks, progress, workers)
    point_runs: dict[int, list[tuple[int, PointResult]]] = {}
    reference_runs: dict[str, list[tuple[int, PointResult]]] = {}
    for task, r in finished:
        key, k = task.key
        runs = point_runs if task.kind == "point" else reference_runs
        runs.setdefault(key, []).append((k, r))
    # in repeat order, whatever order they finished in
    results: dict[int, PointResult] = {
        key: _merged([r for _, r in sorted(runs, key=lambda kr: kr[0])])
        for key, runs in point_runs.items()
    }
    references: dict[str, PointResult] = {
        key: _merged([r for _, r in sorted(runs, key=lambda kr: kr[0])])
        for key, runs in reference_runs.items()
    }
    if controller == REFERENCE:
        for key, p in wanted.items():
            if p.index in results:
                references[key] = results[p.index]
    ordered = []
    for p in points:
        if p.index not in results:
            continue
        r = results[p.index]
        ref = references.get(keys[p.index] or "")
        if r.result is not None and ref is not None and ref.result is not None:
            reduced = with_reduction(r.result, ref.result)
            r = replace(r, result=reduced)
            if controller == REFERENCE and ref.point == p:  # SL-AC's sweep: its own reference
                references[keys[p.index] or ""] = r
        ordered.append(r)
    return SweepResult(list(axes), ordered, references, interrupted)
