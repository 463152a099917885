"""Point-mass aircraft model and its discretizations (docs/control.md, "Aircraft model").

State ``(x, y, v, φ)`` in m, m, m/s, rad (φ clockwise from north), input ``(α, β)`` in m/s², rad/s:

    ẋ = v sin φ + w_x,   ẏ = v cos φ + w_y,   v̇ = α,   φ̇ = β,

with the inputs held constant over a period ``h`` (zero-order hold) and a constant wind ``w``.

Every function broadcasts over any leading axes (aircraft, horizon steps, …): ``states`` is
``(..., 4)``, ``inputs`` is ``(..., 2)``, ``wind`` is ``(2,)`` or ``(..., 2)``.

The exact discretization is written with the position as one complex number ``q = y + i x``, so
that ``q̇ = v e^{iφ} + (w_y + i w_x)`` and, over one hold interval,

    q(h) = q(0) + e^{iφ} (v h E₀(iβh) + α h² E₁(iβh)) + (w_y + i w_x) h,
    E_n(iθ) = ∫₀¹ sⁿ e^{iθs} ds.

``dE_n/dθ = i E_{n+1}``, so all first and second derivatives are again combinations of E₀…E₃.
The only singularity of the textbook closed form (division by β) lives inside E_n, which is
evaluated by its Taylor series for small |θ| and by its closed-form recursion otherwise; both are
accurate to a few ulps on their side of the switch, so the switch is invisible (< 1e-14 relative).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from atcctl.model.scenario import Discretization

__all__ = [
    "FloatArray",
    "position_at",
    "position_jacobians",
    "rollout",
    "step",
    "step_hessian_weighted",
    "step_jacobians",
]

FloatArray = npt.NDArray[np.float64]
_ComplexArray = npt.NDArray[np.complex128]

# Indices into the state vector and into the stacked (state, input) vector of the Hessian.
_X, _Y, _V, _PHI = 0, 1, 2, 3
_ALPHA, _BETA = 4, 5

# Below this |θ| = |β·h| the recursion for E_n loses up to n!/|θ|ⁿ ulps to cancellation, so the
# series is used instead. At |θ| < 1 the series' 20th term is below 1/20! ≈ 4e-19 of the first,
# and at |θ| ≥ 1 the recursion (n ≤ 3) loses at most a few ulps: both sides are ~1e-15 accurate.
_SERIES_RADIUS: Final = 1.0
_SERIES_TERMS: Final = 20

_NO_WIND: Final = (0.0, 0.0)

# A (2,) pair or per-aircraft (..., 2) array, m/s.
WindLike = npt.ArrayLike


def _phase_moments(theta: FloatArray, n_max: int) -> _ComplexArray:
    """``E_n(iθ) = ∫₀¹ sⁿ e^{iθs} ds`` for n = 0..n_max, shape ``theta.shape + (n_max + 1,)``."""
    out = np.empty((*theta.shape, n_max + 1), dtype=np.complex128)
    small = np.abs(theta) < _SERIES_RADIUS
    orders = np.arange(n_max + 1, dtype=np.float64)

    # E_n(iθ) = Σ_k (iθ)^k / (k! (n + k + 1)); terms shrink monotonically for |θ| < 1. The terms
    # (iθ)^k/k! are one cumulative product, the sums over k one matrix product.
    z_small = 1j * theta[small]
    factors = np.empty((*z_small.shape, _SERIES_TERMS), dtype=np.complex128)
    factors[..., 0] = 1.0
    factors[..., 1:] = z_small[..., None] / np.arange(1, _SERIES_TERMS)
    terms = np.cumprod(factors, axis=-1)
    weights = 1.0 / (orders[None, :] + np.arange(1, _SERIES_TERMS + 1)[:, None])  # (K, n+1)
    out[small] = terms @ weights

    # Integration by parts: E_0 = (e^z − 1)/z, E_n = (e^z − n E_{n−1})/z. Each order multiplies the
    # previous error by n/|z|, which is at most 3 outside the series radius.
    z_large = 1j * theta[~small]
    ez = np.exp(z_large)
    e_n = (ez - 1.0) / z_large
    large = np.empty((*z_large.shape, n_max + 1), dtype=np.complex128)
    large[..., 0] = e_n
    for n in range(1, n_max + 1):
        e_n = (ez - n * e_n) / z_large
        large[..., n] = e_n
    out[~small] = large
    return out


def _as_float(a: npt.ArrayLike) -> FloatArray:
    return np.asarray(a, dtype=np.float64)


def _check_last_axis(name: str, a: FloatArray, size: int) -> None:
    if a.ndim == 0 or a.shape[-1] != size:
        raise ValueError(f"{name} must have shape (..., {size}); found shape {a.shape}")


def _check_period(h: float) -> float:
    value = float(h)
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(f"the hold period h must be a finite number of seconds ≥ 0; found {h!r}")
    return value


def _prepare(
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    wind: WindLike,
    *extra: tuple[str, int, npt.ArrayLike],
) -> list[FloatArray]:
    """Validate and broadcast the arguments to one common leading shape."""
    arrays = [
        ("states", 4, _as_float(states)),
        ("inputs", 2, _as_float(inputs)),
        ("wind", 2, _as_float(wind)),
        *((name, size, _as_float(a)) for name, size, a in extra),
    ]
    for name, size, a in arrays:
        _check_last_axis(name, a, size)
    lead = np.broadcast_shapes(*(a.shape[:-1] for _, _, a in arrays))
    return [np.broadcast_to(a, (*lead, size)) for _, size, a in arrays]


def _exact_displacement(
    v: FloatArray, phi: FloatArray, alpha: FloatArray, beta: FloatArray, h: FloatArray | float
) -> _ComplexArray:
    """Still-air displacement ``Δy + iΔx`` of the exact solution after time ``h``."""
    moments = _phase_moments(np.asarray(beta * h, dtype=np.float64), 1)
    heading = np.exp(1j * phi)
    result: _ComplexArray = heading * h * (v * moments[..., 0] + alpha * h * moments[..., 1])
    return result


def _displacement_derivatives(
    v: FloatArray,
    phi: FloatArray,
    alpha: FloatArray,
    beta: FloatArray,
    t: FloatArray | float,
    method: Discretization,
) -> tuple[_ComplexArray, _ComplexArray, _ComplexArray | None, _ComplexArray | None]:
    """``(Δq, ∂Δq/∂v, ∂Δq/∂α, ∂Δq/∂β)`` after time ``t`` (Δq = Δy + iΔx, still air); the input
    derivatives are None for Euler, whose step the inputs do not move. ``∂Δq/∂φ`` is i·Δq."""
    heading = np.exp(1j * phi)
    if method is Discretization.EULER:
        return t * v * heading, t * heading, None, None
    e = _phase_moments(beta * t, 2)
    dq = heading * t * (v * e[..., 0] + alpha * t * e[..., 1])
    d_dv = heading * t * e[..., 0]
    d_dalpha = heading * t**2 * e[..., 1]
    d_dbeta = 1j * heading * t**2 * (v * e[..., 1] + alpha * t * e[..., 2])
    return dq, d_dv, d_dalpha, d_dbeta


def step(
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    h: float,
    method: Discretization = Discretization.EXACT,
    wind: WindLike = _NO_WIND,
) -> FloatArray:
    """Advance ``states`` (..., 4) by one hold period ``h`` [s] under ``inputs`` (..., 2).

    ``EXACT`` is the closed-form solution for constant α, β (accurate to ~1e-15 relative for every
    β including 0); ``EULER`` is one forward-Euler step, as in the thesis's eqs. 2.5–2.8.
    """
    h = _check_period(h)
    s, u, w = _prepare(states, inputs, wind)
    x, y, v, phi = (s[..., i] for i in range(4))
    alpha, beta = u[..., 0], u[..., 1]
    if method is Discretization.EULER:
        dx = h * v * np.sin(phi)
        dy = h * v * np.cos(phi)
    else:
        dq = _exact_displacement(v, phi, alpha, beta, h)
        dx, dy = dq.imag, dq.real
    return np.stack(
        [x + dx + w[..., 0] * h, y + dy + w[..., 1] * h, v + alpha * h, phi + beta * h], axis=-1
    )


def step_jacobians(
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    h: float,
    method: Discretization = Discretization.EXACT,
    wind: WindLike = _NO_WIND,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(next_states, A, B)``: the step and its exact derivatives for the chosen discretization.

    ``A = ∂next/∂state`` has shape (..., 4, 4) and ``B = ∂next/∂input`` shape (..., 4, 2). The
    wind is constant, so it shifts ``next_states`` but not the derivatives.
    """
    h = _check_period(h)
    s, u, w = _prepare(states, inputs, wind)
    x, y, v, phi = (s[..., i] for i in range(4))
    alpha, beta = u[..., 0], u[..., 1]
    lead = s.shape[:-1]

    a_mat = np.zeros((*lead, 4, 4))
    b_mat = np.zeros((*lead, 4, 2))
    a_mat[..., [_X, _Y, _V, _PHI], [_X, _Y, _V, _PHI]] = 1.0
    b_mat[..., _V, 0] = h
    b_mat[..., _PHI, 1] = h

    dq, d_dv, d_dalpha, d_dbeta = _displacement_derivatives(v, phi, alpha, beta, h, method)
    a_mat[..., _X, _V], a_mat[..., _Y, _V] = d_dv.imag, d_dv.real
    if d_dalpha is not None and d_dbeta is not None:
        b_mat[..., _X, 0], b_mat[..., _Y, 0] = d_dalpha.imag, d_dalpha.real
        b_mat[..., _X, 1], b_mat[..., _Y, 1] = d_dbeta.imag, d_dbeta.real
    # ∂(e^{iφ}·D)/∂φ = i·Δq: turning the heading rotates the displacement by +90°.
    d_dphi = 1j * dq
    a_mat[..., _X, _PHI], a_mat[..., _Y, _PHI] = d_dphi.imag, d_dphi.real

    next_states = np.stack(
        [x + dq.imag + w[..., 0] * h, y + dq.real + w[..., 1] * h, v + alpha * h, phi + beta * h],
        axis=-1,
    )
    return next_states, a_mat, b_mat


