"""Typed errors of the whole-body controller.

Bad input raises :class:`WbcInputError` (a :class:`ValueError`) whose message names the parameter
and the allowed range. A QP that fails raises :class:`QpSolveError`, which carries the problem and
what was tried, so that the caller chooses its fallback (for example the pseudo-inverse).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .qp import QpProblem


class WbcInputError(ValueError):
    """An argument outside its allowed range (the message names it and the range)."""


class QpSolveError(RuntimeError):
    """The QP solver did not return a solution that passes the residual check.

    Attributes:
        problem: the :class:`~wbc_qp.qp.QpProblem` that was attempted.
        solver: solver name (``"osqp"``, ``"daqp"``, ...).
        status: the solver's status string.
        details: what was tried and measured (settings, residuals, iterations).
    """

    def __init__(
        self, message: str, problem: QpProblem, solver: str, status: str, details: dict[str, Any]
    ):
        super().__init__(message)
        self.problem = problem
        self.solver = solver
        self.status = status
        self.details = details


def check_finite_vector(name: str, value: Any, size: int) -> Any:
    """Return ``value`` as a float array of shape ``(size,)`` or raise :class:`WbcInputError`."""
    import numpy as np

    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise WbcInputError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise WbcInputError(f"{name} must be finite (no NaN/inf), got {arr}")
    return arr


def check_rotation(name: str, value: Any, tol: float = 1e-6) -> Any:
    """Return ``value`` as a 3x3 rotation matrix or raise :class:`WbcInputError`."""
    import numpy as np

    arr = np.asarray(value, dtype=float)
    if arr.shape != (3, 3) or not np.isfinite(arr).all():
        raise WbcInputError(f"{name} must be a finite 3x3 rotation matrix, got shape {arr.shape}")
    err = float(np.abs(arr.T @ arr - np.eye(3)).max())
    (a, b, c), (d, e, f), (g, h, i) = arr.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if err > tol or det <= 0.0:
        raise WbcInputError(
            f"{name} must be a rotation matrix (|R^T R - I| <= {tol}, det = +1); "
            f"|R^T R - I| = {err:.2e}, det = {det:.3f}"
        )
    return arr


def check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    """Return ``float(value)`` if it is finite and > 0 (>= 0 with ``allow_zero``), else raise."""
    import math

    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise WbcInputError(f"{name} must be finite and in {rng}, got {value!r}")
    return v


class SingularJacobianError(RuntimeError):
    """The task Jacobian is singular: the pseudo-inverse (3.33) does not exist.

    Attributes:
        jacobian: the matrix that was inverted.
        damping: the damping that was used (0 for the plain inverse).
    """

    def __init__(self, message: str, jacobian: Any, damping: float):
        super().__init__(message)
        self.jacobian = jacobian
        self.damping = damping
