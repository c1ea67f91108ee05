"""Case I (2.2.3.1, 2.31): roots in T, derivatives, quadrature and ODE checks, errors."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import minimize_scalar

from lipm_opt import InvalidParameterError, Lipm, NoFeasibleRootError, NoRootError, solve_period
from lipm_opt.period import case1_functions

FIG28 = {
    "v": 0.5,
    "double_support_ratio": 0.25,
    "single_support_length": 0.1,
    "n_steps": 4,
    "com_pos": 0.0,
    "com_vel": 1.0,
    "zmp0": 0.0,
}


def quad_xu0(sol, omega):
    zmp, t0 = sol.zmp_trajectory, sol.t0
    f = lambda tau: omega * math.exp(-omega * (tau - t0)) * float(sol.zmp(tau))  # noqa: E731
    total = sum(
        quad(f, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0] for a, b in itertools.pairwise(zmp.knots)
    )
    return total + float(zmp.final[0]) * math.exp(-omega * (zmp.end - t0))


def test_residual_derivatives_against_finite_differences():
    rng = np.random.default_rng(28)
    fns = case1_functions(4)
    for _ in range(6):
        params = np.array(
            [
                rng.uniform(0.2, 1.0),
                rng.uniform(0.1, 0.5),
                rng.uniform(0, 0.15),
                rng.uniform(2.5, 5.5),
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.2, 0.2),
            ]
        )
        for period in rng.uniform(0.2, 4.0, 3):
            h = 1e-5 * period
            f = lambda t, params=params: np.array(fns.xu(t, params)[:2], dtype=float).reshape(-1)  # noqa: E731
            fp, fm, f0 = f(period + h), f(period - h), f(period)
            assert f0[1] == pytest.approx((fp[0] - fm[0]) / (2 * h), rel=1e-6, abs=1e-8)
            d2 = float(fns.xu(period, params)[2])
            assert d2 == pytest.approx((fp[1] - fm[1]) / (2 * h), rel=1e-5, abs=1e-7)


def test_figure_2_8_has_two_roots_each_bounded_by_quadrature():
    lip = Lipm(0.59)
    sol = solve_period(lip, **FIG28)
    assert len(sol.roots) == 2
    assert sol.roots[0] < 2.0 < sol.roots[1]
    assert sol.period == sol.roots[0]
    for root in sol.roots:
        other = solve_period(lip, **FIG28, period_min=root - 1e-6, period_max=root + 1e-6)
        assert other.period == pytest.approx(root, abs=1e-12)
        assert quad_xu0(other, lip.omega) == pytest.approx(sol.target, abs=1e-9)
    assert sol.step_length == pytest.approx(0.5 * sol.period, rel=1e-15)
    assert sol.double_support_time == pytest.approx(0.25 * sol.period, rel=1e-15)
    # every grid sign change found: the curve minus the target changes sign exactly at the roots
    ts = np.geomspace(0.05, 20, 2000)
    res = sol.xu_star_curve(ts) - sol.target
    assert np.count_nonzero(np.diff(np.sign(res))) == 2


def test_tangent_double_root_is_found():
    """A target at the maximum of x_u*(0, T): both roots merge, still reported."""
    lip = Lipm(0.59)
    base = solve_period(lip, **FIG28)
    peak = minimize_scalar(
        lambda t: -float(base.xu_star_curve(np.array([t]))[0]),
        bounds=(1.0, 8.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    vel = (-peak.fun - 1e-13) * lip.omega  # target a hair below the maximum
    sol = solve_period(lip, **{**FIG28, "com_vel": vel}, period_max=20.0)
    assert len(sol.roots) >= 1
    assert min(abs(r - peak.x) for r in sol.roots) < 1e-3


def test_com_against_ode():
    lip = Lipm(0.59)
    sol = solve_period(lip, **FIG28, t0=0.5)
    w = lip.omega
    knots = sol.zmp_trajectory.knots
    y = np.array([0.0, 1.0])
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 7)
        ode = solve_ivp(
            lambda t, s: [s[1], w * w * (s[0] - float(sol.zmp(t)))],
            (a, b),
            y,
            t_eval=ts,
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
        )
        pos, vel = sol.com(ts)
        np.testing.assert_allclose(ode.y[0], pos, atol=1e-6)
        np.testing.assert_allclose(ode.y[1], vel, atol=1e-6)
        y = ode.y[:, -1]
    pos_end, vel_end = sol.com(knots[-1] + 20.0)
    assert float(pos_end) == pytest.approx(float(sol.zmp_trajectory.final[0]), abs=1e-6)
    assert abs(float(vel_end)) < 1e-6


def test_no_root_reports_largest_reachable_value():
    lip = Lipm(0.59)
    with pytest.raises(NoRootError) as info:
        solve_period(lip, **{**FIG28, "com_vel": 5.0})
    err = info.value
    base = solve_period(lip, **FIG28)
    peak = minimize_scalar(
        lambda t: -float(base.xu_star_curve(np.array([t]))[0]),
        bounds=(0.5, 10.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert err.max_value == pytest.approx(-peak.fun, abs=1e-10)
    assert err.period_at_max == pytest.approx(peak.x, abs=1e-4)
    assert "largest reachable" in str(err) and f"{err.max_value:.6g}" in str(err)
    assert err.target == pytest.approx(5.0 / lip.omega)


def test_no_feasible_root():
    with pytest.raises(NoFeasibleRootError) as info:
        solve_period(Lipm(0.59), **FIG28, period_max=0.5)
    assert len(info.value.roots) == 2 and "none in the feasible window" in str(info.value)


@pytest.mark.parametrize(
    ("override", "name"),
    [
        ({"double_support_ratio": 0.0}, "double_support_ratio"),
        ({"double_support_ratio": 1.0}, "double_support_ratio"),
        ({"double_support_ratio": 1.3}, "double_support_ratio"),
        ({"n_steps": 0}, "n_steps"),
        ({"n_steps": 2.0}, "n_steps"),
        ({"v": math.nan}, "v"),
        ({"com_pos": math.inf}, "com_pos"),
        ({"com_vel": math.nan}, "com_vel"),
        ({"zmp0": -math.inf}, "zmp0"),
        ({"single_support_length": math.nan}, "single_support_length"),
        ({"search_range": (0.0, 20.0)}, "search_range"),
        ({"search_range": (3.0, 1.0)}, "search_range"),
        ({"period_max": 0.0}, "period_max"),
    ],
)
def test_bad_inputs(override, name):
    with pytest.raises(InvalidParameterError, match=name) as info:
        solve_period(Lipm(0.59), **{**FIG28, **override})
    assert isinstance(info.value, ValueError) and "must be" in str(info.value)
