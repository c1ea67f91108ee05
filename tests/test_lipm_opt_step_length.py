"""Case II (2.2.3.2, 2.33): exact step length, CoM against solve_ivp, boundedness past the plan."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from lipm_opt import BoundedCom, InvalidParameterError, Lipm, PiecewiseZmp, solve_step_length
from lipm_opt.step_length import case2_model

BASE = {
    "period": 1.0,
    "double_support_ratio": 0.1,
    "single_support_length": 0.05,
    "n_steps": 3,
    "com_pos": 0.0,
    "com_vel": 0.1,
    "zmp0": 0.0,
}


def quad_xu0(sol, omega):
    zmp = sol.zmp_trajectory
    f = lambda tau: omega * math.exp(-omega * (tau - sol.t0)) * float(sol.zmp(tau))  # noqa: E731
    total = sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in itertools.pairwise(zmp.knots))
    return total + float(zmp.final[0]) * math.exp(-omega * (zmp.end - sol.t0))


def ode_through_plan(sol, omega, y0):
    """Integrate the LIPM (2.9) from y0 with the plan's ZMP, knot to knot; returns (times, states)."""
    knots = sol.zmp_trajectory.knots
    out_t, out_y, y = [], [], np.asarray(y0, dtype=float)
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 9)
        ode = solve_ivp(
            lambda t, s: [s[1], omega**2 * (s[0] - float(sol.zmp(t)))],
            (a, b),
            y,
            t_eval=ts,
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
        )
        out_t.append(ts)
        out_y.append(ode.y)
        y = ode.y[:, -1]
    return np.concatenate(out_t), np.concatenate(out_y, axis=1)


@pytest.mark.parametrize("lateral", [False, True])
def test_plan_com_matches_ode_and_stays_bounded(lateral):
    rng = np.random.default_rng(5 + lateral)
    for _ in range(3):
        lip = Lipm(rng.uniform(0.5, 0.9))
        kw = {
            **BASE,
            "com_pos": rng.uniform(-0.05, 0.05),
            "com_vel": rng.uniform(-0.3, 0.3),
            "period": rng.uniform(0.7, 1.3),
            "t0": rng.uniform(0, 3),
            "lateral": lateral,
        }
        if lateral:
            kw["single_support_length"] = 0.0
        sol = solve_step_length(lip, **kw)
        w = lip.omega
        # the boundedness condition holds by quadrature
        assert quad_xu0(sol, w) == pytest.approx(kw["com_pos"] + kw["com_vel"] / w, abs=1e-9)
        # the closed-form CoM against the ODE from the plan's initial state (the measured one)
        ts, ys = ode_through_plan(sol, w, [kw["com_pos"], kw["com_vel"]])
        pos, vel = sol.com(ts)
        np.testing.assert_allclose(ys[0], pos, atol=1e-6)
        np.testing.assert_allclose(ys[1], vel, atol=1e-6)
        # the integrated state reaches x_u = final ZMP at the end of the plan: bounded from there on
        xu_end = ys[0, -1] + ys[1, -1] / w
        assert xu_end == pytest.approx(float(sol.zmp_trajectory.final[0]), abs=1e-6)
        # 20 s past the last step: windows of 1 s integrated from the closed-form state
        t_end = sol.zmp_trajectory.end
        for a in np.arange(t_end, t_end + 20.0, 1.0):
            p0, v0 = sol.com(a)
            pf = float(sol.zmp_trajectory.final[0])
            win = solve_ivp(
                lambda t, s, w=w, pf=pf: [s[1], w * w * (s[0] - pf)],
                (a, a + 1.0),
                [float(p0), float(v0)],
                rtol=1e-12,
                atol=1e-13,
            )
            p1, v1 = sol.com(a + 1.0)
            assert win.y[0, -1] == pytest.approx(float(p1), abs=1e-9)
            assert win.y[1, -1] == pytest.approx(float(v1), abs=1e-9)
        p_far, v_far = sol.com(t_end + 20.0)
        assert float(p_far) == pytest.approx(float(sol.zmp_trajectory.final[0]), abs=1e-6)
        assert abs(float(v_far)) < 1e-6


def test_affine_map_and_step_structure():
    lip = Lipm(0.59)
    sols = [solve_step_length(lip, **{**BASE, "com_vel": v}) for v in (0.1, 0.25)]
    alpha, beta = sols[0].affine
    for sol in sols:
        assert alpha + beta * sol.step_length == pytest.approx(sol.target, abs=1e-14)
        np.testing.assert_allclose(sol.shifts, sol.step_length)
        assert sol.footholds == pytest.approx(np.cumsum(np.full(3, 0.05 + sol.step_length)), abs=1e-14)
        for k, t in enumerate(sol.t0 + np.arange(1, 4) * 1.0):
            assert float(sol.zmp(t)) == pytest.approx(sol.footholds[k], abs=1e-12)
    # the slope of the map, from two solutions: Δ target = β Δ step
    d_target = sols[1].target - sols[0].target
    assert d_target == pytest.approx(beta * (sols[1].step_length - sols[0].step_length), rel=1e-12)


