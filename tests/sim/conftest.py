"""Small scenarios for the simulation tests, compiled from source as a user would write them."""

from __future__ import annotations

from atcctl.lang.compile import compile_source
from atcctl.model.scenario import Scenario

KM = 1000.0


def compile_scenario(source: str, name: str = "test.atc") -> Scenario:
    """The compiled scenario; a source with errors fails the test with its diagnostics."""
    compiled = compile_source(source, name)
    assert compiled.scenario is not None, [d.message for d in compiled.diagnostics]
    return compiled.scenario


def single_level_source(
    aircraft: str,
    *,
    duration: str = "2 min",
    step: str = "5 s",
    forbidden: str = "",
    extra_settings: str = "",
) -> str:
    """One fixed-speed single-level layer (period 10 s, horizon 6) around the given aircraft."""
    return f"""
scenario "sim test" {{
    duration {duration}
    step {step}
    {extra_settings}
}}
{aircraft}
{forbidden}
layer straight {{
    period 10 s;  horizon 6
    speed 200 m/s;  accel 0 m/s2;  turn ±0.5 deg/s
    weights {{ destination 1e-4 }}
    separation off
}}
controller sl {{ layer straight }}
"""
