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
