from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from atcctl.model.results import AircraftMetrics, Compute, LayerCompute, ResultDocument, RunMetrics

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SPEC = ROOT.parent / "shared" / "spec"


@pytest.fixture
def examples_dir() -> Path:
    return EXAMPLES


def made_up_result(
    total_s: float = 1.0,
    reduction: float | None = None,
    layers: tuple[LayerCompute, ...] = (),
    log: str | None = None,
) -> ResultDocument:
    """A result document with these compute figures, for the code that only tabulates results
    (a sweep's, say): one aircraft that flew 10 km and arrived, no intrusion."""
    metrics = RunMetrics(
        simulated_s=60.0,
        max_intrusion_m=0.0,
        intrusions=(),
        min_separation_m=None,
        los_events=(),
        aircraft=(AircraftMetrics("AC1", 10_000.0, 100.0, 60.0, 50.0),),
        compute=Compute(total_s, layers),
    )
    return ResultDocument("blc", None, log, metrics, reduction)


@pytest.fixture(scope="session")
def bluesky_sim(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """BlueSky initialized once per test session (it can be only once per process), headless,
    in a working directory of its own, with its pure-Python conflict detection
    (``prefer_compiled = False``: its compiled detector lets only one aircraft of a pair
    manoeuvre) and no plugins. For the tests of the optional ``bluesky`` extra, which skip
    without it before they ask for this."""
    from importlib import resources

    import bluesky

    if bluesky.traf is None:
        workdir = tmp_path_factory.mktemp("bluesky")
        default = (resources.files("bluesky.resources") / "default.cfg").read_text()
        lines = [
            "prefer_compiled = False"
            if line.startswith("prefer_compiled")
            else ("enabled_plugins = []" if line.startswith("enabled_plugins") else line)
            for line in default.splitlines()
        ]
        config = workdir / "settings.cfg"
        config.write_text("\n".join(lines) + "\n")
        bluesky.init(mode="sim", detached=True, configfile=str(config), workdir=str(workdir))
    assert not bluesky.settings.prefer_compiled
    return bluesky
