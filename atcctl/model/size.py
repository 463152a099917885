"""How large one layer's QP is, and what solving it costs here: counted in plain Python from the
scenario, without building it (lint must not load numpy; docs/architecture.md, "Start-up").

The counts mirror ``atcctl/control/ocp/``: the columns of ``sparsity.Layout``, the rows that
``sparsity.prune`` keeps (a circle or a pair gets a row at step k only if it can come within reach
by then, at the larger of the present and the top speed) and the entries each row family of
``transcription.QpBuilder`` adds. tests/model/test_size.py checks them against the real QP.

Memory and time are estimates, calibrated on the machine atcctl is developed on (2 shared cores,
piqp; the constants say what was measured). Beside the QP's own size they count the
forbidden-area geometry of each QP build: ``geometry.exit_side`` compares every circle row with
every circle, once per circle (rows × circles arrays, rows × circles² work), and
``geometry._circle_groups`` groups the circles by label propagation (circles² arrays, circles³
work). With a few circles neither matters; with thousands they dominate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from atcctl.model.scenario import (
    Aircraft,
    BiLevel,
    Controller,
    ForbiddenArea,
    Layer,
    Role,
    Scenario,
    SqpMode,
)

# --- calibration: measured on this machine (2 shared cores, piqp) with benchmarks/sqp.py and
# benchmarks/size.py; the figures are in the constants' comments ---

BASE_BYTES = 65 * 2**20
"""What a run holds before its first QP: Python, numpy, scipy, qpsolvers and the backends."""

BYTES_PER_KKT_NONZERO = 400.0
"""Peak memory per KKT nonzero of a solve: QpBuilder's triplets, patterns and CSC copies,
qpsolvers' conversions and the backend's factorization. Measured 320 B (30 aircraft, N = 100,
separation: 394 k nonzeros, 120 MiB above the base); rounded up, as a peak must not be missed."""

BYTES_PER_FILL = 16.0
"""Per entry of the dense blocks separation adds to the factorization (a value and an index)."""

BYTES_PER_ROW_CIRCLE = 80.0
"""exit_side's arrays over (circle rows × circles), about ten of float64: measured 75 B (one
aircraft, N = 30, 300 circles: 2,098 rows)."""

BYTES_PER_CIRCLE_PAIR = 40.0
"""_circle_groups' arrays over (circles × circles): distances, the touch mask, the labels."""

SECONDS_PER_SOLVE = 2.0e-3
"""The fixed cost of a solve whatever its size: the rollouts, the records, the warm start."""

SECONDS_PER_QP = 0.5e-3
"""The fixed cost of one QP: assembly in Python, qpsolvers' checks, the backend's set-up."""

SECONDS_PER_KKT_NONZERO = 0.7e-6
"""One QP per KKT nonzero without separation, where the backend's time is linear: assembly
0.33 µs and piqp 0.36 µs per nonzero (one aircraft, N = 60: 3,866 nonzeros, 1.3 + 1.4 ms)."""

COUPLED_SECONDS = 4.07e-12
COUPLED_EXPONENT = 7 / 3
"""With separation rows the backend's time grows as COUPLED_SECONDS · nonzeros^(7/3): the pair
rows couple every aircraft's positions at a step, and the factorization fills in. Fitted to
piqp per QP: 10 aircraft, N = 15: 9.6 k nonzeros, 8.4 ms; 50 aircraft, N = 15: 63.5 k, 0.66 s
(benchmarks/sqp.py); 30 aircraft, N = 100: 394 k, 50 s (benchmarks/size.py); exponents 2.31
and 2.37 between them."""

SECONDS_PER_GEOMETRY_OP = 4.6e-9
"""One QP build per elementwise operation of the circle geometry (rows × circles² and circles³):
one aircraft, N = 30, 300 circles: 2,098 rows, 2.2·10⁸ operations, 0.99 s."""

