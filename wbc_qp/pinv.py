"""The thesis' baseline: resolve the stacked task velocities by the pseudo-inverse (3.33, 4.12).

``J^† = J^T (J J^T)^{-1}`` (3.33); for the 12 x 12 stack of (4.13) it is the inverse, evaluated by an
LU solve (same result, cheaper and better conditioned than forming J J^T). The damped variant
``(J^T W J + μ I)^{-1} J^T W v`` stays bounded near singular postures (straight knee); with μ = 0 and
a square invertible J it equals the plain inverse for any positive weights W.

(4.12): ``δq = J^† v δt`` and ``q_ref^{k+1} = q^k + δq``.
"""

from __future__ import annotations

import numpy as np

from .exceptions import SingularJacobianError, WbcInputError, check_positive


def pseudo_inverse(jacobian: np.ndarray) -> np.ndarray:
    """``J^T (J J^T)^{-1}`` (3.33) of a full-row-rank J (m x n, m <= n)."""
    j = np.asarray(jacobian, dtype=float)
    if j.ndim != 2 or j.shape[0] > j.shape[1]:
        raise WbcInputError(f"jacobian must be an (m, n) array with m <= n, got {j.shape}")
    try:
        return j.T @ np.linalg.inv(j @ j.T)
    except np.linalg.LinAlgError as exc:
        raise SingularJacobianError(f"J J^T is singular ({exc})", j, 0.0) from exc


def pinv_velocity(jacobian: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Joint velocities ``J^† v`` (3.32) [rad/s]; an LU solve when J is square."""
    if jacobian.shape[0] == jacobian.shape[1]:
        try:
            return np.linalg.solve(jacobian, velocity)
        except np.linalg.LinAlgError as exc:
            raise SingularJacobianError(f"task Jacobian is singular ({exc})", jacobian, 0.0) from exc
    return pseudo_inverse(jacobian) @ velocity


def damped_velocity(
    jacobian: np.ndarray, velocity: np.ndarray, damping: float, weight: np.ndarray | None = None
) -> np.ndarray:
    """Damped weighted least squares ``(J^T W J + μ I)^{-1} J^T W v`` [rad/s].

    Args:
        jacobian: task Jacobian (m x n).
        velocity: commanded task velocity (m,).
        damping: μ >= 0, in the units of the weighted objective per (rad/s)^2.
        weight: W diagonal (m,), default ones.
    """
    mu = check_positive("damping", damping, allow_zero=True)
    jw = jacobian.T if weight is None else jacobian.T * weight
    h = jw @ jacobian
    h.flat[:: h.shape[0] + 1] += mu
    try:
        return np.linalg.solve(h, jw @ velocity)
    except np.linalg.LinAlgError as exc:
        raise SingularJacobianError(
            f"J^T W J + μ I is singular with μ = {mu} ({exc})", jacobian, mu
        ) from exc


def pinv_increment(jacobian: np.ndarray, velocity: np.ndarray, gain_time: float) -> np.ndarray:
    """δq of (4.12): ``J^† v δt`` [rad], δt = ``gain_time`` [s]."""
    return pinv_velocity(jacobian, velocity) * check_positive("gain_time", gain_time)
