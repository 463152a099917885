"""``atcctl run``, ``compare`` and ``report``: summaries, the JSON shape, exit codes, Ctrl-C."""

from __future__ import annotations

import json
import math
import multiprocessing
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner, Result

from atcctl.cli import app
from atcctl.io.mcap_log import read_log
from atcctl.model.records import EventKind
from tests.conftest import EXAMPLES

runner = CliRunner()
PYTHON_MAIN = (sys.executable, "-c", "from atcctl.cli import main; main()")
HEAD_ON = EXAMPLES / "head_on.atc"

# head_on.atc cut to 3 minutes and to its bi-level controller alone, so that compare derives sl-ac
SHORT_BLC_ONLY = """
scenario "Short head-on" { duration 3 min  step 5 s  separation 5 nm }
aircraft AC1 { position (0, 0) km    heading 90 deg   speed 200 m/s  destination (140, 0) km }
aircraft AC2 { position (140, 0) km  heading -90 deg  speed 200 m/s  destination (0, 0) km }
layer rough {
    period 30 s;  horizon 8
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights { destination 1e-4 }
    separation on
}
layer detailed extends rough { period 10 s;  horizon 6;  separation off }
controller blc { global rough  local detailed  setpoints { count 2  radius 2 km } }
"""


def invoke(*args: str) -> Result:
    return runner.invoke(app, list(args))


@pytest.fixture(scope="module")
def head_on_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Path]:
    log = tmp_path_factory.mktemp("run") / "x.mcap"
    return invoke("run", str(HEAD_ON), "--out", str(log)), log


@pytest.fixture(scope="module")
def head_on_json(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Path]:
    log = tmp_path_factory.mktemp("run-json") / "y.mcap"
    return invoke("run", str(HEAD_ON), "--out", str(log), "--json"), log


@pytest.fixture
def short_file(tmp_path: Path) -> Path:
    path = tmp_path / "short.atc"
    path.write_text(SHORT_BLC_ONLY)
    return path


def test_run_exits_0_and_prints_the_summary(head_on_run: tuple[Result, Path]) -> None:
    result, log = head_on_run
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert out.startswith("Head-on conflict: controller blc\n")
    for heading in ("aircraft", "safety", "compute per layer", "total compute"):
        assert heading in out
    for text in ("AC1", "AC2", "rough", "detailed", "global", "local", "smallest separation"):
        assert text in out
    assert "interrupted" not in out
    assert f"log: {log}" in out
    assert read_log(log).complete
    # the file's warnings are not lint's alone: run names them on stderr (issue 14's friction)
    assert f"{HEAD_ON}: 3 warnings (W230, W231); atcctl lint {HEAD_ON} explains them" in (
        result.stderr.replace("\n", "")
    )


def test_report_prints_what_run_printed(head_on_run: tuple[Result, Path]) -> None:
    ran, log = head_on_run
    assert ran.exit_code == 0
    reported = invoke("report", str(log))
    assert reported.exit_code == 0, reported.output
    assert reported.stdout == ran.stdout
    assert reported.stderr == ""


def check_number(value: Any) -> None:
    assert isinstance(value, int | float) and not isinstance(value, bool)


