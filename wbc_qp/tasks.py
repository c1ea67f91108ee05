"""Tasks of the whole-body controller (3.34, 4.8, 4.12) in the pink/mink shape.

A task has an error e (its dimension), a gain matrix K [1/s] and a weight w. It commands the
task-space velocity ``v = v_ff + K e`` and, given its Jacobian J (dim x 12), turns it into the
weighted least-squares objective ``1/2 |J x - v|_W^2`` returned as :class:`Objective` (H, c):
``H = J^T W J``, ``c = -J^T W v``.

Errors, in the thesis' conventions:

* position (CoM, swing foot): ``e = P_ref - P`` [m] (3.34);
* orientation (swing foot, torso): ``e = -u λ`` with u λ = ``log3(R_ref^T R)``, the rotation from the
  reference to the actual orientation expressed in the reference frame [rad] (3.34). The commanded
  world angular velocity is ``ω = R_ref K e`` (3.34, 4.8): the thesis writes R_ref^{-1} for the map
  from reference-frame to world coordinates; with R_ref the world orientation of the reference
  frame (as here) that map is R_ref itself. Taken literally, R_ref^{-1} diverges for the foot
  reference (4.5) (a 90° rotation), see the tests. Both coincide for the identity references (4.6).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import WbcInputError


class Objective(NamedTuple):
    """Quadratic objective ``1/2 x^T H x + c^T x`` over the joint velocities [rad/s]."""

    H: np.ndarray
    c: np.ndarray


def as_gain_matrix(name: str, gain: float | np.ndarray, dim: int) -> np.ndarray:
    """A gain given as scalar, diagonal (dim,) or full (dim, dim) matrix, as (dim, dim) [1/s]."""
    g = np.asarray(gain, dtype=float)
    if g.ndim == 0:
        g = np.full(dim, float(g))
    if g.shape == (dim,):
        g = np.diag(g)
    if g.shape != (dim, dim) or not np.all(np.isfinite(g)):
        raise WbcInputError(
            f"{name} must be a finite scalar, ({dim},) or ({dim}, {dim}) array, got {g.shape}"
        )
    if np.any(np.linalg.eigvals(0.5 * (g + g.T)).real < 0.0):
        raise WbcInputError(f"{name} must be positive semi-definite (gains >= 0 [1/s])")
    return g


def as_weight_vector(name: str, weight: float | np.ndarray, dim: int) -> np.ndarray:
    """A task weight as a positive (dim,) vector."""
    w = np.asarray(weight, dtype=float)
    if w.ndim == 0:
        w = np.full(dim, float(w))
    if w.shape != (dim,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise WbcInputError(
            f"{name} must be a finite scalar or ({dim},) array with entries in (0, inf), got {w}"
        )
    return w


def least_squares_objective(jacobian: np.ndarray, velocity: np.ndarray, weight: np.ndarray) -> Objective:
    """``1/2 |J x - v|_W^2`` as (H, c) with W = diag(weight)."""
    jw = jacobian.T * weight
    return Objective(jw @ jacobian, -(jw @ velocity))


class Task:
    """Base task: commanded velocity ``v = v_ff + K e`` and its least-squares objective."""

    dim: int = 3

    def __init__(
        self, gain: float | np.ndarray, weight: float | np.ndarray = 1.0, name: str = "task"
    ) -> None:
        self.name = name
        self.gain = as_gain_matrix(f"{name}.gain", gain, self.dim)
        self.weight = as_weight_vector(f"{name}.weight", weight, self.dim)

    def velocity(self, error: np.ndarray, feedforward: np.ndarray | None = None) -> np.ndarray:
        """Commanded task velocity ``v_ff + K e`` (3.34)."""
        v = self.gain @ error
        return v if feedforward is None else v + feedforward

    def objective(self, jacobian: np.ndarray, velocity: np.ndarray) -> Objective:
        """Weighted least-squares objective of tracking ``velocity`` with ``jacobian`` (dim x n)."""
        return least_squares_objective(jacobian, velocity, self.weight)


class PositionTask(Task):
    """A point (CoM or a frame origin) tracking a world position: ``e = P_ref - P`` [m] (3.34)."""

    dim = 3

    @staticmethod
    def error(position: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Position error [m]."""
        return target - position


class ComTask(PositionTask):
    """The CoM task (3.34, 4.8); (4.12) replaces its x, y rows by the stabilizer's velocity.

    Default gains K_po[0:3] = diag(150, 100, 75) from (A.1).
    """

    def __init__(
        self, gain: float | np.ndarray = (150.0, 100.0, 75.0), weight: float | np.ndarray = 1.0
    ) -> None:
        super().__init__(gain, weight, name="com")

    def velocity_with_command(self, error: np.ndarray, xy_velocity: np.ndarray | None) -> np.ndarray:
        """(4.12): ``(ẋ_c, ẏ_c, (K e)_z)`` if a stabilizer command is given, else ``K e`` (4.8)."""
        v = self.gain @ error
        if xy_velocity is not None:
            v[0:2] = xy_velocity
        return v


class OrientationTask(Task):
    """A frame orientation tracking ``R_ref`` (swing foot or torso) (3.34, 4.8).

    Error ``e = -u λ = -log3(R_ref^T R)`` [rad] in the reference frame; commanded world angular
    velocity ``ω = R_ref (K e) + ω_ff`` [rad/s].
    """

    dim = 3

    @staticmethod
    def error(rotation: np.ndarray, target: np.ndarray) -> np.ndarray:
        """``-u λ`` of (3.34) [rad], expressed in the reference frame."""
        return -pin.log3(target.T @ rotation)

    def world_velocity(
        self, rotation: np.ndarray, target: np.ndarray, feedforward: np.ndarray | None = None
    ) -> np.ndarray:
        """World angular velocity command ``R_ref K (-u λ) (+ ω_ff)`` [rad/s]."""
        w = target @ (self.gain @ self.error(rotation, target))
        return w if feedforward is None else w + feedforward