QPS_PER_SOLVE = 3
"""QPs in a typical full solve: the benchmarks' warm medians take 1 to 9 (10 aircraft, N = 15:
3 QPs, 47 ms); ``sqp { mode rti }`` takes one. Retries after an infeasible plan take up to
max_iterations × 9: the estimate is of a solve that goes well."""


@dataclass(frozen=True)
class ProblemSize:
    """One QP of a layer (the exact QP, not its elastic variant) and its estimated cost."""

    layer: str
    aircraft: int  # in the problem
    steps: int  # N
    circles: int  # forbidden areas in the scenario
    variables: int
    equality_rows: int
    inequality_rows: int  # after pruning
    circle_rows: int
    pair_rows: int  # separation rows at the samples and, with closest_approach, between them
    nnz_p: int  # P as built: both triangles
    nnz_p_upper: int  # its upper triangle with the diagonal, as the backends take it
    nnz_a: int
    nnz_g: int
    fill: int  # entries of the dense per-step blocks separation adds to the factorization
    qps: int  # QPs per solve assumed
    memory_bytes: float  # estimated peak of one solve
    seconds: float  # estimated time of one solve

    @property
    def kkt_nonzeros(self) -> int:
        """The KKT matrix [P Aᵀ Gᵀ; A · ·; G · ·]: P's upper triangle, A, G, and a diagonal
        entry per variable and per row (the backends regularize it)."""
        return (
            self.nnz_p_upper
            + self.nnz_a
            + self.nnz_g
            + self.variables
            + self.equality_rows
            + self.inequality_rows
        )

    def summary(self) -> str:
        """The estimate in a few words, for `atcctl run`'s out-of-memory error."""
        gib = self.memory_bytes / 2**30
        return (
            f"{gib:.3g} GiB for {self.aircraft:,} aircraft × {self.steps:,} steps, "
            f"{self.inequality_rows:,} rows after pruning"
        )


def steps_in_reach(gap: float, speed: float, period_s: float, horizon: int) -> int:
    """How many of the steps k = 1..N pass sparsity.prune's test ``gap ≤ speed · (period · k)``:
    the last ones, since the reach grows with k. Computed without looping over k."""
    if gap <= 0.0:
        return horizon
    if speed <= 0.0:
        return 0
    k = max(1, math.ceil(gap / (speed * period_s)))
    # the division can round across the boundary; prune's own comparison settles it
    while k > 1 and gap <= speed * (period_s * (k - 1)):
        k -= 1
    while k <= horizon and not gap <= speed * (period_s * k):
        k += 1
    return max(0, horizon - k + 1)


def _free_inputs(layer: Layer) -> tuple[bool, bool]:
    """Ocp.free: a range with low == high fixes the input."""
    return (layer.accel.high > layer.accel.low, layer.turn.high > layer.turn.low)


def _l1_terms(layer: Layer) -> list[bool]:
    """problem.l1_terms: for each term with a weight on a free input, whether it is on Δu."""
    w = layer.weights
    accel, turn = _free_inputs(layer)
    terms: list[bool] = []
    for free, absolute, change in ((accel, w.accel, w.accel_change), (turn, w.turn, w.turn_change)):
        if free and absolute > 0:
            terms.append(False)
        if free and change > 0:
            terms.append(True)
    return terms


def _terminal_at_end(ac: Aircraft, layer: Layer) -> bool:
    """problem.terminal_steps_for puts the terminal cost at step N (a state outside P's curvature
    blocks, which end at N − 1) only far from the destination."""
    reach = max(layer.speed.high, ac.speed_mps) * layer.period_s
    distance = ac.position.distance_to(ac.destination)
    return reach <= 0 or math.floor(distance / reach) >= layer.horizon


def _separation_fill(first_steps: Sequence[int], horizon: int) -> int:
    """Σ over steps of (2·a_k)², a_k the aircraft with a pair row at step k (the pair rows of an
    aircraft start at its first step and go on to N). a_k changes only at the aircraft's first
    steps, so the sum is taken piecewise: linear in the aircraft, whatever the horizon."""
    starts = sorted(f for f in first_steps if f <= horizon)
    ends = [*starts[1:], horizon + 1] if starts else []
    fill = 0
    for active, (start, end) in enumerate(zip(starts, ends, strict=True), 1):
        fill += (end - start) * (2 * active) ** 2
    return fill


