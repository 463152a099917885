"""Benchmark of the SQP of one layer's NLP (issue 3, "Done when"): run by hand,

    python benchmarks/sqp.py                       # the full run, a few minutes here
    python benchmarks/sqp.py --quick               # fewer solves per case
    python benchmarks/sqp.py --wind 10 -5          # a plant wind the controller does not know
    python benchmarks/sqp.py --profile "10 ac N=15"  # then cProfile that case's loop

Cases: scenario 4's OCP (examples/scenario4_compute.atc: one aircraft, c = 30 s, the first
forbidden area on its path) at N = 15, 30, 60, centralized OCPs with 2, 10 and 50 aircraft
that converge on the centre of a circle (N = 15, c = 30 s, separation 5 nm, two forbidden areas),
and crossing traffic of 10, 25, 50, 100 and 200 aircraft at one density (the 50's: issue 12;
four solves each, from 100 aircraft the default backend only, IPOPT up to 100). The growth
table at the end fits the time per solve against aircraft × N over the traffic cases
(``--cases`` runs a subset).

Every case is a receding-horizon loop, as a layer runs it: solve, fly the first input for one
period with the exact dynamics (the plant is the model, unless --wind), shift the plan and the
costates one step, solve again. The first solve starts cold (straight flight, the cost's adjoint
as costates); the others are warm. Each installed qpsolvers backend runs its own loop, without
fallback, so that its row measures that backend alone.

When CasADi is importable (the ``bench`` extra), the same NLP is written in CasADi and solved with
IPOPT on the very problems of the default backend's loop, started from the same shifted plan;
the objective difference is reported per case. It prints PASS/FAIL for the issue's targets.
"""

from __future__ import annotations

import os

# Before numpy loads OpenBLAS: on this 2-core machine its threads made small products 10x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import cProfile
import datetime
import importlib
import importlib.metadata
import io
import math
import platform
import pstats
import statistics
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atcctl.control import sqp
from atcctl.control.backends import DEFAULT_BACKEND
from atcctl.control.ocp import LENGTH_SCALE, SPEED_SCALE, STATE_SCALE, Ocp, QpBuilder
from atcctl.control.qp import installed_backends
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, SqpMode, Weights

Array = NDArray[np.float64]

DEG = math.pi / 180.0
KM = 1000.0
NM = 1852.0

# examples/scenario4_compute.atc, layers `accurate`/`rough`: 180..200 m/s, ±0.25 m/s², ±0.25 deg/s,
# W_f = 1e-4, c = 30 s. AC1 starts at (0, 0) km heading 90° at 200 m/s for (1500, 0) km; its path
# first meets area1, centre (200, 30) km, radius 75 km.
PERIOD_S = 30.0
U_MAX = np.array([0.25, 0.25 * DEG])
SPEED_RANGE = (180.0, 200.0)
WEIGHTS = Weights(destination=1e-4)
SCENARIO4_AREA = ((200.0 * KM, 30.0 * KM), 75.0 * KM)

# The centralized cases: forbidden areas near the centre that the converging flows must avoid.
CENTRAL_AREAS = (((40.0 * KM, 25.0 * KM), 20.0 * KM), ((-45.0 * KM, -35.0 * KM), 15.0 * KM))
SEPARATION_M = 5 * NM  # 9260 m
CROSSING_CLEAR_S = 180.0  # crossing(): no conflict of straight flights this early

# Each solve is timed this many times (it is deterministic) and the fastest kept: the machine
# is shared, and the minimum is the estimate least disturbed by other processes. Solves slower
# than REPEAT_BELOW_S run once.
REPEAT = 3
REPEAT_BELOW_S = 0.5

# IPOPT's CasADi NLP is built symbolically, one expression per pair row: beyond this size that
# alone takes minutes, so the largest case runs ours only.
IPOPT_MAX_AIRCRAFT = 100

# The targets on this machine (ms).
TARGET_SINGLE_MEDIAN = 15.0
TARGET_SINGLE_MAX = 50.0
TARGET_RTI = 5.0
TARGET_TEN = 50.0
# issue 12's (traffic scale)
TARGET_TEN_MEDIAN = 30.0
TARGET_TEN_MAX = 80.0
TARGET_FIFTY_MEDIAN = 500.0
TARGET_FIFTY_IPOPT = 0.25  # at most this fraction of IPOPT's median on the same problems
TARGET_SLOPE = 1.3
TARGET_RTI_FRACTION = 0.5  # of the full SQP's median, with RTI_WIND in the plant
RTI_WIND = (10.0, -5.0)  # m/s


@dataclass
class Clock:
    """Which time the figures are: CPU time of the solving thread (the default; IPOPT's is the
    process's), or wall time (--wall). On this shared 2-core machine wall time moved ±40 %
    with the load; CPU time does not count what other processes take."""

    cpu: bool = True

    def total(self, r: sqp.SqpResult) -> float:
        return r.total_cpu_time if self.cpu else r.total_time

    def solve(self, r: sqp.SqpResult) -> float:
        return r.solve_cpu_time if self.cpu else r.solve_time

    def build(self, r: sqp.SqpResult) -> float:
        return r.build_cpu_time if self.cpu else r.build_time


CLOCK = Clock()


# --- the cases ---


@dataclass(frozen=True)
class Case:
    name: str
    ocp: Ocp  # the first solve's problem; the loop moves x0 and u_prev
    solves: int
    single: bool  # one aircraft: compared with IPOPT for the "faster than IPOPT" target


Areas = Sequence[tuple[tuple[float, float], float]]  # (centre, radius), m


def _ocp(x0: Array, targets: Array, horizon: int, areas: Areas, separation_m: float | None) -> Ocp:
    n = x0.shape[0]
    return Ocp(
        horizon=horizon,
        period_s=PERIOD_S,
        method=Discretization.EXACT,
        u_min=-U_MAX,
        u_max=U_MAX.copy(),
        v_min=SPEED_RANGE[0],
        v_max=SPEED_RANGE[1],
        weights=WEIGHTS,
        x0=x0,
        targets=targets,
        u_prev=np.zeros((n, 2)),
        centers=np.array([c for c, _ in areas], dtype=float).reshape(-1, 2),
        radii=np.array([r for _, r in areas], dtype=float),
        separation_m=separation_m,
    )


