"""The boundedness condition in closed form (2.16, 2.18, 2.29 to 2.31, 2.33).

x_u*(t_0) = ω ∫_{t_0}^∞ e^{-ω(τ - t_0)} x_zmp(τ) dτ                                  (2.16)

With the piecewise-polynomial ZMP (2.28) the integral splits into one integral per piece (2.29)
and each of those into the integral modules (2.30), the antiderivatives

ω ∫ e^{-ωτ} τ^k dτ = -e^{-ωτ} Σ_{j=0}^{k} (k! / j!) τ^j / ω^{k-j},   k = 0..3.

The thesis applies them to the pieces rewritten in powers of the global time t (2.27). Here they
are applied to each piece in its own local time s = τ - t_i, with the factor e^{-ω (t_i - t_0)}
in front; this is the same integral, and avoids the cancellations of expanding a cubic around
t = 0 when the step starts seconds later. Everything is a CasADi expression of whatever symbols
the pieces carry (period T in case I, step lengths Δ in case II).
"""

from __future__ import annotations

import math

import casadi as ca

from .zmp import SymbolicPieces

__all__ = ["integral_module", "piece_integral", "xu_star", "xu_star_knots"]


def integral_module(k: int, omega: ca.SX | float, tau: ca.SX | float) -> ca.SX:
    """Antiderivative F_k(τ) of ω e^{-ωτ} τ^k (2.30), for k = 0, 1, 2, 3."""
    if k not in (0, 1, 2, 3):
        raise ValueError(f"k must be 0, 1, 2 or 3, got {k}")
    total = 0
    for j in range(k + 1):
        total = total + (math.factorial(k) // math.factorial(j)) * tau**j / omega ** (k - j)
    return -ca.exp(-omega * tau) * total


def piece_integral(coeffs: ca.SX, duration: ca.SX | float, omega: ca.SX | float) -> ca.SX:
    """ω ∫_0^D e^{-ωs} Σ_k c_k s^k ds through the modules (2.30): Σ_k c_k (F_k(D) - F_k(0))."""
    return sum(
        coeffs[k] * (integral_module(k, omega, duration) - integral_module(k, omega, 0.0))
        for k in range(4)
    )


def xu_star_knots(pieces: SymbolicPieces, omega: ca.SX | float) -> list[ca.SX]:
    """x_u*(t_k) (2.16) at every knot t_0..t_m of a symbolic piecewise ZMP, as CasADi expressions.

    Backward over the pieces: x_u*(t_m) is the held final value (the last term of 2.29, whose
    integral is ω ∫_{t_m}^∞ e^{-ω(τ - t_m)} p_f dτ = p_f), and
    x_u*(t_k) = piece_integral_k + e^{-ω D_k} x_u*(t_{k+1}).
    """
    values = [pieces.final]
    for coeffs, duration in zip(reversed(pieces.coeffs), reversed(pieces.durations), strict=True):
        values.append(piece_integral(coeffs, duration, omega) + ca.exp(-omega * duration) * values[-1])
    return values[::-1]


def xu_star(pieces: SymbolicPieces, omega: ca.SX | float) -> ca.SX:
    """x_u*(t_0) (2.29 to 2.31, 2.33): the value x_c(t_0) + ẋ_c(t_0)/ω must take for boundedness.

    Written as the sum (2.29) over the pieces, each weighted by e^{-ω (t_i - t_0)}.
    """
    total = 0
    start = 0
    for coeffs, duration in zip(pieces.coeffs, pieces.durations, strict=True):
        total = total + ca.exp(-omega * start) * piece_integral(coeffs, duration, omega)
        start = start + duration
    return total + ca.exp(-omega * start) * pieces.final