def problem_size(
    scenario: Scenario,
    layer: Layer,
    group: Sequence[Aircraft],
    setpoint_rows: int = 0,
    minimum_m: float | None = None,
) -> ProblemSize:
    """The QP of ``layer``'s first solve for ``group`` (the aircraft at their initial states, all
    planned together), and its estimated cost. ``minimum_m``: the separation its pair rows are
    pruned with (:func:`pruned_minimum_m`); None: the layer's own."""
    n, big_n, h = len(group), layer.horizon, layer.period_s
    areas: Sequence[ForbiddenArea] = scenario.forbidden
    accel_free, turn_free = _free_inputs(layer)
    nf = int(accel_free) + int(turn_free)
    terms = _l1_terms(layer)
    variables = n * big_n * (nf + 4 + len(terms))
    eq_rows = 4 * n * big_n
    # the identity on each state step, Ã_k on the state before (k ≥ 1), B̃_k on the free inputs
    nnz_a = 4 * n * big_n + 16 * n * (big_n - 1) + 4 * nf * n * big_n

    reach = [max(ac.speed_mps, layer.speed.high) for ac in group]
    rows = nnz_g = 0
    if accel_free:  # speed bounds, v_min and v_max
        rows += 2 * n * big_n
        nnz_g += 2 * n * big_n
    circle_rows = sum(
        steps_in_reach(ac.position.distance_to(a.center) - a.radius_m, v, h, big_n)
        for ac, v in zip(group, reach, strict=True)
        for a in areas
    )
    rows += circle_rows
    nnz_g += 2 * circle_rows  # the position of one aircraft

    pair_rows = fill = 0
    delta = (
        layer.sample_minimum_m(scenario.settings.separation_m) if minimum_m is None else minimum_m
    )
    if layer.separation and n > 1:
        first = [big_n + 1] * n
        within = at_first = 0
        for i in range(n):
            for j in range(i + 1, n):
                d = group[i].position.distance_to(group[j].position)
                k = steps_in_reach(d - delta, reach[i] + reach[j], h, big_n)
                pair_rows += k
                if k:
                    start = big_n - k + 1
                    first[i], first[j] = min(first[i], start), min(first[j], start)
                if k == big_n:  # step 1 in reach
                    if d < delta:
                        within += 1
                    else:
                        at_first += 1
        rows += pair_rows
        nnz_g += 4 * pair_rows  # the positions of both aircraft
        fill = _separation_fill(first, big_n)
        if layer.closest_approach:
            # sparsity.closest_approach_rows: every pair row but the first interval of a pair
            # that starts within δ; a row in the first interval has only the inputs (x_0 is
            # fixed), a later one also both full states
            cpa = pair_rows - within
            rows += cpa
            nnz_g += cpa * (8 + 2 * nf) - 8 * at_first
            pair_rows += cpa
    rows += setpoint_rows
    nnz_g += 2 * setpoint_rows
    for is_change in terms:  # ± rows on u (or Δu) against the term's slack
        rows += 2 * n * big_n
        nnz_g += 2 * (2 * n * big_n + (n * (big_n - 1) if is_change else 0))

    # P: each aircraft's input block at step 0, the dense (state, input) blocks of the dynamics'
    # curvature at steps 1..N−1, and the terminal norm's 2×2 where it is not inside one
    nnz_p = n * (nf * nf + (big_n - 1) * (4 + nf) ** 2) if nf else 0
    nnz_p_upper = n * (nf * (nf + 1) + (big_n - 1) * (4 + nf) * (5 + nf)) // 2 if nf else 0
    if layer.weights.destination > 0:
        alone = sum(1 for ac in group if nf == 0 or _terminal_at_end(ac, layer))
        nnz_p += 4 * alone
        nnz_p_upper += 3 * alone

    m = len(areas)
    qps = 1 if layer.sqp.mode is SqpMode.RTI else min(QPS_PER_SOLVE, layer.sqp.max_iterations)
    geometry_ops = circle_rows * m * m + (m**3 if circle_rows and m > 1 else 0)
    size = ProblemSize(
        layer=layer.name,
        aircraft=n,
        steps=big_n,
        circles=m,
        variables=variables,
        equality_rows=eq_rows,
        inequality_rows=rows,
        circle_rows=circle_rows,
        pair_rows=pair_rows,
        nnz_p=nnz_p,
        nnz_p_upper=nnz_p_upper,
        nnz_a=nnz_a,
        nnz_g=nnz_g,
        fill=fill,
        qps=qps,
        memory_bytes=0.0,
        seconds=0.0,
    )
    kkt = size.kkt_nonzeros
    geometry_bytes = BYTES_PER_ROW_CIRCLE * circle_rows * m + (
        BYTES_PER_CIRCLE_PAIR * m * m if circle_rows else 0.0
    )
    memory = BASE_BYTES + BYTES_PER_KKT_NONZERO * kkt + BYTES_PER_FILL * fill + geometry_bytes
    per_qp = SECONDS_PER_QP + SECONDS_PER_KKT_NONZERO * kkt + SECONDS_PER_GEOMETRY_OP * geometry_ops
    if pair_rows:
        per_qp += COUPLED_SECONDS * kkt**COUPLED_EXPONENT
    return replace(size, memory_bytes=memory, seconds=SECONDS_PER_SOLVE + qps * per_qp)