def scenario4(horizon: int) -> Ocp:
    x0 = np.array([[0.0, 0.0, 200.0, 90.0 * DEG]])
    targets = np.array([[1500.0 * KM, 0.0]])
    return _ocp(x0, targets, horizon, [SCENARIO4_AREA], None)


def converging(n: int, seed: int = 3, horizon: int = 15) -> Ocp:
    """``n`` aircraft on a circle of radius 100..200 km, each flying through the centre toward
    its antipodal point (through an aim point within ±15·max(1, √(n/3)) km of the centre).
    Smaller groups start closer to one radius, so that they reach the centre together and their
    conflicts are real (separation rows active); the 50 keep arriving for ~8 min."""
    rng = np.random.default_rng(seed)
    spread = min(100.0 * KM, 10.0 * KM * n)
    aim_half_width = 15.0 * KM * max(1.0, math.sqrt(n / 3.0))
    centers = np.array([c for c, _ in CENTRAL_AREAS])
    radii = np.array([r for _, r in CENTRAL_AREAS])
    while True:
        bearing = 2 * math.pi * (np.arange(n) + rng.uniform(-0.3, 0.3, n)) / n
        radius = 100.0 * KM + rng.uniform(0.0, spread, n)
        pos = radius[:, None] * np.stack([np.sin(bearing), np.cos(bearing)], axis=1)
        aim = rng.uniform(-aim_half_width, aim_half_width, (n, 2))
        # toward the antipode through the aim point, but 3x as far: a destination within the
        # horizon's reach puts the optimum on the norm's kink, which is another test
        targets = aim + 3.0 * (aim - pos)
        d = targets - pos
        heading = np.arctan2(d[:, 0], d[:, 1])  # clockwise from north
        speed = rng.uniform(185.0, 200.0, n)
        i, j = np.triu_indices(n, 1)
        apart = np.linalg.norm(pos[i] - pos[j], axis=1)
        clear = np.linalg.norm(pos[:, None] - centers, axis=-1) > radii + 5 * KM
        if (apart.size == 0 or apart.min() > 2 * SEPARATION_M) and clear.all():
            break
    x0 = np.column_stack([pos, speed, heading])
    return _ocp(x0, targets, horizon, CENTRAL_AREAS, SEPARATION_M)


def crossing(n: int, seed: int = 3, horizon: int = 15) -> Ocp:
    """``n`` aircraft of random crossing traffic at the 50's density (one per ~1,900 km²): placed
    one at a time, uniformly in the ring 100..R km around the centre (R grows with √n), each at
    least twice the separation from the others and clear of the areas, and flying through an aim
    point within ±15·√(n/3) km of the centre toward a target three times as far. A candidate
    whose straight flight would come within the separation of an aircraft already placed in the
    first CROSSING_CLEAR_S is drawn again: with turns of ±0.25 deg/s such a conflict cannot be
    resolved (two aircraft head-on 18.5 km apart can move 1 km apart before they meet), and the
    solve ends infeasible, in elastic mode and restarts, which measures nothing of the scale.
    converging() draws all positions at once, which for 100 aircraft on its ring never comes
    clear."""
    rng = np.random.default_rng(seed)
    inner = 100.0 * KM
    outer = math.sqrt(n * 1885.0 * KM**2 / math.pi + inner**2)
    aim_half_width = 15.0 * KM * math.sqrt(n / 3.0)
    centers = np.array([c for c, _ in CENTRAL_AREAS])
    radii = np.array([r for _, r in CENTRAL_AREAS])
    pos, vel, targets = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    speeds: list[float] = []
    t = np.linspace(0.0, CROSSING_CLEAR_S, 61)
    while pos.shape[0] < n:
        radius = math.sqrt(rng.uniform(inner**2, outer**2))  # uniform over the ring's area
        bearing = rng.uniform(0.0, 2 * math.pi)
        p = radius * np.array([math.sin(bearing), math.cos(bearing)])
        aim = rng.uniform(-aim_half_width, aim_half_width, 2)
        target = aim + 3.0 * (aim - p)
        speed = float(rng.uniform(185.0, 200.0))
        v = speed * (target - p) / np.linalg.norm(target - p)
        apart = np.linalg.norm(pos - p, axis=1)
        # straight flight: relative position at each t, for every aircraft placed
        rel = (pos - p)[:, None, :] + (vel - v)[:, None, :] * t[None, :, None]
        clear = apart.size == 0 or (
            apart.min() > 2 * SEPARATION_M
            and float(np.linalg.norm(rel, axis=-1).min()) > SEPARATION_M
        )
        if clear and bool(np.all(np.linalg.norm(centers - p, axis=1) > radii + 5 * KM)):
            pos, vel = np.vstack([pos, p]), np.vstack([vel, v])
            targets = np.vstack([targets, target])
            speeds.append(speed)
    heading = np.arctan2(vel[:, 0], vel[:, 1])  # clockwise from north
    x0 = np.column_stack([pos, np.array(speeds), heading])
    return _ocp(x0, targets, horizon, CENTRAL_AREAS, SEPARATION_M)


TRAFFIC = (10, 25, 50, 100, 200)  # crossing() at one density: the growth slope's cases


def cases(quick: bool) -> list[Case]:
    single = 8 if quick else 40
    central = 10 if quick else 25  # the 10 aircraft's conflicts start at the 7th solve
    out = [Case(f"1 ac N={n}", scenario4(n), single, True) for n in (15, 30, 60)]
    out += [Case(f"{n} ac N=15", converging(n), central, False) for n in (2, 10)]
    # a 50-aircraft solve takes a few tenths of a second: a few solves only
    out.append(Case("50 ac N=15", converging(50), 2 if quick else 5, False))
    # issue 12's scale: crossing traffic at one density, so that the conflicts per aircraft
    # stay the same and the slope measures the solver (converging() puts 10 and 50 aircraft
    # on the same ring: five times the density, and the conflicts grow with its square)
    out += [Case(f"{n} ac traffic", crossing(n), 2 if quick else 4, False) for n in TRAFFIC]
    return out


# --- the receding-horizon loop ---