def step_hessian_weighted(
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    h: float,
    method: Discretization,
    lam: npt.ArrayLike,
) -> FloatArray:
    """``Σ_i lam_i ∇² next_i`` over ``z = (x, y, v, φ, α, β)``, shape (..., 6, 6), symmetric.

    ``lam`` (..., 4) weights the four components of the next state (the SQP's costates). Only the
    position components are nonlinear, and the wind enters them additively, so it drops out.
    """
    h = _check_period(h)
    s, u, _, weights = _prepare(states, inputs, _NO_WIND, ("lam", 4, lam))
    v, phi = s[..., _V], s[..., _PHI]
    alpha, beta = u[..., 0], u[..., 1]
    lead = s.shape[:-1]

    # lam_x·Im(Z) + lam_y·Re(Z) = Re(w·Z) with w = lam_y − i·lam_x, for every complex entry Z.
    wu = (weights[..., _Y] - 1j * weights[..., _X]) * np.exp(1j * phi)
    entries: dict[tuple[int, int], _ComplexArray]
    if method is Discretization.EULER:
        entries = {
            (_V, _PHI): 1j * h * wu,
            (_PHI, _PHI): -h * v * wu,
        }
    else:
        e = _phase_moments(beta * h, 3)
        d = h * (v * e[..., 0] + alpha * h * e[..., 1])
        entries = {
            (_V, _PHI): 1j * h * e[..., 0] * wu,
            (_V, _BETA): 1j * h**2 * e[..., 1] * wu,
            (_PHI, _PHI): -d * wu,
            (_PHI, _ALPHA): 1j * h**2 * e[..., 1] * wu,
            (_PHI, _BETA): -(h**2) * (v * e[..., 1] + alpha * h * e[..., 2]) * wu,
            (_ALPHA, _BETA): 1j * h**3 * e[..., 2] * wu,
            (_BETA, _BETA): -(h**3) * (v * e[..., 2] + alpha * h * e[..., 3]) * wu,
        }
    hess = np.zeros((*lead, 6, 6))
    for (i, j), value in entries.items():
        hess[..., i, j] = value.real
        hess[..., j, i] = value.real
    return hess


