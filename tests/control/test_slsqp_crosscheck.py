"""Cross-check of our SQP against scipy's SLSQP on random single-aircraft OCPs.

SLSQP is a test-only reference. Its NLP is written here from CONTROL.md, independently of
atcctl.control.ocp: the variables are the inputs (scaled by their bounds) and one slack per L1
term and step; the states come from atcctl.model.dynamics.rollout and their sensitivities from
its step Jacobians (tested in tests/model). Circles are ‖p − c‖² ≥ R², speed bounds and the L1
slacks are inequality constraints, input bounds are bounds.

The instances are drawn so that the NLP is smooth and feasible: the target lies beyond reach
(the terminal norm never reaches its kink at zero), circles do not overlap each other, the start
is outside every circle, and a constant-input plan that avoids every circle exists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.optimize import minimize

from atcctl.control import sqp
from atcctl.control.ocp import Ocp
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, Weights
from atcctl.units import DEG
from tests.control.conftest import KM, FloatArray, assert_flyable

SEED = 20_240_613
INSTANCES = 12
REL = 1e-5
FEASIBLE_M = 1e-3  # the SQP's stated tolerance (1e-6) in its length unit, km
PER_UNIT = np.array([1.0, 1.0 / DEG])  # the weights apply to m/s² and deg/s


@dataclass(frozen=True)
class L1Term:
    input: int  # 0: α, 1: β
    change: bool
    weight: float


def l1_terms(w: Weights) -> list[L1Term]:
    terms = []
    for c, (w_abs, w_change) in enumerate(((w.accel, w.accel_change), (w.turn, w.turn_change))):
        if w_abs > 0:
            terms.append(L1Term(c, False, w_abs))
        if w_change > 0:
            terms.append(L1Term(c, True, w_change))
    return terms


def reference_cost(ocp: Ocp, inputs: FloatArray) -> float:
    """J of CONTROL.md for one aircraft, from the inputs (N, 2)."""
    states = dynamics.rollout(ocp.x0[0], inputs, ocp.period_s, ocp.method)
    w = ocp.weights
    total = w.destination * float(np.linalg.norm(states[-1, :2] - ocp.targets[0]))
    previous = np.concatenate([ocp.u_prev[:1], inputs[:-1]])
    for t in l1_terms(w):
        values = inputs[:, t.input] - (previous[:, t.input] if t.change else 0.0)
        total += t.weight * PER_UNIT[t.input] * float(np.abs(values).sum())
    return total


def reference_violation(ocp: Ocp, inputs: FloatArray) -> float:
    """The largest violation of speed bounds and circles at states 1..N, m or m/s."""
    states = dynamics.rollout(ocp.x0[0], inputs, ocp.period_s, ocp.method)[1:]
    v = states[:, 2]
    worst = float(np.max(np.maximum(v - ocp.v_max, ocp.v_min - v)))
    for c, r in zip(ocp.centers, ocp.radii, strict=True):
        worst = max(worst, float(np.max(r - np.linalg.norm(states[:, :2] - c, axis=1))))
    return max(worst, 0.0)


class SlsqpNlp:
    """z = (u/s_u flattened (N·2), slacks (terms·N)); the objective scaled to order one."""

    def __init__(self, ocp: Ocp) -> None:
        self.ocp = ocp
        self.n = ocp.horizon
        self.su = np.maximum(np.abs(ocp.u_min), np.abs(ocp.u_max))
        self.terms = l1_terms(ocp.weights)
        self.nu = 2 * self.n
        self.size = self.nu + len(self.terms) * self.n
        self.scale = 1.0 / max(reference_cost(ocp, np.zeros((self.n, 2))), 1.0)
        self._key = b""
        self._states = np.zeros((self.n + 1, 4))
        self._sens = np.zeros((self.n + 1, 4, self.nu))
        # each L1 term's argument as a linear map of the scaled inputs: M z_u + offset
        self.maps: list[tuple[FloatArray, FloatArray]] = []
        for t in self.terms:
            m = np.zeros((self.n, self.nu))
            offset = np.zeros(self.n)
            unit = PER_UNIT[t.input] * self.su[t.input]
            for k in range(self.n):
                m[k, 2 * k + t.input] = unit
                if t.change and k > 0:
                    m[k, 2 * (k - 1) + t.input] = -unit
            if t.change:
                offset[0] = -PER_UNIT[t.input] * ocp.u_prev[0, t.input]
            self.maps.append((m, offset))

    def inputs(self, z: FloatArray) -> FloatArray:
        u: FloatArray = z[: self.nu].reshape(self.n, 2) * self.su
        return u

    def _roll(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = z.tobytes()
        if key != self._key:
            ocp, u = self.ocp, self.inputs(z)
            states = dynamics.rollout(ocp.x0[0], u, ocp.period_s, ocp.method)
            _, a, b = dynamics.step_jacobians(states[:-1], u, ocp.period_s, ocp.method)
            sens = np.zeros((self.n + 1, 4, self.nu))
            for k in range(self.n):
                sens[k + 1] = a[k] @ sens[k]
                sens[k + 1][:, 2 * k : 2 * k + 2] += b[k] * self.su
            self._key, self._states, self._sens = key, states, sens
        return self._states, self._sens

    def slacks(self, z: FloatArray, t: int) -> FloatArray:
        s: FloatArray = z[self.nu + t * self.n : self.nu + (t + 1) * self.n]
        return s

    def objective(self, z: FloatArray) -> float:
        states, _ = self._roll(z)
        w = self.ocp.weights
        total = w.destination * float(np.linalg.norm(states[-1, :2] - self.ocp.targets[0]))
        for t, term in enumerate(self.terms):
            total += term.weight * float(self.slacks(z, t).sum())
        return self.scale * total

    def gradient(self, z: FloatArray) -> FloatArray:
        states, sens = self._roll(z)
        d = states[-1, :2] - self.ocp.targets[0]
        g = np.zeros(self.size)
        g[: self.nu] = self.ocp.weights.destination * (d / np.linalg.norm(d)) @ sens[-1, :2]
        for t, term in enumerate(self.terms):
            g[self.nu + t * self.n : self.nu + (t + 1) * self.n] = term.weight
        return self.scale * g

    def constraints(self, z: FloatArray) -> FloatArray:
        """All ≥ 0: speed bounds (per 10 m/s), circles (relative to R²), slack ≥ ±argument."""
        states, _ = self._roll(z)
        v = states[1:, 2]
        parts = [(self.ocp.v_max - v) / 10.0, (v - self.ocp.v_min) / 10.0]
        for c, r in zip(self.ocp.centers, self.ocp.radii, strict=True):
            parts.append((np.sum((states[1:, :2] - c) ** 2, axis=1) - r * r) / (r * r))
        for t, (m, offset) in enumerate(self.maps):
            value = m @ z[: self.nu] + offset
            parts += [self.slacks(z, t) - value, self.slacks(z, t) + value]
        return np.concatenate(parts)

    def jacobian(self, z: FloatArray) -> FloatArray:
        states, sens = self._roll(z)
        rows = []
        dv = np.zeros((self.n, self.size))
        dv[:, : self.nu] = sens[1:, 2]
        rows += [-dv / 10.0, dv / 10.0]
        for c, r in zip(self.ocp.centers, self.ocp.radii, strict=True):
            jc = np.zeros((self.n, self.size))
            jc[:, : self.nu] = 2.0 * np.einsum("ki,kij->kj", states[1:, :2] - c, sens[1:, :2])
            rows.append(jc / (r * r))
        for t, (m, _) in enumerate(self.maps):
            js = np.zeros((self.n, self.size))
            js[:, self.nu + t * self.n : self.nu + (t + 1) * self.n] = np.eye(self.n)
            jm = np.zeros((self.n, self.size))
            jm[:, : self.nu] = m
            rows += [js - jm, js + jm]
        return np.vstack(rows)

    def solve(self, start: FloatArray) -> FloatArray:
        """SLSQP from the inputs ``start`` (N, 2); the slacks start just above their arguments."""
        z0 = np.zeros(self.size)
        z0[: self.nu] = (start / self.su).ravel()
        for t, (m, offset) in enumerate(self.maps):
            z0[self.nu + t * self.n : self.nu + (t + 1) * self.n] = np.abs(
                m @ z0[: self.nu] + offset
            )
        lower = np.concatenate(
            [np.tile(self.ocp.u_min / self.su, self.n), np.zeros(self.size - self.nu)]
        )
        upper = np.concatenate(
            [np.tile(self.ocp.u_max / self.su, self.n), np.full(self.size - self.nu, np.inf)]
        )
        res = minimize(
            self.objective,
            z0,
            jac=self.gradient,
            method="SLSQP",
            bounds=list(zip(lower, upper, strict=True)),
            constraints=[{"type": "ineq", "fun": self.constraints, "jac": self.jacobian}],
            options={"maxiter": 500, "ftol": 1e-13},
        )
        return np.clip(self.inputs(np.asarray(res.x, dtype=float)), self.ocp.u_min, self.ocp.u_max)


def has_constant_avoiding_plan(ocp: Ocp) -> bool:
    """A feasibility certificate independent of either solver: flying straight, or turning at
    either bound throughout, at constant speed, stays out of every circle."""
    for beta in (0.0, float(ocp.u_max[1]), float(ocp.u_min[1])):
        u = np.tile([0.0, beta], (ocp.horizon, 1))
        if reference_violation(ocp, u) == 0.0:
            return True
    return False


def random_ocp(rng: np.random.Generator) -> Ocp:
    while True:
        horizon = int(rng.integers(4, 11))
        period = float(rng.choice([30.0, 45.0, 60.0]))
        accel = float(rng.uniform(0.05, 0.5))
        turn = float(rng.uniform(0.5, 1.5)) * DEG
        v0 = float(rng.uniform(180.0, 200.0))
        heading = float(rng.uniform(-math.pi, math.pi))
        reach = 200.0 * period * horizon
        bearing = heading + float(rng.uniform(-0.8, 0.8))
        target = (
            reach * float(rng.uniform(1.3, 2.5)) * np.array([math.sin(bearing), math.cos(bearing)])
        )
        along = target / np.linalg.norm(target)
        across = np.array([along[1], -along[0]])
        centers, radii = [], []
        for _ in range(int(rng.integers(1, 3))):
            r = reach * float(rng.uniform(0.05, 0.25))
            centers.append(
                reach * float(rng.uniform(0.3, 0.9)) * along
                + r * float(rng.uniform(-0.9, 0.9)) * across
            )
            radii.append(r)
        kind = int(rng.integers(0, 3))
        if kind == 0:
            weights = Weights(destination=1.0)
        elif kind == 1:
            weights = Weights(
                destination=1.0, accel=float(rng.uniform(1, 50)), turn=float(rng.uniform(1, 50))
            )
        else:
            weights = Weights(
                destination=1.0,
                accel_change=float(rng.uniform(1, 50)),
                turn_change=float(rng.uniform(1, 50)),
                turn=float(rng.uniform(0, 20)),
            )
        u_prev = np.zeros((1, 2))
        if kind == 2:
            u_prev = np.array([[rng.uniform(-accel, accel), rng.uniform(-turn, turn)]])
        ocp = Ocp(
            horizon=horizon,
            period_s=period,
            method=Discretization.EXACT,
            u_min=np.array([-accel, -turn]),
            u_max=np.array([accel, turn]),
            v_min=180.0,
            v_max=200.0,
            weights=weights,
            x0=np.array([[0.0, 0.0, v0, heading]]),
            targets=target[None, :],
            u_prev=u_prev,
            centers=np.array(centers),
            radii=np.array(radii),
        )
        c, rad = ocp.centers, ocp.radii
        start_outside = bool(np.all(np.linalg.norm(c, axis=1) - rad > 1 * KM))
        apart = len(rad) < 2 or float(np.linalg.norm(c[0] - c[1])) > rad[0] + rad[1] + 2 * KM
        if start_outside and apart and has_constant_avoiding_plan(ocp):
            return ocp


@pytest.mark.parametrize("index", range(INSTANCES))
def test_sqp_objective_matches_slsqp_on_random_single_aircraft_ocps(index: int) -> None:
    rng = np.random.default_rng([SEED, index])
    ocp = random_ocp(rng)
    ours = sqp.solve(ocp)

    assert ours.ok and not ours.elastic, ours.status
    assert_flyable(ocp, ours)
    assert ours.objective == pytest.approx(reference_cost(ocp, ours.inputs[0]), rel=1e-12)
    assert reference_violation(ocp, ours.inputs[0]) <= FEASIBLE_M

    nlp = SlsqpNlp(ocp)
    perturbed = np.clip(
        ours.inputs[0] + 0.05 * nlp.su * rng.standard_normal((ocp.horizon, 2)),
        ocp.u_min,
        ocp.u_max,
    )
    candidates = []
    for start in (perturbed, np.zeros((ocp.horizon, 2))):
        u = nlp.solve(start)
        if reference_violation(ocp, u) <= FEASIBLE_M:
            candidates.append(reference_cost(ocp, u))
    assert candidates, "SLSQP found no feasible plan from either start"
    best = min(candidates)

    assert ours.objective <= best * (1 + REL), f"SLSQP found a better optimum: {best}"
    assert ours.objective >= best * (1 - REL), f"SLSQP did not converge: {best}"


def test_the_instances_cover_l1_weights_two_circles_and_several_horizons() -> None:
    ocps = [random_ocp(np.random.default_rng([SEED, i])) for i in range(INSTANCES)]
    assert any(len(o.radii) == 2 for o in ocps) and any(len(o.radii) == 1 for o in ocps)
    assert any(o.weights.accel > 0 for o in ocps)
    assert any(o.weights.turn_change > 0 for o in ocps)
    assert any(o.weights == Weights(destination=1.0) for o in ocps)
    assert len({o.horizon for o in ocps}) >= 3