@dataclass
class Loop:
    """One backend's run of one case: every solve's problem, warm start and result."""

    ocps: list[Ocp] = field(default_factory=list)
    guesses: list[Array | None] = field(default_factory=list)
    results: list[sqp.SqpResult] = field(default_factory=list)


def receding(
    ocp: Ocp,
    solves: int,
    options: sqp.SqpOptions,
    wind: tuple[float, float] = (0.0, 0.0),
    repeat: int = 1,
) -> Loop:
    """``solves`` solves of a receding-horizon loop. The plant is the model, plus a constant
    ``wind`` (m/s) that the controller does not know about: without it the shifted plan is
    already optimal, and a warm solve is one QP that confirms it. Each solve is timed up to
    ``repeat`` times; the fastest run is kept."""
    loop = Loop()
    guess: Array | None = None
    costates: Array | None = None
    x, u_prev = ocp.x0, ocp.u_prev
    for _ in range(solves):
        problem = replace(ocp, x0=x, u_prev=u_prev)
        result = sqp.solve(problem, guess, options, costates)
        for _ in range(repeat - 1):
            if CLOCK.total(result) >= REPEAT_BELOW_S:
                break
            again = sqp.solve(problem, guess, options, costates)
            result = again if CLOCK.total(again) < CLOCK.total(result) else result
        loop.ocps.append(problem)
        loop.guesses.append(guess)
        loop.results.append(result)
        u_prev = result.inputs[:, 0]
        x = dynamics.step(x, u_prev, ocp.period_s, ocp.method, wind=wind)
        guess = sqp.shift(result.inputs)
        costates = sqp.shift(result.costates)
    return loop


# --- the same NLP in CasADi, for IPOPT ---


def _casadi() -> ModuleType | None:
    try:
        return importlib.import_module("casadi")
    except ImportError:
        return None


def reachable_pairs(ocp: Ocp) -> set[tuple[int, int, int]]:
    """(i, j, k) of the pairs that can come within the separation at state k: the pruning rule of
    atcctl.control.ocp. Rows outside it cannot be violated, so dropping them keeps the NLP."""
    if ocp.separation_m is None or ocp.n_aircraft < 2:
        return set()
    reach_speed = np.maximum(ocp.x0[:, 2], ocp.v_max)
    t = ocp.period_s * np.arange(1, ocp.horizon + 1)
    i, j = np.triu_indices(ocp.n_aircraft, 1)
    gap = np.linalg.norm(ocp.x0[i, :2] - ocp.x0[j, :2], axis=1) - ocp.separation_m
    pair, k = np.nonzero(gap[:, None] <= (reach_speed[i] + reach_speed[j])[:, None] * t[None, :])
    return {(int(i[p]), int(j[p]), int(s) + 1) for p, s in zip(pair, k, strict=True)}


def _series(ca: ModuleType, theta: Any, order: int) -> tuple[Any, Any]:
    """Re and Im of E_n(iθ) = ∫₀¹ sⁿ e^{iθs} ds by its Taylor series (Horner in θ²), 8 terms
    each. Under the turn bound at c = 30 s |θ| ≤ 0.131, where the first omitted term is below
    1e-27: exact to machine precision, and the closed form's division by β needs no branch."""
    t2 = theta * theta
    re: Any = 0.0
    im: Any = 0.0
    for m in range(7, -1, -1):
        sign = -1.0 if m % 2 else 1.0
        re = re * t2 + sign / (math.factorial(2 * m) * (order + 2 * m + 1))
        im = im * t2 + sign / (math.factorial(2 * m + 1) * (order + 2 * m + 2))
    return re, im * theta


def casadi_step(
    ca: ModuleType, state: Sequence[Any], alpha: Any, beta: Any, h: float
) -> tuple[Any, Any, Any, Any]:
    """The exact zero-order-hold step of atcctl.model.dynamics (q = y + ix,
    Δq = e^{iφ} h (v E₀(iβh) + α h E₁(iβh))), element-wise on CasADi expressions."""
    x, y, v, phi = state
    c0, s0 = _series(ca, beta * h, 0)
    c1, s1 = _series(ca, beta * h, 1)
    a = h * (v * c0 + alpha * h * c1)
    b = h * (v * s0 + alpha * h * s1)
    cos, sin = ca.cos(phi), ca.sin(phi)
    return x + sin * a + cos * b, y + cos * a - sin * b, v + alpha * h, phi + beta * h


