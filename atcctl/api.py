"""atcctl's Python API, re-exported from ``atcctl``: :func:`load` a scenario, :meth:`Scenario.run`
a controller on it, :func:`read_log` a run's log; both give a :class:`Result`. docs/python.md is
the guide; every error is an :class:`AtcctlError`.

Like ``atcctl.check`` and ``atcctl.sweep`` this sits above the layers it joins (``lang``,
``lint``, ``sim``, ``io``, ``report``). A result is read from its run's log (a temporary one when
the run keeps none), as ``atcctl report`` reads it: the log is the source of truth, and a run and
its log give the same :class:`Result`. Importing this imports neither numpy nor the QP stack:
running and reading import the simulator and the log reader when they are called, plotting
matplotlib when it draws.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from atcctl.check import FileReport, check_file, check_source
from atcctl.diagnostics import Diagnostic, summary_line
from atcctl.model.overrides import Override
from atcctl.model.resolve import NoSuchController, choose_controller

if TYPE_CHECKING:
    import numpy as np
    from matplotlib.figure import Figure
    from numpy.typing import NDArray

    from atcctl.io.mcap_log import LoggedRun
    from atcctl.model.records import Event, Plan, SetpointUpdate, SolveStats
    from atcctl.model.results import Compute, ResultDocument, RunMetrics
    from atcctl.model.scenario import Controller
    from atcctl.model.scenario import Scenario as Model
    from atcctl.sim.run import Progress

    FloatArray = NDArray[np.float64]
    IntArray = NDArray[np.int64]

# the public names are re-exported by atcctl/__init__.py, whose __all__ lists them

PathLike = str | os.PathLike[str]
TEXT_NAME = "<text>"  # the path of a scenario given as text, in its diagnostics


# --- errors -----------------------------------------------------------------------------------


def _located(d: Diagnostic) -> str:
    """One diagnostic on one line: ``file:line:col: error[E102]: message (help: hint)``."""
    where = f"{d.span.path}:{d.span.line}:{d.span.column}: " if d.span is not None else ""
    hint = f" (help: {d.hint})" if d.hint else ""
    return f"{where}{d.severity}[{d.code}]: {d.message}{hint}"


class AtcctlError(Exception):
    """Every error of atcctl's Python API. The message says what went wrong and how to fix it,
    followed by one line per diagnostic (``file:line:col: error[E102]: …``); ``diagnostics``
    holds them as data (empty when the error is not about a place in a file)."""

    def __init__(
        self,
        message: str,
        diagnostics: Sequence[Diagnostic] = (),
        sources: Mapping[str, str] | None = None,
    ) -> None:
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        self._sources = dict(sources or {})
        super().__init__("\n".join([message, *(_located(d) for d in self.diagnostics)]))

    def render(self) -> str:
        """The diagnostics drawn as ``atcctl lint`` draws them: the source line, a caret under
        the place, notes and ``help:``."""
        from atcctl.report.render import render_all

        return render_all(self.diagnostics, self._sources).plain


class ScenarioError(AtcctlError):
    """A scenario that cannot be read, or has errors: ``diagnostics`` are all the file's
    findings, its warnings too."""


class OptionError(AtcctlError, ValueError):
    """An argument that cannot be used: an unknown controller or plot kind, ``workers=0``, …"""


class RunError(AtcctlError):
    """A run that could not start (its log cannot be written, or another run writes it) or
    stopped early: out of memory, a lost solver process, a log that could not be written to the
    end. A log given as ``out`` keeps what ran (:func:`read_log` reads it)."""


class LogReadError(AtcctlError):
    """A file that is not a readable atcctl run log."""


# --- a scenario -------------------------------------------------------------------------------


def load(source: PathLike, *, name: str | None = None) -> Scenario:
    """The scenario of a file, or of its text, compiled and checked as ``atcctl lint`` checks
    it. A ``str`` holding a ``{`` or a line break is the text itself (``name`` is then the path
    its diagnostics give, ``<text>`` by default); any other ``str`` or path names the file.

    Raises :class:`ScenarioError` when the file cannot be read or has errors; its warnings
    are the scenario's ``diagnostics``."""
    if isinstance(source, str) and ("{" in source or "\n" in source):
        return _checked(check_source(source, name or TEXT_NAME))
    try:
        return _checked(check_file(Path(source)))
    except OSError as e:
        raise ScenarioError(f"cannot read '{os.fspath(source)}': {e.strerror or e}") from None


def _checked(report: FileReport) -> Scenario:
    if report.scenario is None:
        raise ScenarioError(
            f"{report.path}: {summary_line(report.diagnostics)}; fix the errors first",
            report.diagnostics,
            {report.path: report.source},
        )
    return Scenario(report.scenario, report.diagnostics)


@dataclass(frozen=True, repr=False)
class Scenario:
    """A compiled scenario: ``model`` is the frozen SI model (``atcctl.model.scenario``),
    ``diagnostics`` what lint found (a loaded scenario has warnings only; one read back from a
    log is not refused for errors of a newer lint, but does not run), ``overrides`` the
    settings a sweep gave outside the file."""

    model: Model
    diagnostics: tuple[Diagnostic, ...] = ()
    overrides: tuple[Override, ...] = ()

    @property
    def path(self) -> str:
        return self.model.path

    @property
    def source(self) -> str:
        return self.model.source

    @property
    def title(self) -> str:
        return self.model.title

    @property
    def aircraft(self) -> tuple[str, ...]:
        """The aircraft's names, generated ones too."""
        return tuple(a.name for a in self.model.aircraft)

    @property
    def controllers(self) -> tuple[str, ...]:
        """The controllers the file defines (``run`` also takes derived and built-in ones)."""
        return tuple(c.name for c in self.model.controllers)

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if not d.is_error)

    def __repr__(self) -> str:
        warned = f"; {len(self.warnings)} warnings" if self.warnings else ""
        return (
            f"<atcctl.Scenario {self.title or self.path!r}: {len(self.aircraft)} aircraft, "
            f"controllers {', '.join(self.controllers)}{warned}>"
        )

    def controller(self, name: str | None = None) -> Controller:
        """The controller ``name`` as it would run: defined, derived from the file's bi-level
        controller (``sl-ac``, ``sl-rc``, ``sl-dc``) or built in (``mvp``, ``none``); without a
        name the file's ``blc``, else its only controller. :class:`OptionError` otherwise."""
        try:
            return choose_controller(self.model, name)
        except NoSuchController as e:
            raise OptionError(str(e)) from None

    def run(
        self,
        controller: str | None = None,
        out: PathLike | None = None,
        *,
        workers: int | None = None,
        progress: Callable[[Progress], None] | None = None,
    ) -> Result:
        """Run ``controller`` (as :meth:`controller` picks it) on this scenario, as
        ``atcctl run FILE --controller NAME --out OUT --workers N`` does: the same run, bit for
        bit but for the measured times. ``out`` is the MCAP log to keep (its directory is
        made); None keeps none. ``workers``: solver processes for a period's independent
        problems (default: the cores this process may use; the trajectories are the same for
        any number). ``progress`` is called at every plant step (``atcctl.sim.run.Progress``).

        Ctrl-C stops the run after the current instant: the result of what ran, with
        ``interrupted`` set. Raises :class:`ScenarioError` for a scenario with errors,
        :class:`OptionError` for an unknown controller or ``workers`` below 1, and
        :class:`RunError` when the run cannot start or stops early."""
        from atcctl.control.pool import usable_cores
        from atcctl.io.format import LogBusyError, LogWriteError
        from atcctl.model.results import ResultDocument
        from atcctl.sim.run import SolveOutOfMemory, SolverProcessLost, run

        if any(d.is_error for d in self.diagnostics):
            raise ScenarioError(
                f"{self.path}: {summary_line(self.diagnostics)}; it does not run",
                self.diagnostics,
                {self.path: self.source},
            )
        spec = self.controller(controller)
        if workers is not None and workers < 1:
            raise OptionError(f"workers must be at least 1, found {workers}")
        n_workers = usable_cores() if workers is None else workers
        with _log_path(out) as log:
            try:
                outcome = run(self.model, spec, log, progress, self.overrides, n_workers)
            except (LogBusyError, LogWriteError) as e:  # before the first step: nothing ran
                raise RunError(str(e)) from None
            except (SolveOutOfMemory, SolverProcessLost) as e:  # the log is closed with what ran
                raise RunError(_kept(str(e), out)) from None
            if outcome.log_error is not None:
                raise RunError(
                    _kept(
                        f"{outcome.log_error}; the run stopped at "
                        f"{outcome.metrics.simulated_s:.0f} s; the log keeps what ran",
                        out,
                    )
                )
            logged = _read(log)
        kept = None if out is None else str(out)
        document = ResultDocument(spec.name, spec.derived_from, kept, outcome.metrics)
        return Result(self, document, logged)


