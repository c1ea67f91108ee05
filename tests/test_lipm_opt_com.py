"""Bounded CoM in closed form (2.17, 2.21 to 2.23) against solve_ivp and quadrature."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from lipm_opt import BoundedCom, InvalidParameterError, PiecewiseZmp


def _random_zmp(rng, n=5, t0=0.3):
    """A random piecewise cubic (not even continuous), to exercise the closed form in general."""
    knots = t0 + np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 0.8, n))])
    return PiecewiseZmp(knots, rng.normal(scale=0.2, size=(n, 4, 2)), rng.normal(scale=0.2, size=2))


def _integrate(rhs, t_span, y0, zmp, backward=False):
    """solve_ivp split at the knots (tight tolerances); returns a dense callable."""
    edges = np.unique(np.clip(np.concatenate([zmp.knots, t_span]), min(t_span), max(t_span)))
    if backward:
        edges = edges[::-1]
    sols, y = [], np.asarray(y0, dtype=float)
    for a, b in itertools.pairwise(edges):
        s = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
        sols.append((min(a, b), max(a, b), s.sol))
        y = s.y[:, -1]

    def at(t):
        for lo, hi, f in sols:
            if lo - 1e-12 <= t <= hi + 1e-12:
                return f(t)
        raise AssertionError(t)

    return at


def test_stable_and_unstable_components_against_ode():
    """x_s forward (2.19, stable) and x_u backward from its final value (bounded, 2.17), 20 s long."""
    rng = np.random.default_rng(8)
    zmp = _random_zmp(rng)
    w = 3.7
    com = BoundedCom.from_zmp(zmp, w, com_pos=(0.05, -0.02), com_vel=(0.3, 0.1))
    t_end = zmp.end + 20.0
    xs0 = np.array([0.05, -0.02]) - np.array([0.3, 0.1]) / w
    fwd = _integrate(lambda t, x: -w * (x - zmp(t)[0]), (zmp.start, t_end), xs0, zmp)
    bwd = _integrate(lambda t, x: w * (x - zmp(t)[0]), (t_end, zmp.start), zmp.final, zmp, backward=True)
    ts = np.linspace(zmp.start, t_end, 157)
    xs, xu = com.stable(ts), com.unstable(ts)
    for k, t in enumerate(ts):
        np.testing.assert_allclose(xs[k], fwd(t), atol=1e-9)
        np.testing.assert_allclose(xu[k], bwd(t), atol=1e-9)
    np.testing.assert_allclose(xu[-1], zmp.final, atol=1e-15)  # x_u = p_f after the last knot


def test_unstable_equals_boundedness_integral():
    rng = np.random.default_rng(9)
    zmp = _random_zmp(rng)
    w = 2.9
    com = BoundedCom.from_zmp(zmp, w)
    for t in rng.uniform(zmp.start, zmp.end + 1.0, 6):
        for d in range(2):
            f = lambda tau, d=d, t=t: w * math.exp(-w * (tau - t)) * zmp(tau)[0, d]  # noqa: E731
            edges = [t] + [k for k in zmp.knots if k > t] + [np.inf]
            ref = sum(
                quad(f, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
                for a, b in itertools.pairwise(edges)
            )
            assert com.unstable(t)[0, d] == pytest.approx(ref, abs=1e-10)


def test_com_against_full_ode_and_acceleration():
    """x_c, ẋ_c from the LIPM ODE (2.9) over the pieces; ẍ_c = ω² (x_c - x_zmp)."""
    rng = np.random.default_rng(10)
    zmp = _random_zmp(rng, n=4)
    w = 4.0
    pos0, vel0 = np.array([0.01, 0.02]), np.array([0.1, -0.2])
    com = BoundedCom.from_zmp(zmp, w, com_pos=pos0, com_vel=vel0)
    p, v, _ = com(zmp.start)
    # the bounded CoM starts from x_u*(t0), x_s(t0) = pos0 - vel0/ω: integrate from its own state
    y0 = np.concatenate([p[0], v[0]])
    rhs = lambda t, y: np.concatenate([y[2:], w * w * (y[:2] - zmp(t)[0])])  # noqa: E731
    ode = _integrate(rhs, (zmp.start, zmp.end), y0, zmp)
    ts = np.linspace(zmp.start, zmp.end, 80)
    pos, vel, acc = com(ts)
    for k, t in enumerate(ts):
        np.testing.assert_allclose(np.concatenate([pos[k], vel[k]]), ode(t), atol=1e-6)
    np.testing.assert_allclose(acc, w * w * (pos - zmp(ts)), atol=1e-12)
    np.testing.assert_allclose(pos[0] - vel[0] / w, pos0 - vel0 / w, atol=1e-14)


def test_convergence_of_a_deviating_stable_state():
    """(2.23): x_c - x_c* = ½ e^{-ω t} (x_s(0) - x_s*(0)) exactly, hence convergence."""
    rng = np.random.default_rng(12)
    zmp = _random_zmp(rng)
    w = 3.1
    ref = BoundedCom.from_zmp(zmp, w, stable0=(0.0, 0.0))
    dev = BoundedCom.from_zmp(zmp, w, stable0=(0.07, -0.03))
    ts = np.linspace(zmp.start, zmp.end + 5.0, 50)
    decay = 0.5 * np.exp(-w * (ts - zmp.start))[:, None] * np.array([0.07, -0.03])
    np.testing.assert_allclose(dev(ts)[0] - ref(ts)[0], decay, atol=1e-13)
    np.testing.assert_allclose(dev.unstable(ts), ref.unstable(ts), atol=1e-15)


def test_scalar_and_array_queries_agree_and_bad_times():
    rng = np.random.default_rng(13)
    zmp = _random_zmp(rng)
    com = BoundedCom.from_zmp(zmp, 3.0)
    for t in (zmp.start, 0.77, zmp.end, zmp.end + 3.0):
        for a, b in zip(com(t), com(np.array([t])), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-15)
    for bad in (zmp.start - 0.01, math.nan, [0.5, math.inf]):
        with pytest.raises(InvalidParameterError, match="t must be"):
            com(bad)
    with pytest.raises(InvalidParameterError, match="omega"):
        BoundedCom.from_zmp(zmp, 0.0)
    with pytest.raises(InvalidParameterError, match="stable0"):
        BoundedCom.from_zmp(zmp, 2.0, stable0=(math.nan, 0.0))