class IpoptNlp:
    """One case's NLP in CasADi: multiple shooting with inputs and states as variables, in the
    scaled units of our QP (km, 10 m/s, rad; inputs by their bounds; the cost by
    ``objective_scale``). L1 terms through slacks, circles as ‖p − c‖² ≥ R², separation as
    ‖p_i − p_j‖² ≥ δ², setpoints as ‖p − s‖² ≤ r². Every problem of the case shares the
    structure; x0 and u_prev are parameters."""

    def __init__(self, ca: ModuleType, ocp: Ocp, pairs: set[tuple[int, int, int]]) -> None:
        if ocp.method is not Discretization.EXACT:
            raise ValueError(f"the CasADi NLP has the exact discretization only, not {ocp.method}")
        self.ca = ca
        self.template = ocp
        n, big_n, h = ocp.n_aircraft, ocp.horizon, ocp.period_s
        self.n, self.big_n = n, big_n
        su = ocp.input_scale
        self.su = su
        nn = n * big_n
        w = ocp.weights
        self.terms: list[tuple[int, bool, float, float]] = []
        for c, (w_abs, w_change, unit) in enumerate(
            ((w.accel, w.accel_change, 1.0), (w.turn, w.turn_change, 1.0 / DEG))
        ):
            if not ocp.free[c]:
                continue  # as in QpBuilder: a fixed input's cost is a constant
            if w_abs > 0:
                self.terms.append((c, False, w_abs, unit))
            if w_change > 0:
                self.terms.append((c, True, w_change, unit))

        # variables, aircraft-major within each block: u_α, u_β, then x, y, v, φ of states 1..N
        ua, ub = ca.SX.sym("ua", nn), ca.SX.sym("ub", nn)
        xs = [ca.SX.sym(name, nn) for name in ("px", "py", "v", "phi")]
        slacks = [ca.SX.sym(f"s{t}", nn) for t in range(len(self.terms))]
        p0 = ca.SX.sym("x0", n * 4)  # SI
        pu = ca.SX.sym("u_prev", n * 2)  # SI
        self.n_vars = nn * (6 + len(self.terms))

        alpha, beta = ua * su[0], ub * su[1]
        state = [xs[i] * STATE_SCALE[i] for i in range(4)]  # SI, states 1..N

        def previous(values: Any, first: Any, stride: int) -> Any:
            """States (or inputs) 0..N−1 of each aircraft: ``first[stride·j]``, then its own
            values 1..N−1."""
            parts: list[Any] = []
            for j in range(n):
                parts += [first[stride * j], values[j * big_n : (j + 1) * big_n - 1]]
            return ca.vertcat(*parts)

        prev = [previous(state[i], p0[i:], 4) for i in range(4)]
        nxt = casadi_step(ca, prev, alpha, beta, h)
        g: list[Any] = []
        lbg: list[Array] = []
        ubg: list[Array] = []

        def rows(expr: Any, low: float, high: float) -> None:
            g.append(expr)
            lbg.append(np.full(expr.shape[0], low))
            ubg.append(np.full(expr.shape[0], high))

        for i in range(4):
            rows((state[i] - nxt[i]) / STATE_SCALE[i], 0.0, 0.0)
        px, py = xs[0], xs[1]  # km
        for (cx, cy), r in zip(ocp.centers, ocp.radii, strict=True):
            rows((px - cx / KM) ** 2 + (py - cy / KM) ** 2 - (r / KM) ** 2, 0.0, math.inf)
        if pairs and ocp.separation_m is not None:
            order = sorted(pairs)
            a_idx = [i * big_n + k - 1 for i, _, k in order]
            b_idx = [j * big_n + k - 1 for _, j, k in order]
            dx = px[a_idx] - px[b_idx]
            dy = py[a_idx] - py[b_idx]
            rows(dx**2 + dy**2 - (ocp.separation_m / KM) ** 2, 0.0, math.inf)
        for a, k, (sx, sy), r in zip(
            ocp.sp_aircraft, ocp.sp_step, ocp.sp_center, ocp.sp_radius, strict=True
        ):
            col = int(a) * big_n + int(k) - 1
            rows(
                (r / KM) ** 2 - (px[col] - sx / KM) ** 2 - (py[col] - sy / KM) ** 2,
                0.0,
                math.inf,
            )
        inputs = (alpha, beta)
        for t, (c, is_change, _w, unit) in enumerate(self.terms):
            value = inputs[c]
            if is_change:
                value = value - previous(value, pu[c:], 2)
            rows(slacks[t] - unit * value, 0.0, math.inf)
            rows(slacks[t] + unit * value, 0.0, math.inf)

        obj = ocp.objective_scale
        f: Any = 0.0
        if w.destination > 0:
            last = [j * big_n + big_n - 1 for j in range(n)]
            tx, ty = ocp.targets[:, 0] / KM, ocp.targets[:, 1] / KM
            f += (
                obj
                * w.destination
                * LENGTH_SCALE
                * ca.sum1(ca.sqrt((px[last] - tx) ** 2 + (py[last] - ty) ** 2))
            )
        for t, (_c, _ch, weight, _u) in enumerate(self.terms):
            f += obj * weight * ca.sum1(slacks[t])

        self.lbx, self.ubx = self._bounds()
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        nlp = {
            "x": ca.vertcat(ua, ub, *xs, *slacks),
            "p": ca.vertcat(p0, pu),
            "f": f,
            "g": ca.vertcat(*g),
        }
        options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
        self.solver = ca.nlpsol("ipopt", "ipopt", nlp, options)

    def _bounds(self) -> tuple[Array, Array]:
        ocp, nn = self.template, self.n * self.big_n
        lo = np.full(self.n_vars, -np.inf)
        hi = np.full(self.n_vars, np.inf)
        for c in range(2):
            lo[c * nn : (c + 1) * nn] = ocp.u_min[c] / self.su[c]
            hi[c * nn : (c + 1) * nn] = ocp.u_max[c] / self.su[c]
        if ocp.free[0]:
            lo[4 * nn : 5 * nn] = ocp.v_min / SPEED_SCALE
            hi[4 * nn : 5 * nn] = ocp.v_max / SPEED_SCALE
        lo[6 * nn :] = 0.0
        return lo, hi

    def initial_point(self, ocp: Ocp, inputs: Array) -> Array:
        states = ocp.rollout(inputs)[:, 1:]  # (n, N, 4)
        parts = [(inputs[:, :, c] / self.su[c]).ravel() for c in range(2)]
        parts += [(states[:, :, i] / STATE_SCALE[i]).ravel() for i in range(4)]
        for c, is_change, _w, unit in self.terms:
            value = inputs[:, :, c]
            if is_change:
                value = np.diff(np.concatenate([ocp.u_prev[:, None, c], value], axis=1), axis=1)
            parts.append((unit * np.abs(value)).ravel())
        return np.concatenate(parts)

    def solve(self, ocp: Ocp, guess: Array) -> tuple[Array, float, int, bool]:
        """(inputs (n, N, 2), time s (CLOCK's), IPOPT iterations, success)."""
        x0 = self.initial_point(ocp, ocp.clip(guess))
        p = np.concatenate([ocp.x0.ravel(), ocp.u_prev.ravel()])
        start, start_cpu = time.perf_counter(), time.process_time()
        sol = self.solver(x0=x0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        # the process's CPU time: all of IPOPT's threads, if it has any
        elapsed = time.process_time() - start_cpu if CLOCK.cpu else time.perf_counter() - start
        stats = self.solver.stats()
        z = np.asarray(sol["x"], dtype=float).ravel()
        nn = self.n * self.big_n
        inputs = np.stack(
            [z[c * nn : (c + 1) * nn].reshape(self.n, self.big_n) * self.su[c] for c in range(2)],
            axis=-1,
        )
        return ocp.clip(inputs), elapsed, int(stats["iter_count"]), bool(stats["success"])

    def step_error(self) -> float:
        """Largest |Δ| (m, m/s, rad) between CasADi's step and dynamics.step at random states
        and inputs within the bounds: the two NLPs share the discretization."""
        ca = self.ca
        sym = [ca.SX.sym(name) for name in ("x", "y", "v", "phi", "alpha", "beta")]
        fun = ca.Function(
            "step", sym, list(casadi_step(ca, sym[:4], sym[4], sym[5], self.template.period_s))
        )
        rng = np.random.default_rng(0)
        m = 200
        states = np.column_stack(
            [
                rng.uniform(-5e5, 5e5, m),
                rng.uniform(-5e5, 5e5, m),
                rng.uniform(*SPEED_RANGE, m),
                rng.uniform(-math.pi, math.pi, m),
            ]
        )
        inputs = rng.uniform(-1.0, 1.0, (m, 2)) * U_MAX
        inputs[:5, 1] = 0.0  # straight flight, the closed form's singular point
        ours = dynamics.step(states, inputs, self.template.period_s, Discretization.EXACT)
        theirs = np.column_stack(
            [np.asarray(a, dtype=float).ravel() for a in fun(*states.T, *inputs.T)]
        )
        return float(np.max(np.abs(ours - theirs)))


# --- rows of the table ---


@dataclass(frozen=True)
class Row:
    case: str
    solver: str
    warm_solves: int
    cold_ms: float
    cold_iterations: int
    median_ms: float
    max_ms: float
    iterations: str  # warm median/max
    warm_ms: tuple[float, ...]  # every warm solve
    qp_ms: float  # per QP (nan for IPOPT)
    build_ms: float
    status: str
    extra: str  # max violation, or the objective difference to ours
    # per solve, every solve of the loop (nan for IPOPT): QPs, and the median seconds spent
    # building QPs, in the backend, and in the rest (line search rollouts, merit, KKT residual)
    qps_per_solve: float = math.nan
    split_s: tuple[float, float, float] = (math.nan, math.nan, math.nan)


def _ms(seconds: Sequence[float]) -> tuple[float, float]:
    return 1e3 * statistics.median(seconds), 1e3 * max(seconds)


def _statuses(names: Sequence[str]) -> str:
    return " ".join(f"{name}:{count}" for name, count in sorted(Counter(names).items()))


def ours_row(case: Case, label: str, loop: Loop) -> Row:
    cold, warm = loop.results[0], loop.results[1:] or loop.results
    iterations = [r.iterations for r in warm]
    n_qp = sum(r.iterations for r in loop.results)
    median_ms, max_ms = _ms([CLOCK.total(r) for r in warm])
    violation = max(r.violation for r in warm)
    elastic = sum(r.elastic for r in loop.results)
    notes = f"viol {violation:.0e} m (cold {cold.violation:.0e})"
    if case.ocp.separation_m is not None and case.ocp.n_aircraft > 1:
        i, j = np.triu_indices(case.ocp.n_aircraft, 1)
        closest = min(
            float(np.linalg.norm(r.states[i, 1:, :2] - r.states[j, 1:, :2], axis=-1).min())
            for r in loop.results
        )
        notes += f", min sep {closest / KM:.2f} km"
    return Row(
        case=case.name,
        solver=label,
        warm_solves=len(warm),
        cold_ms=1e3 * CLOCK.total(cold),
        cold_iterations=cold.iterations,
        median_ms=median_ms,
        max_ms=max_ms,
        iterations=f"{statistics.median(iterations):g}/{max(iterations)}",
        warm_ms=tuple(1e3 * CLOCK.total(r) for r in warm),
        qp_ms=1e3 * sum(CLOCK.solve(r) for r in loop.results) / max(n_qp, 1),
        build_ms=1e3 * sum(CLOCK.build(r) for r in loop.results) / max(n_qp, 1),
        status=_statuses([r.status.value for r in loop.results])
        + (f" elastic:{elastic}" if elastic else ""),
        extra=notes,
        qps_per_solve=n_qp / len(loop.results),
        split_s=(
            statistics.median(CLOCK.build(r) for r in loop.results),
            statistics.median(CLOCK.solve(r) for r in loop.results),
            statistics.median(
                CLOCK.total(r) - CLOCK.build(r) - CLOCK.solve(r) for r in loop.results
            ),
        ),
    )


@dataclass(frozen=True)
class IpoptRun:
    row: Row
    relative: list[float]  # (J_ipopt − J_ours) / |J_ours| per solve


def ipopt_row(ca: ModuleType, case: Case, loop: Loop, limit: int, repeat: int) -> IpoptRun:
    pairs: set[tuple[int, int, int]] = set()
    for ocp in loop.ocps:
        pairs |= reachable_pairs(ocp)
    nlp = IpoptNlp(ca, case.ocp, pairs)
    times: list[float] = []
    iterations: list[int] = []
    failures = 0
    relative: list[float] = []
    cold = (0.0, 0)
    for index, (ocp, guess, ours) in enumerate(
        zip(loop.ocps[:limit], loop.guesses, loop.results, strict=False)
    ):
        start_plan = guess if guess is not None else sqp.initial_guess(ocp)
        inputs, elapsed, its, ok = nlp.solve(ocp, start_plan)
        for _ in range(repeat - 1):
            if elapsed >= REPEAT_BELOW_S:
                break
            elapsed = min(elapsed, nlp.solve(ocp, start_plan)[1])
        objective = ocp.cost(inputs, ocp.rollout(inputs))
        relative.append((objective - ours.objective) / max(abs(ours.objective), 1e-12))
        failures += not ok
        if index == 0:
            cold = (elapsed, its)
        else:
            times.append(elapsed)
            iterations.append(its)
    if not times:
        times, iterations = [cold[0]], [cold[1]]
    median_ms, max_ms = _ms(times)
    worst = max(relative, key=abs)
    row = Row(
        case=case.name,
        solver="ipopt",
        warm_solves=len(times),
        cold_ms=1e3 * cold[0],
        cold_iterations=cold[1],
        median_ms=median_ms,
        max_ms=max_ms,
        iterations=f"{statistics.median(iterations):g}/{max(iterations)}",
        warm_ms=tuple(1e3 * t for t in times),
        qp_ms=math.nan,
        build_ms=math.nan,
        status=f"ok:{len(relative) - failures}" + (f" failed:{failures}" if failures else ""),
        extra=f"ΔJ/J med {statistics.median(np.abs(relative)):.0e} worst {worst:+.0e}",
    )
    return IpoptRun(row, relative)


def _split(split_s: tuple[float, float, float]) -> str:
    """The median solve's time split build/backend/rest, in percent of their sum."""
    total = sum(split_s)
    if math.isnan(total) or total <= 0:
        return "-"
    return "/".join(f"{100 * part / total:.0f}" for part in split_s)


def print_table(rows: Sequence[Row]) -> None:
    head = (
        "case",
        "solver",
        "warm",
        "cold ms",
        "cold it",
        "median ms",
        "max ms",
        "it med/max",
        "ms/QP",
        "build ms/QP",
        "build/QP/rest %",
        "status",
        "notes",
    )
    body = [
        (
            r.case,
            r.solver,
            str(r.warm_solves),
            f"{r.cold_ms:.1f}",
            str(r.cold_iterations),
            f"{r.median_ms:.1f}",
            f"{r.max_ms:.1f}",
            r.iterations,
            "-" if math.isnan(r.qp_ms) else f"{r.qp_ms:.2f}",
            "-" if math.isnan(r.build_ms) else f"{r.build_ms:.2f}",
            _split(r.split_s),
            r.status,
            r.extra,
        )
        for r in rows
    ]
    widths = [max(len(line[c]) for line in [head, *body]) for c in range(len(head))]
    numeric = {2, 3, 4, 5, 6, 8, 9, 10}

    def fmt(line: Sequence[str]) -> str:
        cells = [
            cell.rjust(w) if c in numeric else cell.ljust(w)
            for c, (cell, w) in enumerate(zip(line, widths, strict=True))
        ]
        return "  ".join(cells).rstrip()

    print(fmt(head))
    print("  ".join("-" * w for w in widths))
    previous = None
    for line in body:
        if previous is not None and line[0] != previous:
            print()
        previous = line[0]
        print(fmt(line))


# --- the run ---


def header(ca: ModuleType | None, wind: tuple[float, float], repeat: int) -> None:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    packages = ["atcctl", "numpy", "scipy", "qpsolvers", "piqp", "clarabel", "casadi"]
    versions = []
    for name in packages:
        try:
            versions.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name} -")
    print(f"atcctl SQP benchmark  {datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}")
    print(
        f"machine: {platform.node()}, nproc {os.cpu_count()} "
        f"(usable {len(os.sched_getaffinity(0))}), {cpu}, {platform.system()} {platform.release()}"
    )
    print(f"python {platform.python_version()}; " + ", ".join(versions))
    print(
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"qpsolvers backends installed: {', '.join(installed_backends())} "
        f"(default {DEFAULT_BACKEND}); IPOPT: {'via CasADi' if ca else 'not run (no casadi)'}; "
        f"plant wind {wind[0]:g}, {wind[1]:g} m/s"
    )
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(
        f"load average {load} at the start; each solve timed {repeat}x (< {REPEAT_BELOW_S:g} s), "
        "the fastest kept"
    )