def _kept(message: str, out: PathLike | None) -> str:
    """``message`` without what it says of the log when the run kept none (a temporary log)."""
    return message if out is not None else message.replace("; the log keeps what ran", "")


@contextmanager
def _log_path(out: PathLike | None) -> Iterator[Path]:
    """Where the run writes its log: ``out`` (its directory made), or a temporary file that is
    gone once the result has been read from it."""
    if out is not None:
        path = Path(out)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise RunError(f"cannot write the log '{path}': {e.strerror or e}") from None
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="atcctl-") as directory:
        yield Path(directory) / "run.mcap"


# --- a result ---------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False, eq=False)
class Trajectory:
    """One aircraft as it flew: the plant's samples from its start to the one at which it was
    found arrived (or the run's end), in SI units. ``states`` (T, 4) are x, y (m; x east,
    y north), v (m/s) and the heading (rad, clockwise from north); ``inputs`` (T, 2) the
    acceleration α (m/s²) and turn rate β (rad/s) held from each sample to the next."""

    name: str
    t_ms: IntArray
    states: FloatArray
    inputs: FloatArray

    @property
    def t(self) -> FloatArray:
        """The samples' times, s."""
        return self.t_ms / 1000.0

    @property
    def x(self) -> FloatArray:
        return self.states[:, 0]

    @property
    def y(self) -> FloatArray:
        return self.states[:, 1]

    @property
    def v(self) -> FloatArray:
        return self.states[:, 2]

    @property
    def heading(self) -> FloatArray:
        return self.states[:, 3]

    @property
    def accel(self) -> FloatArray:
        return self.inputs[:, 0]

    @property
    def turn_rate(self) -> FloatArray:
        return self.inputs[:, 1]

    def __repr__(self) -> str:
        span = f"{self.t[0]:g}..{self.t[-1]:g} s" if len(self.t_ms) else "no samples"
        return f"<atcctl.Trajectory {self.name}: {len(self.t_ms)} samples, {span}>"


