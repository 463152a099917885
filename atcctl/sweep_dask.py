"""The sweep's runs as tasks on a Dask cluster: ``atcctl sweep --executor dask`` (a LocalCluster
of this machine's) or ``--executor dask://HOST:PORT`` (a running ``dask scheduler``). Imported
only for those, so that nothing else loads Dask; the ``dask`` extra installs it.

Each task is :func:`atcctl.sweep.run_point` on the same arguments as the local executor's, so a
point flies and scores the same wherever it runs. The workers import atcctl to run it (the task
is sent by reference): every worker needs the same atcctl as this process, which
:func:`dask_executor` checks by version before anything runs.

The logs come back with the results. A worker writes a point's log into a directory of its own
and returns its bytes; this process writes them where the local executor would have (``--out``,
the same names). So a cluster needs no shared filesystem, and ``--out`` means the same whatever
runs the points; the price is each log crossing the network once (a few MB a run).

Ctrl-C: the first cancels every run that has not finished and keeps those that have (a
cancelled run leaves no log: unlike a local point's process, a task cannot be asked to stop at
its next instant); the second is not needed, as nothing is waited for after the first.
"""

from __future__ import annotations

import importlib.util
import logging
import signal
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager, suppress
from dataclasses import replace
from pathlib import Path
from typing import Any

from atcctl.model.grid import Point, PointResult
from atcctl.sweep import (
    Executor,
    ExecutorError,
    Progress,
    Task,
    ctrl_c_counted,
    run_point,
)

INSTALL = "pip install 'atcctl[dask]'"
CONNECT_TIMEOUT_S = 10  # to reach the scheduler, and then to see one worker


def dask_installed() -> bool:
    """Whether Dask's distributed scheduler can be imported (asked without importing it)."""
    return importlib.util.find_spec("distributed") is not None


def _remote_point(
    args: tuple[str, str, str, Point, Path | None], workers: int
) -> tuple[PointResult, bytes | None]:
    """One run on a worker: its result, and its log's bytes when it was to write one. The log is
    written in a directory of the worker's own and named in the result as this process will
    write it (the result is the local executor's, to the byte)."""
    source, path, controller, point, log = args
    with tempfile.TemporaryDirectory(prefix="atcctl-sweep-") as scratch:
        here = Path(scratch) / log.name if log is not None else None
        try:
            result = run_point(source, path, controller, point, here, workers)
        except Exception as e:  # the point's failure, not the sweep's (as a local point's crash)
            result = PointResult(point, None, [f"{type(e).__name__}: {e}"])
        data = here.read_bytes() if here is not None and here.exists() else None
    if result.result is not None:
        result = replace(result, result=replace(result.result, log=str(log) if log else None))
    return result, data


def _atcctl_version() -> str:
    """On a worker: the atcctl it imports (sent by reference, so one that cannot fails here)."""
    from atcctl import __version__

    return __version__


def _ignore_ctrl_c() -> None:
    """On a LocalCluster's worker: a Ctrl-C at the terminal reaches its processes too; the
    sweep's process decides what it means (a worker interrupted would be one lost)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def dask_executor(address: str, jobs: int) -> Iterator[Executor]:
    """An executor on the Dask scheduler at ``address`` (``tcp://HOST:PORT``), or on a
    LocalCluster of ``jobs`` single-threaded worker processes when ``address`` is empty; closed
    (the LocalCluster ended) on leaving. :class:`ExecutorError` when Dask is not installed, the
    scheduler cannot be reached or has no worker, or a worker runs another atcctl."""
    if not dask_installed():
        raise ExecutorError(
            f"--executor dask needs Dask's distributed scheduler, which does not seem to be "
            f"installed: {INSTALL}"
        )
    import dask
    from distributed import Client, LocalCluster

    with ExitStack() as stack:
        if not address:
            # one thread a worker: a run is CPU-bound Python and numpy, and holds the GIL; not
            # daemonic, so that a run may have solver processes of its own (--workers)
            try:
                with dask.config.set({"distributed.worker.daemon": False}):
                    cluster = stack.enter_context(
                        LocalCluster(
                            n_workers=jobs,
                            threads_per_worker=1,
                            processes=True,
                            dashboard_address=None,
                            silence_logs=logging.ERROR,
                        )
                    )
            except (OSError, RuntimeError) as e:
                raise ExecutorError(f"cannot start a Dask LocalCluster: {e}") from None
            client = stack.enter_context(Client(cluster))
            client.run(_ignore_ctrl_c)
        else:
            try:
                client = stack.enter_context(Client(address, timeout=CONNECT_TIMEOUT_S))
            except (OSError, TimeoutError) as e:
                raise ExecutorError(
                    f"cannot reach the Dask scheduler at {address} ({' '.join(str(e).split())}); "
                    "is `dask scheduler` running there, and its port open?"
                ) from None
            try:
                client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
            except TimeoutError:
                raise ExecutorError(
                    f"the Dask scheduler at {address} has no workers; start some with "
                    f"`dask worker {address} --nthreads 1`"
                ) from None
        _check_versions(client)
        yield lambda tasks, progress, workers: _run_on(client, tasks, progress, workers)


def _check_versions(client: Any) -> None:
    from atcctl import __version__

    try:
        versions: dict[str, str] = client.run(_atcctl_version)
    except Exception as e:
        raise ExecutorError(
            f"a Dask worker cannot import atcctl ({type(e).__name__}: {e}); install atcctl "
            f"{__version__} on every worker"
        ) from None
    other = {worker: v for worker, v in versions.items() if v != __version__}
    if other:
        listed = ", ".join(f"{worker} has {v}" for worker, v in sorted(other.items()))
        raise ExecutorError(
            f"every Dask worker needs atcctl {__version__}, as here: {listed}; install the same "
            "atcctl on every worker"
        )


def _run_on(
    client: Any, tasks: Sequence[Task], progress: Progress | None, workers: int
) -> tuple[list[tuple[Task, PointResult]], bool]:
    """Every task submitted at once, in order (Dask starts them in that order as workers come
    free); each result as it comes, its log written here."""
    from distributed import wait

    pending = {client.submit(_remote_point, task.args, workers, pure=False): task for task in tasks}
    finished: list[tuple[Task, PointResult]] = []
    with ctrl_c_counted(lambda: None) as pressed:
        try:
            while pending and not pressed():
                # a short wait (it raises when nothing finished), so that Ctrl-C is seen soon
                with suppress(TimeoutError):
                    wait(list(pending), timeout=0.2, return_when="FIRST_COMPLETED")
                for future in [f for f in pending if f.done()]:
                    task = pending.pop(future)
                    finished.append((task, _collected(future, task)))
                    if progress is not None:
                        progress(len(finished), len(tasks))
        finally:  # Ctrl-C, or an exception here: no run outlives the sweep
            if pending:
                client.cancel(list(pending))
        return finished, pressed()


def _collected(future: Any, task: Task) -> PointResult:
    """A finished task's result, its log written where the local executor writes it; a task
    that raised (its worker lost, say) is its point's failure."""
    point, log = task.args[3], task.args[4]
    if future.status != "finished":
        e = future.exception() if future.status == "error" else future.status
        why = f"{type(e).__name__}: {e}" if isinstance(e, BaseException) else e
        return PointResult(point, None, [f"the point's task ended without a result ({why})"])
    result, data = future.result()
    if data is not None and log is not None:
        try:
            log.write_bytes(data)
        except OSError as e:
            return PointResult(point, None, [f"cannot write '{log}': {e.strerror or e}"])
    return result  # type: ignore[no-any-return]
