"""Tasks (3.34, 4.8): errors, commanded velocities and (H, c) objectives."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc_qp import ComTask, Objective, OrientationTask, PositionTask, WbcInputError
from wbc_qp.tasks import least_squares_objective

R_FOOT_4_5 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # (4.5)


def test_orientation_error_is_minus_u_lambda_in_reference_frame() -> None:
    rng = np.random.default_rng(0)
    r_ref = pin.exp3(rng.normal(size=3))
    ul = np.array([0.1, -0.2, 0.05])  # rotation from reference to actual, in the reference frame
    r = r_ref @ pin.exp3(ul)
    assert np.abs(OrientationTask.error(r, r_ref) + ul).max() <= 1e-12


def _integrate_orientation(
    task: OrientationTask, r_ref: np.ndarray, e0: np.ndarray, t: float, literal: bool
):
    """Integrate dR/dt = [ω]x R with the task's ω; returns the error -uλ at the end."""
    dt = 1e-5
    r = r_ref @ pin.exp3(-e0)
    for _ in range(round(t / dt)):
        if literal:  # (3.34) read literally: R_ref^{-1} K (-uλ)
            w = r_ref.T @ (task.gain @ task.error(r, r_ref))
        else:
            w = task.world_velocity(r, r_ref)
        r = pin.exp3(w * dt) @ r
    return task.error(r, r_ref)


def test_orientation_error_decays_with_the_gains_of_the_reference_axes() -> None:
    """Small errors: -uλ(t) = exp(-K t) (-uλ(0)) per axis of the reference frame, K = K_sw,or (A.1)."""
    task = OrientationTask((90.0, 90.0, 75.0))
    e0 = np.array([1e-3, -2e-3, 1.5e-3])
    t = 0.02
    e = _integrate_orientation(task, R_FOOT_4_5, e0, t, literal=False)
    expected = np.exp(-np.array([90.0, 90.0, 75.0]) * t) * e0
    assert np.abs(e - expected).max() <= 1e-2 * np.abs(expected).max()


def test_literal_inverse_reference_rotation_diverges_for_4_5() -> None:
    task = OrientationTask((90.0, 90.0, 75.0))
    e0 = np.array([1e-3, -2e-3, 1.5e-3])
    e = _integrate_orientation(task, R_FOOT_4_5, e0, 0.05, literal=True)
    assert np.linalg.norm(e) > 10 * np.linalg.norm(e0)


def test_com_task_replaces_xy_rows_by_the_stabilizer_command() -> None:
    task = ComTask()  # K_po CoM rows of (A.1)
    err = np.array([0.01, -0.02, 0.004])
    assert np.allclose(task.velocity_with_command(err, None), [1.5, -2.0, 0.3])
    assert np.allclose(task.velocity_with_command(err, np.array([0.2, -0.1])), [0.2, -0.1, 0.3])
    assert np.allclose(PositionTask.error(np.array([1.0, 2, 3]), np.array([1.5, 2, 2])), [0.5, 0, -1])


def test_objective_is_the_weighted_least_squares_of_the_task() -> None:
    """(H, c) against the normal equations of an explicitly weighted least-squares problem."""
    rng = np.random.default_rng(1)
    jac = rng.normal(size=(3, 12))
    vel = rng.normal(size=3)
    task = PositionTask(10.0, weight=(1.0, 4.0, 9.0))
    obj = task.objective(jac, vel)
    assert isinstance(obj, Objective)
    sw = np.sqrt(task.weight)[:, None]
    x = rng.normal(size=12)
    cost = 0.5 * np.sum((sw * (jac @ x[:, None] - vel[:, None])) ** 2)
    cost_qp = 0.5 * x @ obj.H @ x + obj.c @ x + 0.5 * np.sum(task.weight * vel**2)
    assert abs(cost - cost_qp) <= 1e-10 * max(1.0, cost)
    # stacking two tasks' objectives equals the objective of the stacked rows
    j2, v2 = rng.normal(size=(3, 12)), rng.normal(size=3)
    o2 = least_squares_objective(j2, v2, np.ones(3))
    stacked = least_squares_objective(
        np.vstack([jac, j2]), np.r_[vel, v2], np.r_[task.weight, np.ones(3)]
    )
    assert np.abs(obj.H + o2.H - stacked.H).max() <= 1e-12
    assert np.abs(obj.c + o2.c - stacked.c).max() <= 1e-12


def test_gains_and_weights_are_validated() -> None:
    with pytest.raises(WbcInputError, match="positive semi-definite"):
        PositionTask((-1.0, 1.0, 1.0))
    with pytest.raises(WbcInputError, match=r"weight must be .* \(0, inf\)"):
        PositionTask(1.0, weight=0.0)
    with pytest.raises(WbcInputError, match=r"gain must be"):
        PositionTask(np.ones(4))
    assert np.allclose(PositionTask(np.eye(3) * 2).gain, 2 * np.eye(3))