def describe(case: Case) -> str:
    """The case and the size of its first QP (at the straight-flight guess)."""
    ocp = case.ocp
    guess = sqp.initial_guess(ocp)
    states = ocp.rollout(guess)
    qp = QpBuilder(ocp).build(guess, states, ocp.adjoint_costates(guess, states), None)
    separation = f", separation {ocp.separation_m:.0f} m" if ocp.separation_m else ""
    return (
        f"  {case.name}: {case.solves} solves, {ocp.radii.size} area(s){separation}; first QP "
        f"{qp.q.size} vars, {qp.b.size} eq, {qp.h.size} ineq rows"
    )


@dataclass
class Measured:
    rows: list[Row] = field(default_factory=list)
    median: dict[tuple[str, str], float] = field(default_factory=dict)  # (case, solver): ms
    max: dict[tuple[str, str], float] = field(default_factory=dict)
    warm: dict[tuple[str, str], tuple[float, ...]] = field(default_factory=dict)
    relative: list[float] = field(default_factory=list)  # IPOPT's ΔJ/J, every case

    def add(self, row: Row) -> None:
        self.rows.append(row)
        self.median[row.case, row.solver] = row.median_ms
        self.max[row.case, row.solver] = row.max_ms
        self.warm[row.case, row.solver] = row.warm_ms


