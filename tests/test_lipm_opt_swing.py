"""Swing foot quintics (tables 4.3 and 4.4): boundary values, apex, derivatives, bad inputs."""

import math

import numpy as np
import pytest

from lipm_opt import InvalidParameterError, quintic_swing


def test_boundary_values_tables_4_3_and_4_4():
    start, landing = (-0.2, -0.1, 0.0), (0.25, -0.12)
    sw = quintic_swing(start, landing, t0=1.0, duration=0.9, height=0.05)
    p, v, a = sw(np.array([1.0, 1.45, 1.9]))
    np.testing.assert_allclose(p[0], start, atol=1e-15)
    np.testing.assert_allclose(p[2], [0.25, -0.12, 0.0], atol=1e-13)
    assert p[1, 2] == pytest.approx(0.05, abs=1e-14)  # apex h_sw at mid-swing
    np.testing.assert_allclose(v[[0, 2]], 0.0, atol=1e-12)  # zero velocity at lift-off and touchdown
    np.testing.assert_allclose(a[[0, 2]], 0.0, atol=1e-11)
    assert v[1, 2] == pytest.approx(0.0, abs=1e-12) and a[1, 2] == pytest.approx(0.0, abs=1e-11)
    # x, y move monotonically, z stays within [0, h_sw]
    ts = np.linspace(1.0, 1.9, 301)
    pos = sw(ts)[0]
    assert np.all(np.diff(pos[:, 0]) >= -1e-15) and np.all(np.diff(pos[:, 1]) <= 1e-15)
    assert pos[:, 2].min() >= -1e-15 and pos[:, 2].max() <= 0.05 + 1e-15
    # after touchdown the foot stays at the landing point
    p_after, v_after, _ = sw(np.array([2.0, 5.0]))
    np.testing.assert_allclose(p_after, [[0.25, -0.12, 0.0]] * 2, atol=1e-13)
    np.testing.assert_allclose(v_after, 0.0, atol=1e-12)
    assert sw.touchdown == pytest.approx(1.9)


def test_derivatives_against_finite_differences_and_yaw():
    sw = quintic_swing(
        (0.0, 0.1, 0.02),
        (0.4, 0.12, 0.01),
        0.0,
        0.8,
        0.06,
        start_vel=(0.1, 0.0, 0.05),
        start_acc=(0.0, 0.2, 0.0),
        start_yaw=0.1,
        landing_yaw=0.4,
    )
    ts = np.linspace(0.01, 0.79, 40)
    ts = ts[np.abs(ts - 0.4) > 1e-3]
    h = 1e-6
    _, v, a = sw(ts)
    np.testing.assert_allclose((sw(ts + h)[0] - sw(ts - h)[0]) / (2 * h), v, atol=1e-7)
    np.testing.assert_allclose((sw(ts + h)[1] - sw(ts - h)[1]) / (2 * h), a, atol=1e-6)
    v0, a0 = sw(0.0)[1:]
    np.testing.assert_allclose(v0[0], [0.1, 0.0, 0.05], atol=1e-14)
    np.testing.assert_allclose(a0[0], [0.0, 0.2, 0.0], atol=1e-13)
    assert sw(0.8)[0][0, 2] == pytest.approx(0.01, abs=1e-13)  # landing height from the landing point
    assert sw(0.4)[0][0, 2] == pytest.approx(0.07, abs=1e-13)
    yaw, rate, acc = sw.yaw(np.array([0.0, 0.8]))
    np.testing.assert_allclose(yaw, [0.1, 0.4], atol=1e-13)
    np.testing.assert_allclose(rate, 0.0, atol=1e-12)
    np.testing.assert_allclose(acc, 0.0, atol=1e-11)
    _, r_, _ = sw.yaw(ts)
    np.testing.assert_allclose((sw.yaw(ts + h)[0] - sw.yaw(ts - h)[0]) / (2 * h), r_, atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"duration": 0.0}, "duration"),
        ({"duration": -0.5}, "duration"),
        ({"height": -0.01}, "height"),
        ({"height": math.nan}, "height"),
        ({"start": (0.0, math.nan, 0.0)}, "start"),
        ({"start": (0.0, 0.0)}, "start"),
        ({"landing": (math.inf, 0.0)}, "landing"),
        ({"t0": math.nan}, "t0"),
        ({"landing_yaw": math.inf}, "landing_yaw"),
    ],
)
def test_bad_inputs(kwargs, name):
    base = {"start": (0.0, 0.0, 0.0), "landing": (0.3, 0.0), "t0": 0.0, "duration": 0.9, "height": 0.05}
    with pytest.raises(InvalidParameterError, match=name):
        quintic_swing(**{**base, **kwargs})
    sw = quintic_swing(**base)
    with pytest.raises(InvalidParameterError, match="t must be"):
        sw(-0.1)