def test_lateral_alternates_between_feet():
    lip = Lipm(0.59)
    # left stance at y = 0.1 and a CoM drifting right: the ZMP next moves right (Δy < 0)
    sol = solve_step_length(
        lip,
        **{**BASE, "single_support_length": 0.0, "com_pos": 0.0, "com_vel": 0.39, "zmp0": 0.1},
        lateral=True,
    )
    assert sol.step_length < 0
    np.testing.assert_allclose(sol.shifts, sol.step_length * np.array([1, -1, 1]))
    np.testing.assert_allclose(sol.footholds[1], 0.1, atol=1e-14)


def test_fast_trajectories_equal_generic_closed_form():
    """The cached linear maps give the same CoM as BoundedCom.from_zmp on the same ZMP."""
    rng = np.random.default_rng(3)
    lip = Lipm(0.7)
    model = case2_model(4, 0.9, 0.2, lip.omega)
    theta = rng.normal(scale=0.2, size=(model.n_theta, 2))
    xs0 = rng.normal(scale=0.1, size=2)
    zmp_fast, com_fast = model.trajectories_theta(1.5, xs0, theta)
    coeffs = np.stack([model.zmp_coeffs(theta[:, d])[0] for d in range(2)], axis=-1)
    final = np.array([model.zmp_coeffs(theta[:, d])[1] for d in range(2)])
    zmp = PiecewiseZmp(1.5 + model.offsets, coeffs, final)
    com = BoundedCom.from_zmp(zmp, lip.omega, stable0=xs0)
    ts = np.linspace(1.5, 1.5 + model.offsets[-1] + 2, 200)
    np.testing.assert_allclose(zmp_fast(ts), zmp(ts), atol=1e-13)
    for a, b in zip(com_fast(ts), com(ts), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


@pytest.mark.parametrize(
    ("override", "name"),
    [
        ({"period": 0.0}, "period"),
        ({"period": -1.0}, "period"),
        ({"double_support_ratio": 0.0}, "double_support_ratio"),
        ({"double_support_ratio": 1.0}, "double_support_ratio"),
        ({"n_steps": 0}, "n_steps"),
        ({"com_pos": math.nan}, "com_pos"),
        ({"com_vel": math.inf}, "com_vel"),
        ({"zmp0": math.nan}, "zmp0"),
        ({"single_support_length": math.inf}, "single_support_length"),
        ({"t0": math.nan}, "t0"),
    ],
)
def test_bad_inputs(override, name):
    with pytest.raises(InvalidParameterError, match=name) as info:
        solve_step_length(Lipm(0.59), **{**BASE, **override})
    assert isinstance(info.value, ValueError) and "must be" in str(info.value)


def test_physical_bounds_of_solve_step_length():
    """Issue 13 items 12, 13: n_steps = 10**9 exhausted 24 GB; r = 0.999999 returned -12467 m."""
    from lipm_opt import InvalidParameterError, Lipm, solve_step_length

    lip = Lipm(0.59)
    args = dict(period=1.0, double_support_ratio=0.1, single_support_length=0.05, n_steps=3)
    state = dict(com_pos=0.0, com_vel=0.1, zmp0=0.0)
    for override, pattern in (
        ({"n_steps": 10**9}, r"^n_steps must be an integer in \[1, 200\]"),
        ({"n_steps": True}, r"^n_steps must be an integer"),
        ({"double_support_ratio": 0.999999}, r"^double_support_ratio must be small enough"),
        ({"period": 1e308}, r"^period must be a finite number in \[0.05, 10\] s"),
        ({"single_support_length": 1e308}, r"^single_support_length must be .* \[-1, 1\] m"),
        ({"com_pos": 1e308}, r"^com_pos must be .* \[-1000, 1000\] m"),
        ({"com_vel": "0.1"}, r"^com_vel must be"),
    ):
        with pytest.raises(InvalidParameterError, match=pattern):
            solve_step_length(lip, **{**args, **state, **override})
    # At the end of the allowed range (speed d_ss / (T (1 - r)) = 10 m/s) the answer is finite.
    sol = solve_step_length(lip, **{**args, **state, "double_support_ratio": 0.995})
    assert np.isfinite(sol.step_length) and np.all(np.isfinite(sol.footholds))