def measure(
    all_cases: Sequence[Case],
    backends: Sequence[str],
    ca: ModuleType | None,
    wind: tuple[float, float],
    repeat: int,
) -> Measured:
    out = Measured()
    primary = backends[0]
    started = time.perf_counter()
    for case in all_cases:
        # from 100 aircraft the default backend only: a QP there takes seconds to a minute
        chosen = backends if case.ocp.n_aircraft < 100 else backends[:1]
        loops = {
            b: receding(case.ocp, case.solves, sqp.SqpOptions(qp=b, fallback=None), wind, repeat)
            for b in chosen
        }
        for backend, loop in loops.items():
            out.add(ours_row(case, backend, loop))
        if case.name == "1 ac N=60":
            for backend in backends:
                options = sqp.SqpOptions(mode=SqpMode.RTI, qp=backend, fallback=None)
                loop = receding(case.ocp, case.solves, options, wind, repeat)
                out.add(ours_row(case, f"{backend} RTI", loop))
            # RTI's case is a plant the model does not know: without one the warm full SQP
            # needs one QP too, and the two cost the same
            disturbed = wind if wind != (0.0, 0.0) else RTI_WIND
            for mode, label in ((SqpMode.FULL, "full"), (SqpMode.RTI, "RTI")):
                options = sqp.SqpOptions(mode=mode, qp=primary, fallback=None)
                loop = receding(case.ocp, case.solves, options, disturbed, repeat)
                out.add(ours_row(case, f"{primary} {label}, wind", loop))
        if ca is not None:
            limit = case.solves if case.ocp.n_aircraft < 50 else min(case.solves, 3)
            if case.ocp.n_aircraft <= IPOPT_MAX_AIRCRAFT:
                run = ipopt_row(ca, case, loops[backends[0]], limit, repeat)
                out.add(run.row)
                out.relative += run.relative
        sys.stdout.flush()
        # the table prints at the end; a long run that is stopped keeps these figures
        figures = "; ".join(
            f"{r.solver} median {r.median_ms:.0f} ms, cold {r.cold_ms:.0f} ms"
            + ("" if math.isnan(r.qps_per_solve) else f", {r.qps_per_solve:.1f} QPs/solve")
            for r in out.rows
            if r.case == case.name
        )
        print(
            f"  {case.name} done ({time.perf_counter() - started:.0f} s): {figures}",
            file=sys.stderr,
        )
    return out