@dataclass(frozen=True, repr=False, eq=False)
class Result:
    """A run: what ``atcctl run --json`` reports (``document``, ``metrics``, ``compute``,
    :meth:`to_json`), and from its log the trajectories, plans, setpoints, solves and events.
    ``logged`` is the log as read (``atcctl.io.mcap_log.LoggedRun``)."""

    scenario: Scenario
    document: ResultDocument
    logged: LoggedRun

    @property
    def controller(self) -> str:
        return self.document.controller

    @property
    def log(self) -> Path | None:
        """The log file; None when the run kept none."""
        return None if self.document.log is None else Path(self.document.log)

    @property
    def metrics(self) -> RunMetrics:
        return self.document.metrics

    @property
    def compute(self) -> Compute:
        """Compute per layer and in all, wall and CPU time of the solving thread."""
        return self.metrics.compute

    @property
    def interrupted(self) -> bool:
        """The run was stopped (Ctrl-C), or its log ends early."""
        return self.metrics.interrupted

    @property
    def complete(self) -> bool:
        """False when the log ends early (its run was killed): this is what it had logged."""
        return self.logged.complete

    def to_json(self) -> dict[str, Any]:
        """The run's entry of ``results`` in ``--json``, as atcctl run, compare and report print
        it."""
        return self.document.to_json()

    @property
    def aircraft(self) -> tuple[str, ...]:
        return tuple(self.logged.names)

    @cached_property
    def trajectories(self) -> dict[str, Trajectory]:
        """Each aircraft's :class:`Trajectory`, by name."""
        import numpy as np

        out = {}
        for i, name in enumerate(self.logged.names):
            flying = ~np.isnan(self.logged.states[:, i, 0])
            out[name] = Trajectory(
                name,
                self.logged.plant_times_ms[flying],
                self.logged.states[flying, i],
                self.logged.inputs[flying, i],
            )
        return out

    def trajectory(self, name: str) -> Trajectory:
        """The :class:`Trajectory` of aircraft ``name``."""
        found = self.trajectories.get(name)
        if found is None:
            raise OptionError(f"no aircraft '{name}' (the run's: {', '.join(self.aircraft)})")
        return found

    @property
    def plans(self) -> list[Plan]:
        """Every plan of every layer, in order (``atcctl.model.records.Plan``: states
        (n, N+1, 4), inputs (n, N, 2), when computed and when in effect)."""
        return self.logged.plans

    @property
    def setpoints(self) -> list[SetpointUpdate]:
        """Every setpoint update of a bi-level controller, in order (none otherwise)."""
        return self.logged.setpoints

    @property
    def solves(self) -> list[SolveStats]:
        """Every solve's statistics, in order: status, iterations, wall and CPU times."""
        return self.logged.solves

    @property
    def events(self) -> list[Event]:
        """Losses of separation, intrusions, arrivals, solver failures, … in order."""
        return self.logged.events

    def plot(self, kind: str = "trajectory", out: PathLike | None = None) -> Figure:
        """The picture ``kind`` of this run as a matplotlib figure (``atcctl plot --kind``:
        trajectory, clearance, separation, controls, compute), also written to ``out`` (.png or
        .svg) when given."""
        return plot(self, kind, out)

    def __repr__(self) -> str:
        m = self.metrics
        sep = "" if m.min_separation_m is None else f", min separation {m.min_separation_m:.0f} m"
        stopped = ", interrupted" if m.interrupted else ""
        return (
            f"<atcctl.Result {self.controller} on {self.scenario.title or self.scenario.path!r}: "
            f"{m.simulated_s:g} s simulated{sep}, {m.compute.solves} solves{stopped}>"
        )


