"""One layer's optimal-control problem (docs/control.md, "One layer = one MPC"): its data, its
exact cost and its constraint violations on a rolled-out plan.

Decision variables: the inputs ``U`` (n aircraft, N steps, 2) of every aircraft the layer controls;
the states follow by rollout. Cost, per aircraft j:

    J = W_f ‖p_j(N) − target_j‖ + W_α1 Σ|Δα| + W_β1 Σ|Δβ| + W_α2 Σ|α| + W_β2 Σ|β|

(turn rates in deg/s, as the thesis's weights are), subject to input bounds, speed bounds, the
forbidden circles, pairwise separation (when the layer has it) and setpoint circles at given steps.
The QP that linearizes it at an iterate is built in transcription.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from atcctl.control.ocp.geometry import closest_approach
from atcctl.control.ocp.scales import DEG, LENGTH_SCALE, SPEED_SCALE, Array, IntArray
from atcctl.model import dynamics
from atcctl.model.scenario import Discretization, Weights

MIN_TERMINAL_DISTANCE = 1.0  # m: below it the norm's Hessian is capped (the cost stays exact)


def input_changes(u_prev: Array, inputs: Array) -> Array:
    """Δu (n, N, 2): each step's input minus the one before it, the first against ``u_prev``
    (eq. 6's α_{-1}, β_{-1})."""
    changes: Array = np.diff(np.concatenate([u_prev[:, None, :], inputs], axis=1), axis=1)
    return changes


@dataclass(frozen=True)
class Ocp:
    """The data of one solve. Arrays are SI; ``x0`` (n, 4), ``targets`` (n, 2)."""

    horizon: int
    period_s: float
    method: Discretization
    u_min: Array  # (2,) α [m/s²], β [rad/s]
    u_max: Array
    v_min: float
    v_max: float
    weights: Weights
    x0: Array
    targets: Array
    u_prev: Array  # (n, 2): the inputs applied in the previous period (eq. 6's α_{-1}, β_{-1})
    centers: Array = field(default_factory=lambda: np.zeros((0, 2)))  # (m, 2)
    radii: Array = field(default_factory=lambda: np.zeros(0))  # (m,)
    separation_m: float | None = None
    # (pairs in np.triu_indices order, N): each pair's minimum at state k (1..N), at most
    # separation_m, which then bounds them for the screening (sparsity.prune, near_pairs);
    # None: separation_m for every pair (pair_minima)
    pair_minimum_m: Array | None = None
    # setpoint circles: the plan of aircraft sp_aircraft[i] at state index sp_step[i] (1..N)
    sp_aircraft: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sp_step: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sp_center: Array = field(default_factory=lambda: np.zeros((0, 2)))
    sp_radius: Array = field(default_factory=lambda: np.zeros(0))
    # the state index (1..N) whose distance to the target is the terminal cost, per aircraft;
    # None: N. Near the destination a fixed-speed aircraft would otherwise circle so as to meet
    # the target exactly at the horizon's end, and never arrive (see terminal_steps_for).
    target_step: IntArray | None = None
    # True: the separation also holds at each interval's closest point of approach on the
    # predicted paths, not only at the samples (layer setting `closest_approach on`)
    closest_approach: bool = False

    def __post_init__(self) -> None:
        n = self.x0.shape[0]
        if self.x0.shape != (n, 4) or self.targets.shape != (n, 2) or self.u_prev.shape != (n, 2):
            raise ValueError(
                f"expected x0 (n, 4), targets (n, 2), u_prev (n, 2); found {self.x0.shape}, "
                f"{self.targets.shape}, {self.u_prev.shape}"
            )
        if self.horizon < 1 or self.period_s <= 0:
            raise ValueError(
                f"expected horizon ≥ 1 and period > 0, found {self.horizon}, {self.period_s}"
            )
        if self.target_step is not None and (
            self.target_step.shape != (n,)
            or np.any(self.target_step < 1)
            or np.any(self.target_step > self.horizon)
        ):
            raise ValueError(
                f"expected target_step (n,) in 1..{self.horizon}, found {self.target_step}"
            )
        shapes = {
            "u_min": (self.u_min.shape, (2,)),
            "u_max": (self.u_max.shape, (2,)),
            "centers": (self.centers.shape, (self.radii.shape[0], 2)),
            "radii": (self.radii.shape, (self.centers.shape[0],)),
            "sp_step": (self.sp_step.shape, self.sp_aircraft.shape),
            "sp_center": (self.sp_center.shape, (self.sp_aircraft.shape[0], 2)),
            "sp_radius": (self.sp_radius.shape, self.sp_aircraft.shape),
        }
        for name, (found, expected) in shapes.items():
            if found != expected:
                raise ValueError(f"expected {name} of shape {expected}, found {found}")
        if self.sp_aircraft.size and (self.sp_aircraft.min() < 0 or self.sp_aircraft.max() >= n):
            raise ValueError(
                f"setpoint aircraft indices must lie in 0..{n - 1}, found {self.sp_aircraft}"
            )
        if np.any(self.sp_step < 1) or np.any(self.sp_step > self.horizon):
            raise ValueError(f"setpoint steps must lie in 1..{self.horizon}, found {self.sp_step}")
        if self.pair_minimum_m is not None:
            expected = (n * (n - 1) // 2, self.horizon)
            if self.separation_m is None or self.pair_minimum_m.shape != expected:
                raise ValueError(
                    f"expected pair_minimum_m of shape {expected} with separation_m, found "
                    f"{self.pair_minimum_m.shape} with separation_m {self.separation_m}"
                )
            if np.any(self.pair_minimum_m > self.separation_m):
                raise ValueError(
                    f"expected pair minima at most separation_m ({self.separation_m} m), found "
                    f"up to {self.pair_minimum_m.max()} m"
                )

    def subset(self, aircraft: IntArray) -> Ocp:
        """The problem of these aircraft alone (indices into this one, in this order): their
        states, targets, setpoints and pair minima; the circles and the separation unchanged."""
        renumber = np.full(self.n_aircraft, -1, dtype=np.int64)
        renumber[aircraft] = np.arange(aircraft.size, dtype=np.int64)
        sp = renumber[self.sp_aircraft] >= 0
        pair_minimum = self.pair_minimum_m
        if pair_minimum is not None:
            a, b = np.triu_indices(aircraft.size, 1)
            lo, hi = np.minimum(aircraft[a], aircraft[b]), np.maximum(aircraft[a], aircraft[b])
            pair_minimum = pair_minimum[pair_index(self.n_aircraft, lo, hi)]
        return replace(
            self,
            pair_minimum_m=pair_minimum,
            x0=self.x0[aircraft],
            targets=self.targets[aircraft],
            u_prev=self.u_prev[aircraft],
            target_step=None if self.target_step is None else self.target_step[aircraft],
            sp_aircraft=renumber[self.sp_aircraft[sp]],
            sp_step=self.sp_step[sp],
            sp_center=self.sp_center[sp],
            sp_radius=self.sp_radius[sp],
        )

    @property
    def terminal(self) -> IntArray:
        """(n,) state index of each aircraft's terminal cost."""
        if self.target_step is None:
            return np.full(self.n_aircraft, self.horizon, dtype=np.int64)
        return self.target_step

    @property
    def n_aircraft(self) -> int:
        return int(self.x0.shape[0])

    @property
    def free(self) -> NDArray[np.bool_]:
        """Which inputs are decision variables (a range with low == high fixes the input)."""
        return np.asarray(self.u_max > self.u_min)

    @property
    def input_scale(self) -> Array:
        return np.maximum(np.maximum(np.abs(self.u_min), np.abs(self.u_max)), [1e-3, 1e-4])

    @property
    def objective_scale(self) -> float:
        """Divides the cost so that its gradient is of order one in the scaled variables."""
        w = self.weights
        s = self.input_scale
        size = (
            w.destination * LENGTH_SCALE
            + (w.accel + w.accel_change) * s[0]
            + (w.turn + w.turn_change) * s[1] / DEG
        )
        return 1.0 / size if size > 0 else 1.0

    def clip(self, inputs: Array) -> Array:
        return np.clip(inputs, self.u_min, self.u_max)

    def rollout(self, inputs: Array) -> Array:
        return dynamics.rollout(self.x0, inputs, self.period_s, self.method)

    def cost(self, inputs: Array, states: Array) -> float:
        """The exact cost J (unscaled)."""
        w = self.weights
        end = states[np.arange(self.n_aircraft), self.terminal, :2]
        terminal = np.linalg.norm(end - self.targets, axis=1)
        total = w.destination * float(terminal.sum())
        per_unit = np.array([1.0, 1.0 / DEG])  # weights apply to m/s² and deg/s
        change = input_changes(self.u_prev, inputs)
        abs_sum = (np.abs(inputs) * per_unit).sum(axis=(0, 1))
        change_sum = (np.abs(change) * per_unit).sum(axis=(0, 1))
        total += w.accel * abs_sum[0] + w.turn * abs_sum[1]
        total += w.accel_change * change_sum[0] + w.turn_change * change_sum[1]
        return float(total)

    def violation_terms(self, states: Array) -> dict[str, Array]:
        """Every constraint's violation (≥ 0) on a rolled-out plan, in m (geometry) and m/s."""
        out: dict[str, Array] = {}
        p = states[:, 1:, :2]
        if self.free[0]:
            v = states[:, 1:, 2]
            out["speed"] = np.maximum(0.0, np.maximum(v - self.v_max, self.v_min - v))
        if self.radii.size:
            d = np.linalg.norm(p[:, :, None, :] - self.centers, axis=-1)
            out["forbidden"] = np.maximum(0.0, self.radii - d)
        if self.separation_m is not None and self.n_aircraft > 1:
            out["separation"] = np.maximum(0.0, self.pair_minima - self.pair_distances(states))
        if self.sp_step.size:
            q = states[self.sp_aircraft, self.sp_step, :2]
            out["setpoints"] = np.maximum(
                0.0, np.linalg.norm(q - self.sp_center, axis=1) - self.sp_radius
            )
        return out

    @property
    def pair_minima(self) -> float | Array:
        """The separation each pair keeps at each state k (1..N): ``pair_minimum_m`` (pairs, N),
        or the scalar ``separation_m`` for all."""
        assert self.separation_m is not None
        return self.separation_m if self.pair_minimum_m is None else self.pair_minimum_m

    def pair_distances(self, states: Array) -> Array:
        """(pairs in np.triu_indices order, N): each pair's distance at state k (1..N), or with
        `closest_approach` on, the smaller of that and its closest approach in the interval
        before (where it can be below δ: see _closest_approaches)."""
        i, j = np.triu_indices(self.n_aircraft, 1)
        p = states[:, 1:, :2]
        d: Array = np.linalg.norm(p[i] - p[j], axis=-1)
        if self.closest_approach and self.separation_m is not None:
            d = np.minimum(d, self._closest_approaches(states, i, j))
        return d

    def interval_inputs(self, states: Array) -> Array:
        """The held inputs (n, N, 2) that connect a rolled-out plan's samples."""
        return np.diff(states[:, :, 2:], axis=1) / self.period_s

    def _closest_approaches(self, states: Array, i: IntArray, j: IntArray) -> Array:
        """(pairs, N): each interval's closest approach of each pair on the predicted paths;
        +inf where it cannot be below δ (both ends farther than δ plus the distance the pair
        can close in half a period), and in the first interval of a pair that starts within δ
        (nothing can help that)."""
        assert self.separation_m is not None
        gap = np.linalg.norm(states[i, :, :2] - states[j, :, :2], axis=-1)  # (pairs, N+1)
        reach = (states[i, :, 2] + states[j, :, 2]).max(axis=1) * self.period_s / 2
        near = np.minimum(gap[:, :-1], gap[:, 1:]) < self.separation_m + reach[:, None]
        near[:, 0] &= gap[:, 0] >= self.separation_m
        out = np.full(near.shape, np.inf)
        if near.any():
            pair, k = np.nonzero(near)
            held = self.interval_inputs(states)
            _, d = closest_approach(
                states[i[pair], k],
                held[i[pair], k],
                states[j[pair], k],
                held[j[pair], k],
                self.period_s,
                self.method,
            )
            out[pair, k] = d
        return out

    def violation(self, states: Array) -> float:
        """The largest violation of a rolled-out plan, SI (m or m/s)."""
        terms = self.violation_terms(states)
        return max((float(t.max()) for t in terms.values() if t.size), default=0.0)

    def scaled_violation_sum(self, states: Array) -> float:
        """The ℓ1 violation in the QP's row units (km, 10 m/s): the merit function's penalty."""
        total = 0.0
        for name, t in self.violation_terms(states).items():
            total += float(t.sum()) / (SPEED_SCALE if name == "speed" else LENGTH_SCALE)
        return total

    def adjoint_costates(self, inputs: Array, states: Array) -> Array:
        """Costates of the scaled cost alone (n, N, 4): the first iterate's Hessian weights,
        before any QP has given multipliers."""
        n, big_n = self.n_aircraft, self.horizon
        _, a, _ = dynamics.step_jacobians(states[:, :-1], inputs, self.period_s, self.method)
        lam = np.zeros((n, big_n, 4))
        rows = np.arange(n)
        ends = self.terminal
        d = states[rows, ends, :2] - self.targets
        norm = np.maximum(np.linalg.norm(d, axis=1), MIN_TERMINAL_DISTANCE)
        lam[rows, ends - 1, :2] = (
            self.objective_scale * self.weights.destination * d / norm[:, None]
        )
        for k in range(big_n - 1, 0, -1):
            later = np.einsum("nij,ni->nj", a[:, k], lam[:, k])
            lam[:, k - 1] += np.where((k < ends)[:, None], later, 0.0)
        return lam


def pair_index(n: int, i: IntArray, j: IntArray) -> IntArray:
    """The index of pair (i, j), i < j, in np.triu_indices(n, 1)'s order."""
    index: IntArray = i * (2 * n - i - 1) // 2 + (j - i - 1)
    return index


class L1Term(NamedTuple):
    """One exact L1 cost term, W·Σ|u_c| or W·Σ|Δu_c|, carried by slack variables."""

    input: int  # 0: α, 1: β
    change: bool  # on Δu instead of u
    weight: float
    unit: float  # 1 for m/s², 1/DEG for deg/s


def l1_terms(ocp: Ocp) -> list[L1Term]:
    """The L1 terms that get slacks: those with a weight, on free inputs (on a fixed input the
    term is a constant)."""
    w = ocp.weights
    terms: list[L1Term] = []
    for c, (w_abs, w_change, unit) in enumerate(
        ((w.accel, w.accel_change, 1.0), (w.turn, w.turn_change, 1.0 / DEG))
    ):
        if not ocp.free[c]:
            continue
        if w_abs > 0:
            terms.append(L1Term(c, False, w_abs, unit))
        if w_change > 0:
            terms.append(L1Term(c, True, w_change, unit))
    return terms


def terminal_steps_for(
    x0: Array, targets: Array, v_max: float, period_s: float, horizon: int
) -> IntArray:
    """A shrinking horizon near the destination: the terminal cost applies at the last step at
    which the aircraft, flying straight at its top speed, cannot yet be there (at most N; at
    least 1). Not the first step at which it could: the optimum would then sit on the norm's
    kink at distance zero, where the SQP cannot converge."""
    reach = np.maximum(v_max, x0[:, 2]) * period_s
    distance = np.linalg.norm(x0[:, :2] - targets, axis=1)
    steps: IntArray = np.clip(np.floor(distance / reach), 1, horizon).astype(np.int64)
    return steps
