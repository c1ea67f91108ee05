"""Closed-form x_u* (2.16, 2.29, 2.30) against scipy quadrature."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from lipm_opt import Lipm, PiecewiseZmp
from lipm_opt.boundedness import integral_module, piece_integral, xu_star, xu_star_knots
from lipm_opt.period import case1_functions
from lipm_opt.step_length import case2_model
from lipm_opt.zmp import SymbolicPieces


def quad_xu(zmp, omega, t_from):
    """ω ∫_{t_from}^∞ e^{-ω(τ - t_from)} x_zmp(τ) dτ by adaptive quadrature, piece by piece."""
    f = lambda tau: omega * math.exp(-omega * (tau - t_from)) * float(zmp(tau)[0, 0])  # noqa: E731
    edges = [k for k in zmp.knots if k > t_from]
    total, a = 0.0, t_from
    for b in edges:
        total += quad(f, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
        a = b
    return total + float(zmp.final[0]) * math.exp(-omega * (a - t_from))


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_integral_modules(k):
    rng = np.random.default_rng(k)
    for _ in range(5):
        w, a, b = rng.uniform(0.5, 8), rng.uniform(0, 2), rng.uniform(2, 5)
        closed = float(integral_module(k, w, b) - integral_module(k, w, a))
        ref = quad(lambda t, w=w: w * math.exp(-w * t) * t**k, a, b, epsabs=1e-14, epsrel=1e-12)[0]
        assert closed == pytest.approx(ref, rel=1e-11, abs=1e-14)
    with pytest.raises(ValueError, match="k must be"):
        integral_module(4, 1.0, 1.0)


def test_piece_integral_and_knots_symbolic():
    """The modules applied to a two-piece symbolic ZMP, at every knot, against quadrature."""
    rng = np.random.default_rng(21)
    c1, c2 = rng.normal(size=4), rng.normal(size=4)
    d1, d2, w, final = 0.4, 0.7, 3.0, 0.25
    pieces = SymbolicPieces([ca.SX(d1), ca.SX(d2)], [ca.SX(c1), ca.SX(c2)], ca.SX(final))
    zmp = PiecewiseZmp(np.array([0.0, d1, d1 + d2]), np.stack([c1, c2])[:, :, None], np.array([final]))
    knots = [float(ca.evalf(v)) for v in xu_star_knots(pieces, w)]
    for k, t in enumerate(zmp.knots):
        assert knots[k] == pytest.approx(quad_xu(zmp, w, t), abs=1e-11)
    assert float(ca.evalf(xu_star(pieces, w))) == pytest.approx(knots[0], abs=1e-14)
    ref = quad(lambda s: w * math.exp(-w * s) * np.polyval(c1[::-1], s), 0, d1, epsabs=1e-15)[0]
    assert float(ca.evalf(piece_integral(ca.SX(c1), d1, w))) == pytest.approx(ref, abs=1e-13)


def test_case1_closed_form_against_quad():
    """x_u*(0) of case I (2.29) on seeded random parameters, <= 1e-9."""
    rng = np.random.default_rng(2016)
    fns = case1_functions(4)
    for _ in range(8):
        lip = Lipm(rng.uniform(0.3, 1.2))
        params = np.array(
            [
                rng.uniform(0.1, 1.0),
                rng.uniform(0.05, 0.6),
                rng.uniform(0, 0.15),
                lip.omega,
                rng.uniform(-1, 1),
                rng.uniform(-0.3, 0.3),
            ]
        )
        period = rng.uniform(0.2, 3.0)
        durations, coeffs, final = (np.array(o, dtype=float) for o in fns.layout(period, params))
        knots = np.concatenate([[0.0], np.cumsum(durations.reshape(-1))])
        zmp = PiecewiseZmp(knots, coeffs.T[:, :, None], final.reshape(1))
        closed = float(fns.xu(period, params)[0])
        assert closed == pytest.approx(quad_xu(zmp, lip.omega, 0.0), abs=1e-9)


def test_case2_affine_map_against_quad():
    """x_u*(0) = g · θ (2.33): every column of g by quadrature of the ZMP of a unit waypoint."""
    rng = np.random.default_rng(33)
    for n in (1, 3, 4):
        lip = Lipm(rng.uniform(0.4, 1.0))
        model = case2_model(n, rng.uniform(0.5, 1.5), rng.uniform(0.05, 0.4), lip.omega)
        theta = rng.normal(scale=0.3, size=model.n_theta)
        coeffs, final = model.zmp_coeffs(theta)
        zmp = PiecewiseZmp(model.offsets, coeffs[:, :, None], np.array([final]))
        assert float(model.xu_grad @ theta) == pytest.approx(quad_xu(zmp, lip.omega, 0.0), abs=1e-9)
        assert model.xu_grad[0] == pytest.approx(1.0, abs=1e-12)  # a constant ZMP gives x_u* = p0