def _setpoint_rows(controller: BiLevel, aircraft: int) -> int:
    """A bi-level controller's local layer at its first solve: each aircraft's next `count`
    setpoints (of those the global plan has) that fall on a local step within its horizon.
    Setpoint m is at m·c_s, on a local step when c_d divides it: every q-th one, q = c_d /
    gcd(c_s, c_d). Counted, not enumerated: lint stays linear in the file's size."""
    sp, local, glob = controller.setpoints, controller.local_layer, controller.global_layer
    if sp.every_ms <= 0 or local.period_ms <= 0:
        return 0
    planned = glob.horizon * glob.period_ms // sp.every_ms  # setpoints in a global plan
    within = local.horizon * local.period_ms // sp.every_ms  # m·c_s ≤ N_d·c_d
    q = local.period_ms // math.gcd(sp.every_ms, local.period_ms)
    return aircraft * (min(sp.count, planned, within) // q)


def pruned_minimum_m(scenario: Scenario, controller: Controller, layer: Layer) -> float:
    """The separation ``layer``'s pair rows are pruned with in ``controller``: a bi-level
    controller's global layer, BiLevel.global_minimum_m (the largest of its pair minima);
    else the layer's own."""
    delta = scenario.settings.separation_m
    if isinstance(controller, BiLevel) and layer.role is Role.GLOBAL:
        return controller.global_minimum_m(delta)
    return layer.sample_minimum_m(delta)


def layer_size(scenario: Scenario, controller: Controller, layer: Layer) -> ProblemSize | None:
    """The largest problem ``layer`` solves at the start of a run of ``controller``: all
    aircraft together with separation on (and more than one), else the aircraft whose problem
    is largest; None without aircraft or with a period the compiler refuses."""
    aircraft = scenario.aircraft
    if not aircraft or layer.period_ms <= 0 or layer.horizon < 1:
        return None
    bilevel = controller if isinstance(controller, BiLevel) else None
    per_aircraft = (
        _setpoint_rows(bilevel, 1) if bilevel is not None and layer.role is Role.LOCAL else 0
    )
    minimum = pruned_minimum_m(scenario, controller, layer)
    if layer.separation and len(aircraft) > 1:
        return problem_size(scenario, layer, aircraft, per_aircraft * len(aircraft), minimum)
    sizes = [problem_size(scenario, layer, (ac,), per_aircraft, minimum) for ac in aircraft]
    return max(sizes, key=lambda s: (s.seconds, s.memory_bytes))