def test_swing_duration_range():
    """Issue 13 item 13: duration = 1e-300 returned NaN."""
    from lipm_opt import InvalidParameterError, quintic_swing

    for bad in (1e-300, 0.0, 1e308, True, "0.9"):
        with pytest.raises(
            InvalidParameterError, match=r"^duration must be a finite number in \[0.001, 10\] s"
        ):
            quintic_swing((0.0, 0.0, 0.0), (0.2, 0.0), 0.0, bad, 0.05)
    sw = quintic_swing((0.0, 0.0, 0.0), (0.2, 0.0), 0.0, 1e-3, 0.05)
    p, _, _ = sw.evaluate(np.array([0.0, 5e-4, 1e-3]))
    np.testing.assert_allclose(p[:, 2], [0.0, 0.05, 0.0], atol=1e-12)
    np.testing.assert_allclose(p[:, 0], [0.0, 0.1, 0.2], atol=1e-12)  # symmetric quintic


@pytest.mark.parametrize("cruise", [0.2, 0.5, 0.9])
def test_cruise_swing_against_quadrature(cruise):
    """The cruise variant: boundary values, the acceleration integrated twice by quadrature
    (scipy.integrate.quad) gives the velocity and the position, the horizontal speed is constant
    over the middle fraction c, and from rest its peak is 2 D / (T_sw (1 + c)) against the
    quintic's 1.875 D / T_sw (table 4.3); z is the quintic's (table 4.4)."""
    from scipy.integrate import quad

    start, v0, a0 = np.array([0.1, 0.2, 0.0]), np.array([0.3, -0.1, 0.2]), np.array([1.5, 0.4, 0.0])
    land, t0, dur = np.array([0.9, 0.05]), 2.0, 0.63
    sw = quintic_swing(
        start, land, t0, dur, 0.05, start_vel=v0, start_acc=a0, start_yaw=0.1, landing_yaw=0.3,
        cruise=cruise,
    )  # fmt: skip
    p, v, a = sw.evaluate(np.array([t0, t0 + dur]))
    np.testing.assert_allclose(p[0], start, atol=1e-12)
    np.testing.assert_allclose(v[0], v0, atol=1e-12)
    np.testing.assert_allclose(a[0], a0, atol=1e-9)
    np.testing.assert_allclose(p[1], [*land, 0.0], atol=1e-12)
    np.testing.assert_allclose(v[1], 0.0, atol=1e-9)
    np.testing.assert_allclose(a[1], 0.0, atol=1e-7)
    yaw, rate, _ = sw.yaw(np.array([t0, t0 + dur]))
    np.testing.assert_allclose(yaw, [0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(rate, 0.0, atol=1e-9)
    ramp = 0.5 * (1.0 - cruise) * dur
    breaks = [t0 + ramp, t0 + 0.5 * dur, t0 + dur - ramp]
    for t in (t0 + 0.1 * dur, t0 + 0.4 * dur, t0 + 0.55 * dur, t0 + 0.9 * dur, t0 + dur):
        for axis in range(2):
            acc = lambda s, k=axis: float(sw.evaluate(s)[2][0, k])  # noqa: E731
            vel = lambda s, k=axis: float(sw.evaluate(s)[1][0, k])  # noqa: E731
            pts = [b for b in breaks if b < t]
            dv = quad(acc, t0, t, points=pts or None, limit=200)[0]
            dp = quad(vel, t0, t, points=pts or None, limit=200)[0]
            assert abs(v0[axis] + dv - sw.evaluate(t)[1][0, axis]) < 1e-9
            assert abs(start[axis] + dp - sw.evaluate(t)[0][0, axis]) < 1e-9
    cruise_times = np.linspace(t0 + ramp, t0 + dur - ramp, 7)
    vc = sw.evaluate(cruise_times)[1][:, :2]
    np.testing.assert_allclose(vc, np.broadcast_to(vc[0], vc.shape), atol=1e-12)
    q = quintic_swing(start, land, t0, dur, 0.05, start_vel=v0, start_acc=a0)
    ts = np.linspace(t0, t0 + dur, 41)
    np.testing.assert_allclose(sw.evaluate(ts)[0][:, 2], q.evaluate(ts)[0][:, 2], atol=1e-12)
    # From rest, a 0.8 m swing: the peak speed against the closed forms.
    rest = quintic_swing((0.0, 0.0, 0.0), (0.8, 0.0), 0.0, dur, 0.05, cruise=cruise)
    quint = quintic_swing((0.0, 0.0, 0.0), (0.8, 0.0), 0.0, dur, 0.05)
    fine = np.linspace(0.0, dur, 20001)
    assert abs(rest.evaluate(fine)[1][:, 0].max() - 2 * 0.8 / (dur * (1 + cruise))) < 1e-9
    assert abs(quint.evaluate(fine)[1][:, 0].max() - 1.875 * 0.8 / dur) < 1e-6
    # One time and an array of times give the same values (the scalar and vector paths).
    for t in fine[::997]:
        one, many = rest.evaluate(t)[0][0], rest.evaluate(np.array([t]))[0][0]
        np.testing.assert_allclose(one, many, atol=1e-12)


def test_cruise_out_of_range():
    for bad in (-0.1, 0.95, math.nan, True):
        with pytest.raises(InvalidParameterError, match=r"^cruise must be"):
            quintic_swing((0.0, 0.0, 0.0), (0.2, 0.0), 0.0, 0.6, 0.05, cruise=bad)


def test_planned_swing_keeps_the_speed_limit():
    """A gait with a swing speed limit: plan_step's swing stays the quintic (table 4.3) while its
    peak 1.875 D / T_sw is within the limit, else it cruises and its sampled peak speed is the
    limit (cruise fraction <= MAX_AUTO_CRUISE)."""
    from lipm_opt import GaitParameters, plan_step
    from lipm_opt.swing import MAX_AUTO_CRUISE, cruise_for_speed

    def peak(gait):
        plan = plan_step(gait, (0.0, 0.07), (0.0, 0.0), (0.0, 0.075), "left", (-0.2, -0.075, 0.0), 0.0)
        sw = plan.swing_trajectory
        ts = np.linspace(sw.t0, sw.touchdown, 20001)
        dist = float(np.hypot(*(sw.landing[:2] - sw.start[:2])))
        return float(np.hypot(*sw.evaluate(ts)[1][:, :2].T).max()), dist, sw.duration

    fast = {"period": 0.7, "step_length": 0.35, "step_width": 0.15, "velocity_policy": "thesis"}
    v_q, dist, dur = peak(GaitParameters(**fast))
    assert abs(v_q - 1.875 * dist / dur) < 1e-6
    v_free, _, _ = peak(GaitParameters(**fast, swing_speed_limit=10.0))
    assert abs(v_free - v_q) < 1e-12  # within the limit: the quintic
    limit = 0.8 * v_q
    v_c, _, _ = peak(GaitParameters(**fast, swing_speed_limit=limit))
    assert abs(v_c - limit) < 1e-6
    c = cruise_for_speed(dist, dur, limit)
    assert 1.0 / 15.0 < c < MAX_AUTO_CRUISE
    assert plan_step(
        GaitParameters(**fast, swing_speed_limit=limit), (0.0, 0.07), (0.0, 0.0), (0.0, 0.075),
        "left", (-0.2, -0.075, 0.0), 0.0,
    ).swing_trajectory.cruise == c  # fmt: skip
    assert abs(2.0 * dist / (dur * (1.0 + c)) - limit) < 1e-12
    # Far below the swing's needs: the cruise fraction stops at MAX_AUTO_CRUISE.
    v_cap, _, _ = peak(GaitParameters(**fast, swing_speed_limit=0.3 * v_q))
    assert abs(v_cap - 2.0 * dist / (dur * (1.0 + MAX_AUTO_CRUISE))) < 1e-6
    with pytest.raises(InvalidParameterError, match="swing_speed_limit"):
        GaitParameters(swing_speed_limit=0.0)
    with pytest.raises(InvalidParameterError, match="swing_cruise"):
        GaitParameters(swing_cruise=1.0)