def plot(
    results: Result | Sequence[Result],
    kind: str = "trajectory",
    out: PathLike | None = None,
    labels: Sequence[str] | None = None,
) -> Figure:
    """The picture ``kind`` of one or more results overlaid, as ``atcctl plot`` draws their
    logs; written to ``out`` (.png or .svg) when given. ``labels`` name the results in the
    legend (default: their controllers). :class:`OptionError` for an unknown kind, a picture
    these results cannot have (separation with one aircraft) or a bad file name."""
    from atcctl.report.plot import KINDS
    from atcctl.report.plot import plot as draw

    if kind not in KINDS:
        raise OptionError(f"unknown plot kind '{kind}': expected one of {', '.join(KINDS)}")
    runs = [results.logged] if isinstance(results, Result) else [r.logged for r in results]
    target = None if out is None else Path(out)
    try:
        return draw(kind, runs, target, labels)
    except ValueError as e:
        raise OptionError(f"cannot draw a {kind} plot: {e}") from None
    except OSError as e:
        raise AtcctlError(f"cannot write '{target}': {e.strerror or e}") from None


def read_log(path: PathLike) -> Result:
    """The :class:`Result` of the run that wrote the log ``path``, its metrics rebuilt from the
    log as ``atcctl report`` rebuilds them; a log whose run was killed reads up to its last
    complete chunk (``complete`` is then False). Raises :class:`LogReadError` for a file that
    cannot be read or is not an atcctl run log."""
    from atcctl.model.results import ResultDocument
    from atcctl.sim.replay import metrics_from_log

    logged = _read(Path(path))
    scenario = _logged_scenario(logged, path)
    metrics = metrics_from_log(logged, scenario.model)
    document = ResultDocument(logged.controller, logged.derived_from, os.fspath(path), metrics)
    return Result(scenario, document, logged)


def _read(path: Path) -> LoggedRun:
    from atcctl.io.mcap_log import LogError
    from atcctl.io.mcap_log import read_log as read

    try:
        logged = read(path)
    except OSError as e:
        raise LogReadError(f"cannot read '{path}': {e.strerror or e}") from None
    except LogError as e:
        raise LogReadError(str(e)) from None
    if not logged.model:
        raise LogReadError(
            f"{path} holds no run record: the run was killed before it logged anything, or this "
            "is not an atcctl log"
        )
    return logged


def _logged_scenario(logged: LoggedRun, path: PathLike) -> Scenario:
    """The scenario a log ran, compiled again from its source and overrides; the design rules'
    errors (of a newer atcctl, or of this machine: a backend not installed) keep it readable."""
    from atcctl.lang.compile import compile_source

    report = check_source(logged.source, logged.path, logged.overrides)
    model = report.scenario
    if model is None:
        model = compile_source(logged.source, logged.path, logged.overrides).scenario
    if model is None:
        raise LogReadError(
            f"the scenario stored in {os.fspath(path)} no longer compiles",
            report.diagnostics,
            {report.path: report.source},
        )
    return Scenario(model, report.diagnostics, logged.overrides)
