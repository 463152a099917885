"""Comparing runs: eq. 29's reduction of compute against SL-AC, and the repeats of one run
(``--repeat N``) taken together. On CPU time by default (docs/control.md, "Reduction against
SL-AC"); the records themselves are in atcctl/model/results.py."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import replace

from atcctl.model.results import ResultDocument

__all__ = ["add_reductions", "merge_repeats", "reduction", "reduction_against", "with_reduction"]


def _flown(doc: ResultDocument) -> str:
    """What a run did, without what it measured: the metrics and the compute's counts. Two
    repeats of a run (deterministic) give the same text; NaN compares equal as text."""
    m = doc.metrics.to_json()
    m["compute"] = [
        (x.layer, x.solves, x.sqp_iterations, x.elastic, x.failures)
        for x in doc.metrics.compute.layers
    ]
    return json.dumps(m, sort_keys=True)


def merge_repeats(docs: Sequence[ResultDocument]) -> ResultDocument:
    """The repeats of one controller's run as one document. A repeat stopped early (Ctrl-C) is
    left out when one ran to the end: its compute is no total. Whether they all flew alike is
    checked on every metric but compute, to the last bit, and the compute's counts."""
    complete = [d for d in docs if not d.interrupted] or list(docs[:1])
    first = complete[0]
    if len(complete) == 1:
        return first
    return replace(
        first,
        compute_runs=tuple(d.metrics.compute for d in complete),
        repeats_identical=all(_flown(d) == _flown(first) for d in complete[1:]),
    )


def reduction(t_sl_ac: float, t_x: float) -> float | None:
    """Eq. 29: (T_SL-AC − T_X) / T_SL-AC; None when a time is not known (NaN)."""
    if math.isnan(t_sl_ac) or math.isnan(t_x):
        return None
    return (t_sl_ac - t_x) / t_sl_ac if t_sl_ac > 0 else None


def reduction_against(
    base: ResultDocument, result: ResultDocument, wall: bool = False
) -> float | None:
    """Eq. 29 of ``result`` against SL-AC's ``base`` on CPU time (``wall``: on wall time), when
    both ran to the end: a run stopped early spent less than a whole run, so it gives no
    reduction, nor is one taken against it. With repeats, of the medians.

    CPU time, because wall time on a shared machine is the solve's plus whatever else ran: the
    same point's reduction moved by tens of percent between runs (issue 12)."""
    if result.interrupted or base.interrupted:
        return None
    if wall:
        return reduction(base.compute.total_s, result.compute.total_s)
    return reduction(base.compute.cpu_total_s, result.compute.cpu_total_s)


def with_reduction(result: ResultDocument, base: ResultDocument) -> ResultDocument:
    """``result`` with eq. 29 against SL-AC's ``base``: on CPU and wall time, and repeat by
    repeat (the k-th against SL-AC's k-th, run next to it) when both were repeated alike."""
    runs: tuple[float | None, ...] = ()
    if (
        len(result.compute_runs) > 1
        and len(result.compute_runs) == len(base.compute_runs)
        and not (result.interrupted or base.interrupted)
    ):
        runs = tuple(
            reduction(b.cpu_total_s, r.cpu_total_s)
            for b, r in zip(base.compute_runs, result.compute_runs, strict=True)
        )
    return replace(
        result,
        reduction_vs_sl_ac=reduction_against(base, result),
        reduction_vs_sl_ac_wall=reduction_against(base, result, wall=True),
        reduction_runs=runs,
    )


def add_reductions(results: Sequence[ResultDocument]) -> list[ResultDocument]:
    """Every result with its eq. 29 reduction against the one of SL-AC, if it ran."""
    base = next((r for r in results if r.controller == "sl-ac"), None)
    if base is None:
        return list(results)
    return [with_reduction(r, base) for r in results]