def rollout(
    state0: npt.ArrayLike,
    inputs: npt.ArrayLike,
    h: float,
    method: Discretization = Discretization.EXACT,
    wind: WindLike = _NO_WIND,
) -> FloatArray:
    """States (..., N+1, 4) predicted from ``state0`` (..., 4) under ``inputs`` (..., N, 2).

    Index 0 along the step axis is ``state0`` itself; index k is the state after k periods.
    """
    s0 = _as_float(state0)
    u = _as_float(inputs)
    _check_last_axis("state0", s0, 4)
    if u.ndim < 2 or u.shape[-1] != 2:
        raise ValueError(f"inputs must have shape (..., N, 2); found shape {u.shape}")
    h = _check_period(h)
    lead = np.broadcast_shapes(s0.shape[:-1], u.shape[:-2])
    s0 = np.broadcast_to(s0, (*lead, 4))
    u = np.broadcast_to(u, (*lead, *u.shape[-2:]))
    w = np.broadcast_to(_as_float(wind), (*lead, 2))
    # v and φ are integrals of the held inputs, so the whole sequence is one cumulative sum (in
    # the same order as stepping, so the result equals repeated `step` to the last bit); each
    # step's displacement then depends only on its own (v, φ, α, β): one vectorized call.
    v = np.cumsum(np.concatenate([s0[..., None, _V], u[..., 0] * h], axis=-1), axis=-1)
    phi = np.cumsum(np.concatenate([s0[..., None, _PHI], u[..., 1] * h], axis=-1), axis=-1)
    if method is Discretization.EULER:
        dx = h * v[..., :-1] * np.sin(phi[..., :-1])
        dy = h * v[..., :-1] * np.cos(phi[..., :-1])
    else:
        dq = _exact_displacement(v[..., :-1], phi[..., :-1], u[..., 0], u[..., 1], h)
        dx, dy = dq.imag, dq.real
    x = np.cumsum(np.concatenate([s0[..., None, _X], dx + w[..., None, 0] * h], axis=-1), axis=-1)
    y = np.cumsum(np.concatenate([s0[..., None, _Y], dy + w[..., None, 1] * h], axis=-1), axis=-1)
    return np.stack([x, y, v, phi], axis=-1)