def test_run_json_has_the_documented_shape(head_on_json: tuple[Result, Path]) -> None:
    result, log = head_on_json
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["file"] == str(HEAD_ON)
    assert doc["scenario"] == "Head-on conflict"
    (r,) = doc["results"]
    assert r["controller"] == "blc" and r["derived"] is False
    assert r["log"] == str(log)
    check_number(r["max_intrusion_m"])
    assert r["max_intrusion_m"] == 0.0  # head_on.atc has no forbidden areas
    check_number(r["min_separation_m"])
    assert r["reduction_vs_sl_ac"] is None
    assert r["los_events"], "head_on.atc's blc loses separation (thesis scenario 7)"
    for ev in r["los_events"]:
        assert set(ev) == {"pair", "start_s", "end_s", "min_m"}
        assert ev["pair"] == ["AC1", "AC2"]
        assert 0 < ev["start_s"] < ev["end_s"]
        assert 0 < ev["min_m"] < 5 * 1852.0
    assert min(ev["min_m"] for ev in r["los_events"]) == r["min_separation_m"]
    assert [a["name"] for a in r["aircraft"]] == ["AC1", "AC2"]
    for a in r["aircraft"]:
        assert {"name", "path_length_m", "final_distance_m", "arrival_time_s", "fuel_kg"} <= set(a)
        for key in ("path_length_m", "final_distance_m", "fuel_kg"):
            check_number(a[key])
        assert a["arrival_time_s"] is None or isinstance(a["arrival_time_s"], float)
    compute = r["compute"]
    check_number(compute["total_s"])
    assert [(x["layer"], x["role"]) for x in compute["layers"]] == [
        ("rough", "global"),
        ("detailed", "local"),
    ]
    for layer in compute["layers"]:
        keys = ("solves", "sqp_iterations", "elastic", "failures")
        assert all(isinstance(layer[k], int) for k in keys)
        for key in ("total_s", "mean_s", "max_s"):
            check_number(layer[key])
        assert layer["solves"] > 0 and layer["max_s"] <= layer["total_s"]
    assert compute["total_s"] == pytest.approx(sum(x["total_s"] for x in compute["layers"]))
    # the run ends at the instant of the last arrival; at an instant the solves run before the
    # plant step that sees an arrival: global solves every 30 s, each aircraft's every 10 s. The
    # plant sees an arrival at the first 5 s sample after the crossing that arrival_time_s gives.
    arrivals_ms = [math.ceil(a["arrival_time_s"] / 5.0) * 5000 for a in r["aircraft"]]
    logged = [e.t_ms for e in read_log(log).events if e.kind == EventKind.ARRIVAL]
    assert sorted(logged) == sorted(arrivals_ms)
    assert max(arrivals_ms) == round(r["simulated_s"] * 1000)
    expected = [max(arrivals_ms) // 30_000 + 1, sum(t // 10_000 + 1 for t in arrivals_ms)]
    assert [x["solves"] for x in compute["layers"]] == expected


def test_report_json_equals_run_json(head_on_json: tuple[Result, Path]) -> None:
    ran, log = head_on_json
    reported = invoke("report", str(log), "--json")
    assert reported.exit_code == 0, reported.output
    assert json.loads(reported.stdout) == json.loads(ran.stdout)


def test_compare_derives_sl_ac_and_gives_the_reduction(short_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "logs"
    result = invoke(
        "compare", str(short_file), "--controllers", "blc,sl-ac", "--out", str(out), "--json"
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    blc, sl_ac = doc["results"]
    assert (blc["controller"], blc["derived"]) == ("blc", False)
    assert (sl_ac["controller"], sl_ac["derived"], sl_ac["derived_from"]) == ("sl-ac", True, "blc")
    assert sl_ac["reduction_vs_sl_ac"] == 0.0
    # eq. 29 on CPU time, the wall-time figure beside it
    t_ac, t_blc = sl_ac["compute"]["cpu_total_s"], blc["compute"]["cpu_total_s"]
    assert blc["reduction_vs_sl_ac"] == pytest.approx((t_ac - t_blc) / t_ac)
    t_ac, t_blc = sl_ac["compute"]["total_s"], blc["compute"]["total_s"]
    assert blc["reduction_vs_sl_ac_wall"] == pytest.approx((t_ac - t_blc) / t_ac)
    # eq. 27: the global layer at the local period with the global look-ahead, N = 8 · 30 / 10
    (layer,) = sl_ac["compute"]["layers"]
    assert (layer["role"], layer["period_s"], layer["horizon"]) == ("single", 10.0, 24)
    assert blc["log"] == str(out / "short.blc.mcap")
    assert sl_ac["log"] == str(out / "short.sl-ac.mcap")
    assert read_log(Path(sl_ac["log"])).derived_from == "blc"
    # stderr is no terminal here: each run says when it starts, in plain lines (issue 14's
    # friction: a piped compare printed nothing for 30-45 s)
    started = [x for x in result.stderr.splitlines() if ": running (up to" in x]
    assert started == [
        "short.atc · blc: running (up to 180 s simulated)",
        "short.atc · sl-ac: running (up to 180 s simulated)",
    ]


def test_compare_plots_have_no_clearance_without_areas(short_file: Path, tmp_path: Path) -> None:
    plots = tmp_path / "plots"
    result = invoke(
        "compare", str(short_file), "--controllers", "blc", "--out", str(tmp_path / "logs"),
        "--plots", str(plots), "--json",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    kinds = ["trajectory", "separation", "compute"]  # no forbidden area: no clearance plot
    assert json.loads(result.stdout)["plots"] == [str(plots / f"short.{k}.png") for k in kinds]
    assert sorted(p.name for p in plots.iterdir()) == sorted(f"short.{k}.png" for k in kinds)
    with_area = tmp_path / "area.atc"
    with_area.write_text(SHORT_BLC_ONLY + "forbidden F { center (70, 40) km  radius 10 km }\n")
    result = invoke(
        "compare", str(with_area), "--controllers", "blc", "--out", str(tmp_path / "logs"),
        "--plots", str(plots), "--json",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert (plots / "area.clearance.png").is_file()


def test_compare_table_marks_derived_controllers(short_file: Path, tmp_path: Path) -> None:
    result = invoke(
        "compare", str(short_file), "--controllers", "blc,sl-ac", "--out", str(tmp_path)
    )
    assert result.exit_code == 0, result.output
    assert "sl-ac *" in result.stdout and "blc *" not in result.stdout
    assert "* derived from the file's bi-level controller" in result.stdout
    assert "reduction vs SL-AC (eq. 29)" in result.stdout
    assert "0.0%" in result.stdout


@pytest.mark.parametrize(
    "args",
    [
        ("run", str(HEAD_ON), "--controller", "sl-acc"),
        ("compare", str(HEAD_ON), "--controllers", "blc,sl-acc"),
    ],
    ids=["run", "compare"],
)
def test_an_unknown_controller_is_a_usage_error(args: tuple[str, ...], tmp_path: Path) -> None:
    result = invoke(*args, "--out", str(tmp_path / "x"))
    assert result.exit_code == 2
    assert "no controller 'sl-acc'; did you mean 'sl-ac'?" in result.stderr
    assert not (tmp_path / "x").exists()


def test_a_file_with_errors_exits_1(tmp_path: Path) -> None:
    bad = tmp_path / "bad.atc"
    bad.write_text(SHORT_BLC_ONLY.replace("heading 90 deg", "hedding 90 deg"))
    for command in (("run", str(bad)), ("compare", str(bad), "--controllers", "blc")):
        result = invoke(*command, "--out", str(tmp_path / "out"))
        assert result.exit_code == 1
        assert "error[E102]: unknown setting 'hedding'" in result.stderr
        assert "fix the errors first" in result.stderr
    assert not (tmp_path / "out").exists()


def start_run(scenario: Path, log: Path, cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*PYTHON_MAIN, "run", str(scenario), "--out", str(log)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_then_signal(proc: subprocess.Popen[str], log: Path, sig: int) -> tuple[str, str]:
    """Once the log exists and ~1.5 s more have passed, send ``sig``; the process's output."""
    try:
        deadline = time.monotonic() + 60.0
        while not (log.exists() and log.stat().st_size > 0):
            assert proc.poll() is None, f"the run ended before it started: {proc.communicate()}"
            assert time.monotonic() < deadline, "no log after 60 s"
            time.sleep(0.05)
        time.sleep(1.5)
        assert proc.poll() is None, "the run finished before it could be interrupted"
        proc.send_signal(sig)
        return proc.communicate(timeout=60.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_a_run_stopped_with_sigint_leaves_a_log_that_report_reads(tmp_path: Path) -> None:
    log = tmp_path / "stopped.mcap"
    # scenario 1 in full takes several seconds: 3 h of simulated time at a 1 s plant step
    proc = start_run(EXAMPLES / "scenario1_static.atc", log, tmp_path)
    out, err = wait_then_signal(proc, log, signal.SIGINT)
    assert proc.returncode == 130, err
    assert "interrupted at" in out and "log: " in out
    logged = read_log(log)
    assert logged.complete and logged.metrics is not None
    assert 0 < logged.plant_times_ms[-1] < 3 * 3600 * 1000

    reported = invoke("report", str(log))
    assert reported.exit_code == 0, reported.output
    assert "Scenario 1: static obstacle avoidance: controller blc" in reported.stdout
    assert "interrupted at" in reported.stdout
    # the run stops between instants, so the log holds exactly what the run summarized
    assert reported.stdout == out


def test_a_killed_run_leaves_a_log_that_report_reads(tmp_path: Path) -> None:
    log = tmp_path / "killed.mcap"
    proc = start_run(EXAMPLES / "scenario1_static.atc", log, tmp_path)
    wait_then_signal(proc, log, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    logged = read_log(log)
    assert not logged.complete and logged.metrics is None
    assert logged.plant_times_ms.size > 0

    reported = invoke("report", str(log))
    assert reported.exit_code == 0, reported.output
    assert "ends early (the run was killed, or its disk filled)" in reported.stderr
    assert "interrupted at" in reported.stdout


def test_output_paths_are_checked_before_running(tmp_path: Path) -> None:
    directory = tmp_path / "adir"
    directory.mkdir()
    ran = invoke("run", str(EXAMPLES / "head_on.atc"), "--out", str(directory))
    assert ran.exit_code == 2 and "is a directory" in ran.output
    a_file = tmp_path / "afile"
    a_file.write_text("")
    compared = invoke(
        "compare", str(EXAMPLES / "head_on.atc"), "--controllers", "blc", "--out", str(a_file)
    )
    assert compared.exit_code == 2 and "cannot be a directory" in compared.output
    twice = invoke("compare", str(EXAMPLES / "head_on.atc"), "--controllers", "blc,blc")
    assert twice.exit_code == 2 and "twice" in twice.output


def test_a_log_without_a_run_record_is_an_error(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    reported = invoke("report", str(empty))
    assert reported.exit_code == 1 and "holds no run record" in reported.output


# --- issue 11: a full disk, two runs on one log, logs from elsewhere ------------------------


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")
def test_a_log_on_a_full_device_is_an_error_not_a_traceback(short_file: Path) -> None:
    done = subprocess.run(
        [*PYTHON_MAIN, "run", str(short_file), "--out", "/dev/full"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1, done.stderr
    assert "cannot write the log '/dev/full': No space left on device" in done.stderr
    assert "Traceback" not in done.stderr


def _small_file_system(limit: int) -> Any:
    """In the child: files may grow to ``limit`` bytes, as on a nearly full disk (past it a
    write fails; SIGXFSZ would kill the process instead, so it is ignored as a disk is)."""
    import resource

    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


def test_a_disk_that_fills_during_a_run_gives_the_summary_and_a_readable_log(
    short_file: Path, tmp_path: Path
) -> None:
    log = tmp_path / "x.mcap"
    done = subprocess.run(
        [*PYTHON_MAIN, "run", str(short_file), "--out", str(log)],
        capture_output=True,
        text=True,
        check=False,
        preexec_fn=_small_file_system(40_000),
    )
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    assert f"cannot write the log '{log}': File too large" in done.stderr
    assert "the run stopped at" in done.stderr and "the log keeps what was written" in done.stderr
    assert "compute per layer" in done.stdout  # the summary of what ran
    logged = read_log(log)
    assert not logged.complete and logged.plant_times_ms.size > 0
    assert invoke("report", str(log)).exit_code == 0


def test_a_second_run_on_a_log_being_written_is_refused(short_file: Path, tmp_path: Path) -> None:
    from atcctl.io.mcap_log import LogWriter
    from atcctl.lang.compile import compile_source
    from atcctl.model.records import EventKind

    log = tmp_path / "busy.mcap"
    scenario = compile_source(SHORT_BLC_ONLY, "short.atc").scenario
    assert scenario is not None
    with LogWriter(log, scenario, "blc", None, ()) as first:
        first.event(0, EventKind.ARRIVAL, {"aircraft": "AC1"})
        done = subprocess.run(
            [*PYTHON_MAIN, "run", str(short_file), "--out", str(log)],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 2
        assert "is being written by another run" in done.stderr
    # the first run's log is whole: the refused run did not truncate or interleave it
    logged = read_log(log)
    assert logged.complete and logged.controller == "blc" and len(logged.events) == 1


def test_report_of_a_log_killed_before_its_first_step_shows_no_nan(tmp_path: Path) -> None:
    from atcctl.io.mcap_log import LogWriter
    from atcctl.lang.compile import compile_source

    log = tmp_path / "early.mcap"
    scenario = compile_source(SHORT_BLC_ONLY, "short.atc").scenario
    assert scenario is not None
    LogWriter(log, scenario, "blc", None, ()).close()
    result = invoke("report", str(log))
    assert result.exit_code == 0, result.output
    assert "nan" not in result.output.lower()


def test_compare_repeat_reports_medians_of_runs_that_flew_identically(
    short_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "logs"
    args = ("compare", str(short_file), "--controllers", "blc,sl-ac", "--out", str(out))
    result = invoke(*args, "--repeat", "2", "--json")
    assert result.exit_code == 0, result.output
    blc, sl_ac = json.loads(result.stdout)["results"]
    for r in (blc, sl_ac):
        assert r["repeats"] == 2 and r["repeats_identical"] is True
        runs = r["compute_runs"]
        assert len(runs) == 2
        assert runs[0] == r["compute"]  # the first repeat's, as in its log
        # the same solves and iterations each time; the times are the medians of the two
        assert [x["sqp_iterations"] for x in runs[0]["layers"]] == [
            x["sqp_iterations"] for x in runs[1]["layers"]
        ]
        median = r["compute_median"]
        assert median["cpu_total_s"] == pytest.approx(
            (runs[0]["cpu_total_s"] + runs[1]["cpu_total_s"]) / 2
        )
        assert median["total_s"] == pytest.approx((runs[0]["total_s"] + runs[1]["total_s"]) / 2)
    t_ac, t_blc = sl_ac["compute_median"]["cpu_total_s"], blc["compute_median"]["cpu_total_s"]
    assert blc["reduction_vs_sl_ac"] == pytest.approx((t_ac - t_blc) / t_ac)
    assert len(blc["reduction_runs"]) == 2 and sl_ac["reduction_runs"] == [0.0, 0.0]
    # every repeat's log, the first under the single run's name; the repeats flew the same path
    first, second = read_log(out / "short.blc.mcap"), read_log(out / "short.blc.r2.mcap")
    np.testing.assert_array_equal(first.states, second.states)
    assert blc["log"] == str(out / "short.blc.mcap")
    table = invoke(*args, "--repeat", "2")
    assert table.exit_code == 0, table.output
    assert "median of 2 repeats" in table.stdout and "–" in table.stdout


def test_compare_repeat_must_be_positive(short_file: Path, tmp_path: Path) -> None:
    result = invoke(
        "compare", str(short_file), "--controllers", "blc", "--out", str(tmp_path), "--repeat", "0"
    )
    assert result.exit_code == 2 and "--repeat must be at least 1" in result.output


@pytest.mark.parametrize("n", ["0", "-1"])
@pytest.mark.parametrize("command", ["run", "compare"])
def test_workers_must_be_at_least_one(
    short_file: Path, tmp_path: Path, command: str, n: str
) -> None:
    args: tuple[str, ...] = ("run", str(short_file), "--out", str(tmp_path / "x.mcap"))
    if command == "compare":
        args = ("compare", str(short_file), "--controllers", "blc", "--out", str(tmp_path))
    result = invoke(*args, "--workers", n)
    assert result.exit_code == 2, result.output
    assert f"error: --workers must be at least 1, found {n}" in result.output
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    assert not list(tmp_path.glob("*.mcap"))  # checked before anything ran


def test_run_with_workers_prints_what_one_process_does(short_file: Path, tmp_path: Path) -> None:
    """``--workers 2`` is accepted, and the results are those of ``--workers 1`` but for the
    measured times; its solver processes end with the run."""
    docs = []
    for n in ("1", "2"):
        result = invoke(
            "run", str(short_file), "--out", str(tmp_path / f"{n}.mcap"), "--json", "--workers", n
        )
        assert result.exit_code == 0, result.output
        assert not multiprocessing.active_children()
        (doc,) = json.loads(result.stdout)["results"]
        del doc["log"], doc["compute"]
        docs.append(doc)
    assert docs[0] == docs[1]


@pytest.mark.parametrize("command", ["run", "compare", "sweep"])
def test_help_names_the_workers_option(command: str) -> None:
    result = invoke(command, "--help")
    assert result.exit_code == 0
    assert "--workers" in result.output


def test_a_lost_solver_process_is_an_error_not_a_traceback(
    short_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from atcctl.control import pool
    from tests.sim.test_run import _lost

    monkeypatch.setattr(pool, "solve", _lost)
    log = tmp_path / "lost.mcap"
    result = invoke("run", str(short_file), "--out", str(log), "--workers", "2")
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    assert "error: a solver process ended in the middle of a solve" in text
    assert "the log keeps what ran" in text and "Traceback" not in text
    assert read_log(log).complete
