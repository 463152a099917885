"""Scenario 3 (thesis sc. 3): with feedback on and a wider local speed bound the two levels' inputs
disagree (`blc-wide`, thesis Figs. 21–22); `target next` removes the curvature that the local layer
adds when it pulls toward the final destination (`blc` against `blc-feedback`, thesis Figs. 17–18).

The curvature is the thesis's Fig. 11/17 curve: between two forbidden areas, where the shortest path
is straight, the local layer pulling toward the final destination "strafes away from the setpoints"
and the path bows. Measured between the first two areas (from 1200 s, the first global instant after
the plant passes area1, to 2700 s, when it reaches area2): the largest distance of the plant path
from the straight line joining its ends, against the largest distance of the setpoints in force
there from the same line (the global plan's own rounding, which the local layer is asked to follow).
With `target final` the path bows about 6 km, further than any setpoint; with `target next` about
1 km, no further than its setpoints: the local layer adds no curve of its own. What remains is the
global layer's, which re-plans from the measured state (feedback on) with 300 s samples. Both paths
have the same length: the speed stays at 200 m/s and both arrive at the same time.

Variant: the first 45 min (an exact prefix of the full run), past the first forbidden area and into
the second.

Measures (atcctl.report.measures, the results page's own): the disagreement is counted per global
period, between the global plan's first acceleration and the mean acceleration the local layer
applied over the period (the controls plot draws the two). Besides the bow, the
plant's total heading change ∫|β| dt and its mean distance from the setpoints at their times.
"""

from __future__ import annotations

import numpy as np
import pytest

from atcctl.io.mcap_log import LoggedRun, read_log
from atcctl.model.scenario import BiLevel, Scenario, Target
from atcctl.report.measures import bow, level_disagreement, setpoint_distances
from atcctl.sim.run import RunResult
from tests.findings.variants import fly, turned_rad, variant

EXAMPLE = "scenario3_feedback.atc"
NAMES = ("blc", "blc-feedback", "blc-wide")
ACCEL_THRESHOLD = 0.01  # m/s²: smaller accelerations are holding the speed


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return variant(EXAMPLE, ("duration    2.5 h", "duration    45 min"))


@pytest.fixture(scope="module")
def runs(
    scenario: Scenario, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, tuple[RunResult, LoggedRun]]:
    out = {}
    for name in NAMES:
        log = tmp_path_factory.mktemp("scenario3") / f"{name}.mcap"
        out[name] = (fly(scenario, name, log), read_log(log))
    return out


def bilevel(result: RunResult) -> BiLevel:
    assert isinstance(result.controller, BiLevel)
    return result.controller


def test_the_variants_differ_as_the_example_says(
    runs: dict[str, tuple[RunResult, LoggedRun]],
) -> None:
    blc, feedback, wide = (bilevel(runs[name][0]) for name in NAMES)
    assert blc.setpoints.feedback and feedback.setpoints.feedback and wide.setpoints.feedback
    assert blc.setpoints.target == Target.NEXT and wide.setpoints.target == Target.NEXT
    assert feedback.setpoints.target == Target.FINAL
    assert wide.local_layer.speed.wider_than(wide.global_layer.speed)
    assert blc.local_layer.speed == blc.global_layer.speed


def test_feedback_with_a_wider_local_bound_makes_the_levels_disagree(
    runs: dict[str, tuple[RunResult, LoggedRun]],
) -> None:
    result, logged = runs["blc-wide"]
    spec = bilevel(result)
    # the cause: the local layer flies above the global bound, and feeds that state back
    top = spec.global_layer.speed.high
    assert float(np.nanmax(result.path.states[:, 0, 2])) > top + 10.0
    starts = [plan.states[0, 0, 2] for plan in logged.plans if plan.role == "global"]
    assert max(starts) > top + 10.0
    # the effect: the global plan asks to slow down in (nearly) every period, and the local
    # layer does not follow in most of them ...
    ignored, asked = level_disagreement(logged, ACCEL_THRESHOLD)
    periods = len([plan for plan in logged.plans if plan.role == "global"]) - 1
    assert periods >= 8 and asked >= periods - 1
    assert ignored >= asked / 2
    # ... where the same BLC with equal bounds never asks for a speed change at all
    assert level_disagreement(runs["blc"][1], ACCEL_THRESHOLD) == (0, 0)


def mean_setpoint_distance(result: RunResult, logged: LoggedRun) -> float:
    distances = setpoint_distances(logged)
    assert len(distances) >= 8
    return float(np.mean(distances))


BETWEEN_AREAS_MS = (1_200_000, 2_700_000)


def test_target_next_removes_the_curvature(runs: dict[str, tuple[RunResult, LoggedRun]]) -> None:
    next_, final = runs["blc"], runs["blc-feedback"]
    bow_next, setpoints_next = bow(next_[1], *BETWEEN_AREAS_MS)
    bow_final, setpoints_final = bow(final[1], *BETWEEN_AREAS_MS)
    # target final: the path bows further than the global plan asks, by kilometres
    assert bow_final > setpoints_final + 1000.0
    # target next: a quarter of that at most, and no further than the setpoints in force
    assert bow_next <= 0.25 * bow_final
    assert bow_next <= setpoints_next
    # and over the whole variant: at least 20 % less turning, at least 20 % closer to the setpoints
    assert turned_rad(next_[0], 0) <= 0.8 * turned_rad(final[0], 0)
    assert mean_setpoint_distance(*next_) <= 0.8 * mean_setpoint_distance(*final)