Target = tuple[str, bool | None, str]  # what, passed (None: not measured), the figure


def targets(m: Measured, all_cases: Sequence[Case], primary: str) -> list[Target]:
    """The issue's targets, on the primary backend (the default unless --backends says)."""
    single = ("1 ac N=60", primary)
    rti = ("1 ac N=60", f"{primary} RTI")
    out: list[Target] = [
        (
            f"1 ac N=60 warm median ≤ {TARGET_SINGLE_MEDIAN:g} ms",
            m.median.get(single, math.inf) <= TARGET_SINGLE_MEDIAN,
            f"{m.median.get(single, math.nan):.1f} ms",
        ),
        (
            f"1 ac N=60 warm max ≤ {TARGET_SINGLE_MAX:g} ms",
            m.max.get(single, math.inf) <= TARGET_SINGLE_MAX,
            f"{m.max.get(single, math.nan):.1f} ms",
        ),
        (
            f"1 ac N=60 RTI median ≤ {TARGET_RTI:g} ms",
            m.median.get(rti, math.inf) <= TARGET_RTI,
            f"{m.median.get(rti, math.nan):.1f} ms",
        ),
    ]
    for case in all_cases:
        if not case.single:
            continue
        ours = m.median.get((case.name, primary), math.inf)
        theirs = m.median.get((case.name, "ipopt"))
        out.append(
            (
                f"{case.name} faster than IPOPT (warm medians)",
                None if theirs is None else ours < theirs,
                "no IPOPT" if theirs is None else f"{ours:.1f} vs {theirs:.1f} ms",
            )
        )
    ten = ("10 ac N=15", primary)
    over = sum(t > TARGET_TEN for t in m.warm.get(ten, ()))
    out.append(
        (
            f"10 ac centralized ≤ {TARGET_TEN:g} ms per solve (warm median)",
            m.median.get(ten, math.inf) <= TARGET_TEN,
            f"{m.median.get(ten, math.nan):.1f} ms (max {m.max.get(ten, math.nan):.1f} ms; "
            f"{over} of {len(m.warm.get(ten, ()))} solves over)",
        )
    )
    return out


def targets_traffic(m: Measured, growth: float, primary: str) -> list[Target]:
    """Issue 12's targets, on the primary backend."""
    ten, fifty = ("10 ac N=15", primary), ("50 ac N=15", primary)
    full, rti = ("1 ac N=60", f"{primary} full, wind"), ("1 ac N=60", f"{primary} RTI, wind")
    ipopt = m.median.get(("50 ac N=15", "ipopt"))
    ours = [r for r in m.rows if r.solver != "ipopt"]
    stalled = [r.case + " " + r.solver for r in ours if "stalled" in r.status]
    ran = {r.case for r in ours}
    out: list[Target] = [
        (
            f"10 ac N=15 warm median ≤ {TARGET_TEN_MEDIAN:g} ms",
            None if ten not in m.median else m.median[ten] <= TARGET_TEN_MEDIAN,
            f"{m.median.get(ten, math.nan):.1f} ms",
        ),
        (
            f"10 ac N=15 warm max ≤ {TARGET_TEN_MAX:g} ms",
            None if ten not in m.max else m.max[ten] <= TARGET_TEN_MAX,
            f"{m.max.get(ten, math.nan):.1f} ms",
        ),
        (
            f"50 ac N=15 warm median ≤ {TARGET_FIFTY_MEDIAN:g} ms",
            None if fifty not in m.median else m.median[fifty] <= TARGET_FIFTY_MEDIAN,
            f"{m.median.get(fifty, math.nan):.0f} ms",
        ),
        (
            f"50 ac N=15 ≤ {TARGET_FIFTY_IPOPT:g}× IPOPT's median",
            None
            if ipopt is None or fifty not in m.median
            else m.median[fifty] <= TARGET_FIFTY_IPOPT * ipopt,
            "no IPOPT" if ipopt is None else f"{m.median.get(fifty, math.nan) / ipopt:.2f}×",
        ),
        (
            "100 and 200 aircraft cases ran",
            {"100 ac traffic", "200 ac traffic"} <= ran,
            ", ".join(sorted(c for c in ran if c.startswith(("100 ", "200 ")))) or "not run",
        ),
        (
            f"growth slope ≤ {TARGET_SLOPE:g}",
            None if math.isnan(growth) else growth <= TARGET_SLOPE,
            f"{growth:.2f}",
        ),
        ("no 'stalled' in any case", not stalled, ", ".join(stalled) or "none"),
        (
            f"RTI ≤ {TARGET_RTI_FRACTION:g}× the full SQP (1 ac N=60, wind, medians)",
            None
            if rti not in m.median or full not in m.median
            else m.median[rti] <= TARGET_RTI_FRACTION * m.median[full],
            f"{m.median.get(rti, math.nan):.1f} vs {m.median.get(full, math.nan):.1f} ms",
        ),
    ]
    return out


def slope(x: Sequence[float], y: Sequence[float]) -> float:
    """The least-squares slope of log y against log x (nan for fewer than two points)."""
    if len(x) < 2:
        return math.nan
    fit = np.polyfit(np.log(np.asarray(x, dtype=float)), np.log(np.asarray(y, dtype=float)), 1)
    return float(fit[0])


