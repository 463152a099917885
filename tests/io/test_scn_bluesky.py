"""BlueSky loads what export-scn writes (the optional ``bluesky`` extra: ``pip install
atcctl[bluesky]``; skipped without it): every example's aircraft start where atcctl's do, as
B744s at FL300 at atcctl's speed as TAS, and its areas are there; a run's replay flies where
the run flew. BlueSky runs headless in this process (tests/conftest.py's bluesky_sim, shared
with tests/control/test_mvp_bluesky.py: it can be initialized once per process)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from atcctl.check import check_file
from atcctl.io.bluesky import ALTITUDE_M, Origin, cas_to_tas, mach_to_tas, tas_to_cas
from atcctl.io.mcap_log import read_log
from atcctl.io.scn_export import export_scn, replay_commands
from atcctl.model.records import EventKind
from atcctl.model.resolve import choose_controller
from atcctl.sim.run import run

pytest.importorskip("bluesky")

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").glob("*.atc"))
ORIGIN = Origin()


@pytest.fixture(scope="module")
def bs(bluesky_sim: Any) -> Any:
    return bluesky_sim  # tests/conftest.py


def load(bs: Any, scn: Path, aircraft: int) -> None:
    """Open ``scn`` as BlueSky's IC does and step until its aircraft exist."""
    from bluesky import stack

    stack.stack(f"IC {scn}")
    for _ in range(10):
        bs.sim.step()
        if bs.traf.ntraf == aircraft:
            return
    raise AssertionError(f"BlueSky made {bs.traf.ntraf} of {aircraft} aircraft from {scn}")


def test_the_atmosphere_is_bluesky_s() -> None:
    from bluesky.tools import aero

    for tas in (150.0, 200.0, 250.0):
        assert tas_to_cas(tas) == pytest.approx(float(aero.vtas2cas(tas, ALTITUDE_M)), rel=1e-12)
        cas = tas_to_cas(tas)
        assert cas_to_tas(cas) == pytest.approx(float(aero.vcas2tas(cas, ALTITUDE_M)), rel=1e-12)
    assert mach_to_tas(0.8) == pytest.approx(float(aero.vmach2tas(0.8, ALTITUDE_M)), rel=1e-12)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_loads_headless_where_ours_start(bs: Any, path: Path, tmp_path: Path) -> None:
    from bluesky.tools import areafilter

    scenario = check_file(path).scenario
    assert scenario is not None
    scn = tmp_path / f"{path.stem}.scn"
    scn.write_text(export_scn(scenario, ORIGIN, str(path)), encoding="utf-8")
    load(bs, scn, len(scenario.aircraft))
    traf, t = bs.traf, float(bs.sim.simt)  # BlueSky has flown them since they were created
    assert list(traf.id) == [a.name.upper() for a in scenario.aircraft]
    worst = 0.0
    for i, a in enumerate(scenario.aircraft):
        x, y = ORIGIN.to_xy(float(traf.lat[i]), float(traf.lon[i]))
        ahead = a.speed_mps * t  # where ours is after t of straight flight
        expected = (
            a.position.x + ahead * math.sin(a.heading_rad),
            a.position.y + ahead * math.cos(a.heading_rad),
        )
        worst = max(worst, math.hypot(x - expected[0], y - expected[1]))
        turn = (float(traf.hdg[i]) - math.degrees(a.heading_rad) + 180) % 360 - 180
        assert abs(turn) < 0.2  # BlueSky's LNAV has begun to turn toward the waypoint
        assert float(traf.tas[i]) == pytest.approx(a.speed_mps, abs=1e-5)
        assert float(traf.alt[i]) == pytest.approx(ALTITUDE_M)
        assert bool(traf.swlnav[i]) and not bool(traf.swvnav[i])  # level, to its destination
    assert worst < 0.1  # m
    for f in scenario.forbidden:
        circle = areafilter.basic_shapes[f.name.upper()]
        x, y = ORIGIN.to_xy(circle.clat, circle.clon)
        assert math.hypot(x - f.center.x, y - f.center.y) < 1e-3
        assert circle.r * 1852.0 == pytest.approx(f.radius_m, abs=1e-3)
    print(
        f"{path.name}: {traf.ntraf} aircraft, {len(scenario.forbidden)} areas loaded; "
        f"starts within {worst * 1000:.1f} mm after {t:.2f} s"
    )


def test_a_replay_flies_where_the_run_flew(bs: Any, tmp_path: Path) -> None:
    path = next(p for p in EXAMPLES if p.stem == "head_on")
    scenario = check_file(path).scenario
    assert scenario is not None
    log = tmp_path / "head_on.blc.mcap"
    run(scenario, choose_controller(scenario, "blc"), log, workers=1)
    logged = read_log(log)
    arrivals = {
        str(e.data["aircraft"]): e.t_ms for e in logged.events if e.kind == EventKind.ARRIVAL
    }
    commands = replay_commands(
        logged.plant_times_ms, logged.names, logged.states, logged.inputs, arrivals
    )
    scn = tmp_path / "head_on.replay.scn"
    scn.write_text(export_scn(scenario, ORIGIN, str(path), commands, str(log)), encoding="utf-8")
    load(bs, scn, 2)
    worst, times = 0.0, logged.plant_times_ms
    while bs.sim.simt < 660:
        bs.sim.step()
        t_ms = round(float(bs.sim.simt) * 1000)
        if t_ms % 10_000:
            continue
        k = int(np.searchsorted(times, t_ms))
        for j, name in enumerate(logged.names):
            i = bs.traf.id.index(name.upper())
            x, y = ORIGIN.to_xy(float(bs.traf.lat[i]), float(bs.traf.lon[i]))
            worst = max(worst, math.hypot(x - logged.states[k, j, 0], y - logged.states[k, j, 1]))
    assert worst < 200.0  # m, over 11 min at 200 m/s and the run's turns
    print(f"head_on blc replayed in BlueSky: within {worst:.0f} m of the log over 660 s")
