"""Piecewise ZMP layouts (2.25 to 2.28, figure 2.10): waypoints, C1 knots, final hold, evaluation."""

import math

import numpy as np
import pytest

from lipm_opt import InvalidParameterError, Lipm, PiecewiseZmp
from lipm_opt.period import case1_functions
from lipm_opt.step_length import case2_model


def _piece_ends(zmp):
    """(value, slope) at the start and at the end of every piece, from its own polynomial."""
    c = zmp.coeffs[:, :, 0]
    dur = np.diff(zmp.knots)
    start = c[:, 0], c[:, 1]
    end = (
        c[:, 0] + c[:, 1] * dur + c[:, 2] * dur**2 + c[:, 3] * dur**3,
        c[:, 1] + 2 * c[:, 2] * dur + 3 * c[:, 3] * dur**2,
    )
    return start, end


def _case1_zmp(period, params):
    durations, coeffs, final = (
        np.array(o, dtype=float) for o in case1_functions(3).layout(period, params)
    )
    knots = np.concatenate([[0.0], np.cumsum(durations.reshape(-1))])
    return PiecewiseZmp(knots, coeffs.T[:, :, None], final.reshape(1))


def test_case1_waypoints_and_continuity():
    """(2.25): cubic to p + d - d_s over rT, linear to p + d, d = vT; C1 inside, hold after."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        v, r, ds = rng.uniform(0.1, 1.0), rng.uniform(0.05, 0.6), rng.uniform(0.0, 0.15)
        p0, pv0, period = rng.uniform(-1, 1), rng.uniform(-0.2, 0.2), rng.uniform(0.3, 2.0)
        zmp = _case1_zmp(period, np.array([v, r, ds, 4.0, p0, pv0]))
        (v_start, s_start), (v_end, s_end) = _piece_ends(zmp)
        d = v * period
        for i in range(3):
            p = p0 + i * d
            assert v_start[2 * i] == pytest.approx(p, abs=1e-12)
            assert v_end[2 * i] == pytest.approx(p + d - ds, abs=1e-12)
            assert v_end[2 * i + 1] == pytest.approx(p + d, abs=1e-12)
            assert zmp.knots[2 * i + 1] - zmp.knots[2 * i] == pytest.approx(r * period, rel=1e-13)
        assert s_start[0] == pytest.approx(pv0, abs=1e-13)
        np.testing.assert_allclose(v_end[:-1], v_start[1:], atol=1e-12)  # C0 at every knot
        np.testing.assert_allclose(s_end[:-1], s_start[1:], atol=1e-11)  # C1 at interior knots
        assert zmp.final[0] == pytest.approx(p0 + 3 * d, abs=1e-12)
        assert zmp(zmp.end + 5.0)[0, 0] == pytest.approx(zmp.final[0], abs=1e-15)


def test_case2_waypoints_and_continuity():
    """Figure 2.10: linear d_ss over T(1-r), cubic Δ over rT; C1 at every knot including the last."""
    rng = np.random.default_rng(12)
    for _ in range(5):
        n = int(rng.integers(1, 5))
        period, r = rng.uniform(0.5, 1.5), rng.uniform(0.05, 0.5)
        model = case2_model(n, period, r, Lipm(rng.uniform(0.4, 1.0)).omega)
        theta = rng.normal(scale=0.2, size=model.n_theta)
        coeffs, final = model.zmp_coeffs(theta)
        zmp = PiecewiseZmp(model.offsets, coeffs[:, :, None], np.array([final]))
        (v_start, s_start), (v_end, s_end) = _piece_ends(zmp)
        p = theta[0]
        for i in range(n):
            ds, delta = theta[1 + i], theta[1 + n + i]
            assert v_start[2 * i] == pytest.approx(p, abs=1e-12)
            assert v_end[2 * i] == pytest.approx(p + ds, abs=1e-12)
            assert v_end[2 * i + 1] == pytest.approx(p + ds + delta, abs=1e-12)
            assert s_start[2 * i] == pytest.approx(ds / ((1 - r) * period), rel=1e-12, abs=1e-12)
            p += ds + delta
        np.testing.assert_allclose(v_end[:-1], v_start[1:], atol=1e-12)
        np.testing.assert_allclose(s_end[:-1], s_start[1:], atol=1e-10)
        assert s_end[-1] == pytest.approx(0.0, abs=1e-10)  # joins the held final value with zero slope
        assert final == pytest.approx(p, abs=1e-12)


def test_evaluate_derivatives_against_finite_differences():
    rng = np.random.default_rng(4)
    knots = np.array([0.5, 0.9, 1.6, 2.0])
    coeffs = rng.normal(size=(3, 4, 2))
    zmp = PiecewiseZmp(knots, coeffs, np.array([0.3, -0.2]))
    t = np.linspace(0.51, 1.99, 37)
    t = t[np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > 1e-3]
    h = 1e-6
    for der in range(3):
        fd = (zmp(t + h, der) - zmp(t - h, der)) / (2 * h)
        np.testing.assert_allclose(fd, zmp(t, der + 1), rtol=1e-6, atol=1e-6)
    # local-time polynomial of piece 1 at t = 1.2
    s = 1.2 - 0.9
    np.testing.assert_allclose(zmp(1.2)[0], coeffs[1].T @ s ** np.arange(4), rtol=1e-13)
    np.testing.assert_allclose(zmp(1.2), zmp(np.array([1.2])), rtol=0, atol=0)
    np.testing.assert_allclose(zmp(7.0), [[0.3, -0.2]])
    np.testing.assert_allclose(zmp(7.0, der=1), [[0.0, 0.0]])


@pytest.mark.parametrize("bad", [0.49, math.nan, math.inf, np.array([1.0, math.nan])])
def test_bad_times(bad):
    zmp = PiecewiseZmp(np.array([0.5, 1.0]), np.zeros((1, 4, 1)), np.zeros(1))
    with pytest.raises(InvalidParameterError, match=r"t must be finite times >= 0\.5"):
        zmp(bad)


def test_bad_construction_and_derivative():
    with pytest.raises(InvalidParameterError, match="knots"):
        PiecewiseZmp(np.array([1.0, 0.5]), np.zeros((1, 4, 1)), np.zeros(1))
    with pytest.raises(InvalidParameterError, match="shapes"):
        PiecewiseZmp(np.array([0.0, 0.5, 1.0]), np.zeros((1, 4, 1)), np.zeros(1))
    zmp = PiecewiseZmp(np.array([0.0, 1.0]), np.zeros((1, 4, 1)), np.zeros(1))
    with pytest.raises(InvalidParameterError, match="der"):
        zmp(0.5, der=4)