def print_growth(m: Measured, all_cases: Sequence[Case], primary: str) -> float:
    """Issue 12: time per solve against aircraft × horizon over the centralized cases with
    separation, and the fitted growth slopes (log-log least squares; 1 is linear): over the
    traffic cases (one density), returned, and over the converging ones (for comparison)."""
    points = [
        (case, row)
        for case in all_cases
        for row in m.rows
        if row.case == case.name
        and row.solver == primary
        and case.ocp.separation_m is not None
        and case.ocp.n_aircraft > 1
    ]
    if not points:
        return math.nan
    print(f"\ngrowth with aircraft × N (separation cases, {primary}; warm medians):")
    print("  case            n×N   ms/solve   QPs/solve     ms/QP  build/QP/rest ms per solve")
    for case, row in points:
        size = case.ocp.n_aircraft * case.ocp.horizon
        build, backend, rest = (1e3 * t for t in row.split_s)
        print(
            f"  {case.name:14s} {size:5d} {row.median_ms:10.1f} {row.qps_per_solve:11.1f} "
            f"{row.qp_ms:9.1f}  {build:.0f}/{backend:.0f}/{rest:.0f}"
        )

    def fitted(chosen: Sequence[tuple[Case, Row]], of: str) -> float:
        sizes = [float(c.ocp.n_aircraft * c.ocp.horizon) for c, _ in chosen]
        return slope(sizes, [getattr(r, of) for _, r in chosen])

    traffic = [(c, r) for c, r in points if c.name.endswith(" traffic")]
    converging_ = [(c, r) for c, r in points if not c.name.endswith(" traffic")]
    per_solve = fitted(traffic, "median_ms")
    print(
        f"  slope of time per solve at one density ({len(traffic)} traffic cases, issue 12's "
        f"target ≤ {TARGET_SLOPE:g}): {per_solve:.2f}; of time per QP: "
        f"{fitted(traffic, 'qp_ms'):.2f}\n"
        f"  over the converging cases (the density grows with n): "
        f"{fitted(converging_, 'median_ms'):.2f} per solve, {fitted(converging_, 'qp_ms'):.2f} "
        "per QP"
    )
    return per_solve


def profile_loop(case: Case, options: sqp.SqpOptions, wind: tuple[float, float]) -> None:
    profiler = cProfile.Profile()
    profiler.enable()
    receding(case.ocp, case.solves, options, wind)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(30)
    print(f"\ncProfile of {case.name}, {options.mode.value}, {case.solves} solves ({options.qp}):")
    print(out.getvalue())


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Benchmark of atcctl's SQP (issue 3).")
    parser.add_argument("--quick", action="store_true", help="fewer solves per case")
    parser.add_argument("--backends", nargs="+", help="qpsolvers backends (default: installed)")
    parser.add_argument(
        "--repeat",
        type=int,
        default=REPEAT,
        help=f"time each solve this many times, keep the fastest (default {REPEAT})",
    )
    parser.add_argument("--no-ipopt", action="store_true", help="skip the CasADi/IPOPT rows")
    parser.add_argument(
        "--wall", action="store_true", help="wall time instead of CPU time (the default)"
    )
    parser.add_argument(
        "--cases", nargs="+", metavar="CASE", help="run only these cases, e.g. '50 ac N=15'"
    )
    parser.add_argument(
        "--wind",
        nargs=2,
        type=float,
        default=(0.0, 0.0),
        metavar=("WX", "WY"),
        help="a wind (m/s) in the plant that the controller does not know (default 0 0)",
    )
    parser.add_argument(
        "--profile",
        nargs="+",
        default=[],
        metavar="CASE",
        help="cProfile these cases' loops on the primary backend afterwards, e.g. '10 ac N=15'",
    )
    args = parser.parse_args(argv)
    CLOCK.cpu = not args.wall
    wind = (float(args.wind[0]), float(args.wind[1]))
    ca = None if args.no_ipopt else _casadi()
    # the default first: its loop gives IPOPT its problems and the targets their figures
    backends = sorted(args.backends or installed_backends(), key=lambda b: b != DEFAULT_BACKEND)
    primary = backends[0]
    all_cases = cases(args.quick)
    by_name = {c.name: c for c in all_cases}
    for name in args.cases or []:
        if name not in by_name:
            parser.error(f"--cases: no case {name!r}; cases: {', '.join(by_name)}")
    if args.cases:
        all_cases = [c for c in all_cases if c.name in args.cases]
    for name in args.profile:
        if name not in by_name:
            parser.error(f"--profile: no case {name!r}; cases: {', '.join(by_name)}")

    header(ca, wind, args.repeat)
    print("cases:")
    for case in all_cases:
        print(describe(case))
    print(
        f"times: {'CPU time of the solving thread' if CLOCK.cpu else 'wall time'} of sqp.solve "
        "(QP assembly, backend, line search); 'warm' is the "
        "number of warm solves,\nmedian/max over them; ms/QP = solve_time / iterations (the "
        "backend through qpsolvers), build the assembly."
    )
    if ca is not None:
        error = IpoptNlp(ca, scenario4(2), set()).step_error()
        print(f"CasADi's step against dynamics.step (exact ZOH): max |Δ| {error:.1e} (m, m/s, rad)")
    print()
    sys.stdout.flush()

    started = time.perf_counter()
    measured = measure(all_cases, backends, ca, wind, args.repeat)
    print_table(measured.rows)
    print(
        "\nviol: the largest constraint violation of the warm (cold) plans, m or m/s; min sep: "
        "the closest predicted pair.\nΔJ/J = (J_ipopt − J_ours) / J_ours on the same problem "
        "(< 0: IPOPT found a lower cost). IPOPT: default\noptions (tol 1e-8, MUMPS), started "
        f"from the plan our ({primary}) loop was started from; its time is the nlpsol call."
    )
    if measured.relative:
        worst = max(measured.relative, key=abs)
        print(f"largest |ΔJ/J| against IPOPT, all cases: {worst:+.1e}")

    print(f"\ntargets (issue 3; {primary}):")
    results = targets(measured, all_cases, primary)
    width = max(len(name) for name, _, _ in results)
    for name, ok, value in results:
        verdict = "SKIP" if ok is None else ("PASS" if ok else "FAIL")
        print(f"  {verdict}  {name.ljust(width)}  {value}")
    growth = print_growth(measured, all_cases, primary)
    print(f"\ntargets (issue 12; {primary}):")
    for name, ok, value in targets_traffic(measured, growth, primary):
        verdict = "SKIP" if ok is None else ("PASS" if ok else "FAIL")
        print(f"  {verdict}  {name.ljust(width)}  {value}")
    print(f"\nwall time {time.perf_counter() - started:.0f} s")

    for name in args.profile:
        profile_loop(by_name[name], sqp.SqpOptions(qp=primary, fallback=None), wind)
    return 0


if __name__ == "__main__":
    sys.exit(main())
