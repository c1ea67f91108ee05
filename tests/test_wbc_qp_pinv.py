"""The pseudo-inverse baseline (3.33, 4.12) and its damped variant against least squares."""

from __future__ import annotations

import numpy as np
import pytest

from wbc_qp import (
    SingularJacobianError,
    WbcInputError,
    damped_velocity,
    pinv_increment,
    pinv_velocity,
    pseudo_inverse,
)


def test_pseudo_inverse_3_33_matches_svd_pinv() -> None:
    rng = np.random.default_rng(0)
    j = rng.normal(size=(9, 12))
    assert np.abs(pseudo_inverse(j) - np.linalg.pinv(j)).max() <= 1e-10
    sq = rng.normal(size=(12, 12))
    assert np.abs(pseudo_inverse(sq) - np.linalg.inv(sq)).max() <= 1e-9


def test_pinv_velocity_solves_the_stack() -> None:
    rng = np.random.default_rng(1)
    j, v = rng.normal(size=(12, 12)), rng.normal(size=12)
    assert np.abs(j @ pinv_velocity(j, v) - v).max() <= 1e-10
    jw, vw = rng.normal(size=(9, 12)), rng.normal(size=9)
    ref = np.linalg.lstsq(jw, vw, rcond=None)[0]  # minimum-norm solution
    assert np.abs(pinv_velocity(jw, vw) - ref).max() <= 1e-10
    assert np.allclose(pinv_increment(j, v, 0.008), 0.008 * pinv_velocity(j, v))


def test_damped_velocity_is_the_augmented_least_squares() -> None:
    rng = np.random.default_rng(2)
    j, v = rng.normal(size=(12, 12)), rng.normal(size=12)
    w = rng.uniform(1.0, 100.0, 12)
    mu = 0.3
    a = np.vstack([np.sqrt(w)[:, None] * j, np.sqrt(mu) * np.eye(12)])
    b = np.r_[np.sqrt(w) * v, np.zeros(12)]
    ref = np.linalg.lstsq(a, b, rcond=None)[0]
    assert np.abs(damped_velocity(j, v, mu, w) - ref).max() <= 1e-10
    # μ = 0 and a square invertible J: the plain inverse, whatever the weights
    assert np.abs(damped_velocity(j, v, 0.0, w) - np.linalg.solve(j, v)).max() <= 1e-8


def test_damping_keeps_a_singular_stack_bounded() -> None:
    j = np.eye(12)
    j[5, 5] = 0.0
    v = np.ones(12)
    with pytest.raises(SingularJacobianError):
        pinv_velocity(j, v)
    x = damped_velocity(j, v, 1e-2)
    assert np.isfinite(x).all() and x[5] == 0.0 and abs(x[0] - 1.0 / 1.01) <= 1e-12
    with pytest.raises(WbcInputError, match="damping"):
        damped_velocity(j, v, -1.0)
    with pytest.raises(WbcInputError, match="gain_time"):
        pinv_increment(np.eye(12), v, 0.0)
