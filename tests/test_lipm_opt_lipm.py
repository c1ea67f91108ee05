"""Lipm (2.9 to 2.14): coordinate change, state matrices, bad inputs."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lipm_opt import InvalidParameterError, Lipm


def test_omega_and_state_matrices():
    lip = Lipm(0.59, 9.81)
    assert lip.omega == pytest.approx(math.sqrt(9.81 / 0.59), rel=1e-15)
    a, b = lip.state_matrices
    # (2.10): the LIPM with a constant ZMP p integrated by solve_ivp against expm-free closed form
    p, x0, v0, t = 0.03, 0.01, 0.2, 0.7
    sol = solve_ivp(lambda _, s: a @ s + b * p, (0, t), [x0, v0], rtol=1e-12, atol=1e-14)
    w = lip.omega
    exact = p + (x0 - p) * math.cosh(w * t) + v0 / w * math.sinh(w * t)
    assert sol.y[0, -1] == pytest.approx(exact, abs=1e-10)


def test_decoupling_roundtrip_and_dynamics():
    rng = np.random.default_rng(1)
    lip = Lipm(0.8)
    pos, vel = rng.normal(size=5), rng.normal(size=5)
    xu, xs = lip.unstable(pos, vel), lip.stable(pos, vel)
    back_pos, back_vel = lip.com_from_components(xu, xs)
    np.testing.assert_allclose(back_pos, pos, atol=1e-15)
    np.testing.assert_allclose(back_vel, vel, atol=1e-14)
    # (2.14): d/dt x_u = ω (x_u - p) follows from (2.9) and (2.12)
    p = rng.normal(size=5)
    acc = lip.acceleration(pos, p)
    np.testing.assert_allclose(vel + acc / lip.omega, lip.omega * (xu - p), atol=1e-13)
    np.testing.assert_allclose(lip.zmp(pos, acc), p, atol=1e-14)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"height": 0.0}, "height"),
        ({"height": -1.0}, "height"),
        ({"height": math.nan}, "height"),
        ({"height": math.inf}, "height"),
        ({"height": 1e-320}, "height"),  # gave omega = inf
        ({"height": 1e308}, "height"),
        ({"height": True}, "height"),
        ({"height": "0.59"}, "height"),
        ({"height": 0.5, "gravity": 0.0}, "gravity"),
        ({"height": 0.5, "gravity": math.nan}, "gravity"),
        ({"height": 0.5, "gravity": 1e308}, "gravity"),
        ({"height": 0.5, "gravity": False}, "gravity"),
    ],
)
def test_bad_inputs(kwargs, name):
    with pytest.raises(InvalidParameterError, match=name) as info:
        Lipm(**kwargs)
    assert isinstance(info.value, ValueError)
    rng = "[0.01, 10] m" if name == "height" else "[0.1, 100] m/s^2"
    assert f"{name} must be a finite number in {rng}" in str(info.value)


def test_physical_range_ends_give_finite_omega():
    for h, g in ((0.01, 100.0), (10.0, 0.1)):
        assert Lipm(h, g).omega == pytest.approx(math.sqrt(g / h), rel=1e-15)