def position_at(
    state: npt.ArrayLike,
    inputs: npt.ArrayLike,
    t: npt.ArrayLike,
    wind: WindLike = _NO_WIND,
) -> FloatArray:
    """Continuous-time position ``(x, y)`` (..., 2) at time ``t`` [s] into a hold interval.

    This is the exact path between samples (for intrusion and closest-approach metrics). ``t``
    broadcasts against the leading axes of ``state``: to sample M instants of each of n aircraft
    pass ``state[:, None, :]``, ``inputs[:, None, :]`` and ``t`` of shape (M,).
    """
    times = np.asarray(t, dtype=np.float64)[..., None]
    s, u, w, tt = _prepare(state, inputs, wind, ("t", 1, times))
    time = tt[..., 0]
    dq = _exact_displacement(s[..., _V], s[..., _PHI], u[..., 0], u[..., 1], time)
    return np.stack(
        [s[..., _X] + dq.imag + w[..., 0] * time, s[..., _Y] + dq.real + w[..., 1] * time], axis=-1
    )


def position_jacobians(
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    t: npt.ArrayLike,
    method: Discretization = Discretization.EXACT,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(position, P_x, P_u)``: the predicted position (..., 2) at time ``t`` [s] into a hold
    interval that starts at ``states`` (..., 4) under ``inputs`` (..., 2), and its exact
    derivatives with respect to the state (..., 2, 4) and the input (..., 2, 2).

    ``t`` has the leading shape (one time per interval). With ``EXACT`` the path is the
    closed-form arc; with ``EULER`` it is the straight segment the Euler step predicts
    (position + t·v·(sin φ, cos φ), inputs do not move it). At ``t`` = the period this is the
    position part of `step_jacobians`.
    """
    times = np.asarray(t, dtype=np.float64)[..., None]
    s, u, _, tt = _prepare(states, inputs, _NO_WIND, ("t", 1, times))
    time = tt[..., 0]
    v, phi = s[..., _V], s[..., _PHI]
    alpha, beta = u[..., 0], u[..., 1]
    lead = s.shape[:-1]
    p_x = np.zeros((*lead, 2, 4))
    p_u = np.zeros((*lead, 2, 2))
    p_x[..., 0, _X] = 1.0
    p_x[..., 1, _Y] = 1.0
    dq, d_dv, d_dalpha, d_dbeta = _displacement_derivatives(v, phi, alpha, beta, time, method)
    if d_dalpha is not None and d_dbeta is not None:
        p_u[..., 0, 0], p_u[..., 1, 0] = d_dalpha.imag, d_dalpha.real
        p_u[..., 0, 1], p_u[..., 1, 1] = d_dbeta.imag, d_dbeta.real
    d_dphi = 1j * dq
    p_x[..., 0, _V], p_x[..., 1, _V] = d_dv.imag, d_dv.real
    p_x[..., 0, _PHI], p_x[..., 1, _PHI] = d_dphi.imag, d_dphi.real
    position = np.stack([s[..., _X] + dq.imag, s[..., _Y] + dq.real], axis=-1)
    return position, p_x, p_u


def straight_closest_m(
    rel_position: npt.ArrayLike, rel_velocity: npt.ArrayLike, until_s: npt.ArrayLike
) -> FloatArray:
    """The closest approach (m) of pairs flying straight at constant velocity, within
    [0, ``until_s``]: ``rel_position`` and ``rel_velocity`` (…, 2) are one aircraft's position
    and velocity less the other's, now."""
    r, w = _as_float(rel_position), _as_float(rel_velocity)
    ww = np.sum(w * w, axis=-1)
    t = np.clip(-np.sum(r * w, axis=-1) / np.where(ww > 0, ww, 1.0), 0.0, until_s)
    closest: FloatArray = np.linalg.norm(r + w * t[..., None], axis=-1)
    return closest
