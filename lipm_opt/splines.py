"""Polynomial pieces whose coefficients CasADi derives from boundary conditions (2.5, 2.6, 2.25).

Each piece is a polynomial in the local time s = t - t_start on [0, D]. Its coefficients are not
typed in: the boundary conditions are written as a linear system in ``casadi.SX``, solved
symbolically once, and wrapped in a ``casadi.Function`` (cached, built on first use).

The system is written in the normalised time σ = s / D, so its matrix is constant and the
symbolic solution is a short expression (no symbolic QR in D); the coefficient of s^k is that of
σ^k divided by D^k.

* linear (2.5, single support): x(0) = x0, x(D) = x1
* cubic (2.5, 2.6, double support): x(0) = x0, ẋ(0) = v0, x(D) = x1, ẋ(D) = v1
* quintic (tables 4.3, 4.4, swing foot): position, velocity and acceleration at both ends
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import casadi as ca
import numpy as np

__all__ = [
    "cubic_coefficients",
    "derive_piece",
    "linear_coefficients",
    "poly_derivative",
    "poly_eval",
    "quintic_coefficients",
    "quintic_matrix",
]


def derive_piece(name: str, degree: int, conditions: Sequence[tuple[int, float]]) -> ca.Function:
    """Derive the coefficients of a polynomial piece from its boundary conditions, symbolically.

    Parameters
    ----------
    name:
        Name of the returned ``casadi.Function``.
    degree:
        Polynomial degree; ``len(conditions)`` must equal ``degree + 1``.
    conditions:
        ``(derivative order m, normalised time σ in [0, 1])`` for each condition, in input order.

    Returns
    -------
    casadi.Function
        ``f(value_0, ..., value_degree, D) -> c`` with c the (degree+1,) coefficients of
        x(s) = Σ c_k s^k, s in [0, D], satisfying d^m x / ds^m (σ D) = value for each condition.
    """
    if len(conditions) != degree + 1:
        raise ValueError(
            f"conditions must have degree + 1 = {degree + 1} entries, got {len(conditions)}"
        )
    q = ca.SX.sym("q", degree + 1)  # coefficients in σ
    sigma = ca.SX.sym("sigma")
    poly = sum(q[k] * sigma**k for k in range(degree + 1))
    derivs = [poly]
    for _ in range(max(m for m, _ in conditions)):
        derivs.append(ca.jacobian(derivs[-1], sigma))
    values = [ca.SX.sym(f"v{i}") for i in range(degree + 1)]
    duration = ca.SX.sym("D")
    # d^m x/ds^m = D^-m d^m x/dσ^m, so the condition on σ-derivatives is scaled by D^m.
    residual = ca.vertcat(
        *[
            ca.substitute(derivs[m], sigma, at) - duration**m * values[i]
            for i, (m, at) in enumerate(conditions)
        ]
    )
    matrix = ca.jacobian(residual, q)  # constant: depends on the σ_j only
    rhs = -ca.substitute(residual, q, ca.SX.zeros(degree + 1))
    # Cofactor inverse of the constant integer matrix: exact (dyadic) numbers, no rounding noise.
    q_sol = ca.mtimes(ca.inv_minor(matrix), rhs)
    coeffs = ca.vertcat(*[q_sol[k] / duration**k for k in range(degree + 1)])
    return ca.Function(
        name, [*values, duration], [coeffs], [*(f"v{i}" for i in range(degree + 1)), "D"], ["c"]
    )


@functools.cache
def linear_coefficients() -> ca.Function:
    """``f(x0, x1, D) -> (c0, c1)``: the linear single-support piece (2.5)."""
    return derive_piece("zmp_linear", 1, [(0, 0.0), (0, 1.0)])


@functools.cache
def cubic_coefficients() -> ca.Function:
    """``f(x0, v0, x1, v1, D) -> (c0..c3)``: the cubic double-support piece (2.5, 2.6)."""
    return derive_piece("zmp_cubic", 3, [(0, 0.0), (1, 0.0), (0, 1.0), (1, 1.0)])


@functools.cache
def quintic_coefficients() -> ca.Function:
    """``f(x0, v0, a0, x1, v1, a1, D) -> (c0..c5)``: the swing-foot quintic (tables 4.3, 4.4)."""
    return derive_piece("swing_quintic", 5, [(0, 0.0), (1, 0.0), (2, 0.0), (0, 1.0), (1, 1.0), (2, 1.0)])


@functools.cache
def _quintic_jacobian() -> ca.Function:
    f = quintic_coefficients()
    bc = ca.SX.sym("bc", 6)
    duration = ca.SX.sym("D")
    c = f(*ca.vertsplit(bc), duration)
    return ca.Function("swing_quintic_map", [duration], [ca.jacobian(c, bc)])


@functools.lru_cache(maxsize=256)
def quintic_matrix(duration: float) -> np.ndarray:
    """(6, 6) matrix M with c = M @ (x0, v0, a0, x1, v1, a1) for a quintic of duration D [s].

    The coefficients are linear in the boundary values; M is the CasADi Jacobian of the symbolic
    solution, evaluated once per duration and cached.
    """
    m = np.array(_quintic_jacobian()(float(duration)), dtype=float)
    m.setflags(write=False)
    return m


def poly_derivative(coeffs: np.ndarray, der: int) -> np.ndarray:
    """Coefficients (last axis, ascending powers) of the der-th derivative, same length (zero padded)."""
    c = np.asarray(coeffs, dtype=float)
    k = c.shape[-1]
    out = c.copy()
    for _ in range(der):
        out = np.concatenate([out[..., 1:] * np.arange(1, k), np.zeros((*out.shape[:-1], 1))], axis=-1)
    return out


def poly_eval(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Evaluate Σ c_k s^k by Horner; ``coeffs`` (..., K) broadcast against ``s`` (...)."""
    c = np.asarray(coeffs, dtype=float)
    out = c[..., -1] * np.ones_like(s)
    for k in range(c.shape[-1] - 2, -1, -1):
        out = out * s + c[..., k]
    return out
