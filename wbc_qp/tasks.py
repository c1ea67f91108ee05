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

from typing import Any, NamedTuple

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


# ---------------------------------------------------------------------- tasks as a stack
class TickContext:
    """What every stacked task may read at one control tick (filled by the controller).

    Attributes:
        config: the evaluated :class:`~wbc_qp.configuration.Configuration`.
        support: "left", "right" or "double".
        base: the foot fixed as the base of the chain ("left"/"right").
        other: the other foot (the swing foot, or the held foot in double support).
        stance: the stance-fixed Jacobians (:class:`~wbc_qp.jacobians.StanceJacobians`) of this tick.
        targets: the :class:`~wbc_qp.controller.WbcTargets` of this tick.
        control_period: time between ticks [s].
        previous_com_velocity: CoM velocity (x, y) commanded at the last tick [m/s].
    """

    __slots__ = (
        "base",
        "config",
        "control_period",
        "other",
        "previous_com_velocity",
        "stance",
        "support",
        "targets",
    )

    def __init__(
        self,
        config: Any,
        support: str,
        base: str,
        other: str,
        stance: Any,
        targets: Any,
        control_period: float = 1e-3,
        previous_com_velocity: np.ndarray | None = None,
    ) -> None:
        self.config, self.support, self.base, self.other = config, support, base, other
        self.stance, self.targets = stance, targets
        self.control_period = control_period
        self.previous_com_velocity = (
            np.zeros(2) if previous_com_velocity is None else previous_com_velocity
        )


class StackTask:
    """A task of the controller's stack: ``dim`` rows of ``1/2 w |J q̇ - v|²`` (pink/mink shape).

    Subclasses implement :meth:`fill` (write J (dim x 12) and v (dim,) into preallocated rows, no
    allocation per tick) and :meth:`weights` (per support). ``priority`` (0 = highest) are soft
    levels: the controller multiplies the weights of level p by ``priority_scale ** -p``
    (:class:`~wbc_qp.controller.WbcParameters`), so a lower level acts mostly where the higher
    ones leave freedom. :meth:`compute_objective` gives the task's own (H, c).
    """

    dim: int = 3
    name: str = "task"
    priority: int = 0

    def weights(self, support: str) -> np.ndarray:
        """Row weights (dim,) > 0 in this support phase."""
        raise NotImplementedError

    def fill(self, ctx: TickContext, jacobian: np.ndarray, velocity: np.ndarray) -> None:
        """Write this tick's Jacobian rows (dim x nj) [task unit per rad] and velocity (dim,)."""
        raise NotImplementedError

    def compute_objective(self, ctx: TickContext) -> Objective:
        """The task's weighted least-squares objective (H, c) at this tick."""
        nj = ctx.config.nj
        jac, vel = np.empty((self.dim, nj)), np.empty(self.dim)
        self.fill(ctx, jac, vel)
        return least_squares_objective(jac, vel, self.weights(ctx.support))


def _check_priority(priority: int) -> int:
    if isinstance(priority, bool) or not isinstance(priority, (int, np.integer)) or priority < 0:
        raise WbcInputError(f"priority must be an integer >= 0 (0 = highest), got {priority!r}")
    return int(priority)


class ComStackTask(StackTask):
    """CoM rows (3.34, 4.8, 4.12): ``v = K (P_ref - P_c)`` with the stabilizer's (ẋ_c, ẏ_c) on x, y.

    Args:
        gain: K_po CoM rows (x, y, z) [1/s] (A.1), z = k_zc of (4.16).
        weight: (x, y, z) weights.
    """

    dim = 3

    def __init__(
        self,
        gain: float | np.ndarray = (150.0, 100.0, 75.0),
        weight: float | np.ndarray = (1000.0, 1000.0, 100.0),
        priority: int = 0,
        name: str = "com",
    ) -> None:
        self.name = name
        self.task = ComTask(gain)
        self._k = np.diag(self.task.gain).copy() if _is_diagonal(self.task.gain) else None
        self.weight = as_weight_vector(f"{name}.weight", weight, 3)
        self.priority = _check_priority(priority)

    def weights(self, support: str) -> np.ndarray:
        return self.weight

    #: The Jacobian rows are ``ctx.stance.com`` (the controller may take them in place).
    stance_rows = slice(0, 3)

    def fill(self, ctx: TickContext, jacobian: np.ndarray, velocity: np.ndarray) -> None:
        self.fill_velocity(ctx, velocity)
        jacobian[:] = ctx.stance.com

    def fill_velocity(self, ctx: TickContext, velocity: np.ndarray) -> None:
        """The velocity rows of :meth:`fill` alone."""
        t = ctx.targets
        if self._k is not None:  # (in place: no temporaries)
            np.subtract(t.com_position, ctx.config.com, out=velocity)
            velocity *= self._k
        else:
            velocity[:] = self.task.gain @ (t.com_position - ctx.config.com)
        if t.com_xy_velocity is not None:
            velocity[0:2] = t.com_xy_velocity
        if t.com_velocity is not None:
            velocity += t.com_velocity


class FootStackTask(StackTask):
    """The non-base foot (6 rows: position, orientation) (3.34, 4.8).

    Single support: the swing foot tracks its reference with feed-forward ``targets.swing_velocity``.
    Double support: the same rows hold the second foot on its placement with the (high) ``hold``
    weights — a weighted least-squares term rather than an equality, so that the QP stays feasible
    whatever the joint limits allow (issue 10); with a square invertible stack and no active limit
    the solution is the same as with the equality.
    """

    dim = 6

    def __init__(
        self,
        position_gain: float | np.ndarray = (140.0, 140.0, 140.0),
        orientation_gain: float | np.ndarray = (90.0, 90.0, 75.0),
        swing_weight: tuple[float, float] = (100.0, 10.0),
        hold_weight: tuple[float, float] = (1e4, 1e3),
        priority: int = 0,
        name: str = "foot",
    ) -> None:
        self.name = name
        self.position = PositionTask(position_gain, name=f"{name}.position")
        self.orientation = OrientationTask(orientation_gain, name=f"{name}.orientation")
        self._kp = np.diag(self.position.gain).copy() if _is_diagonal(self.position.gain) else None
        self._ko = _diagonal_or_none(self.orientation.gain)
        self._w = {
            "swing": np.repeat(as_weight_vector(f"{name}.swing_weight", swing_weight, 2), 3),
            "hold": np.repeat(as_weight_vector(f"{name}.hold_weight", hold_weight, 2), 3),
        }
        self.priority = _check_priority(priority)

    def weights(self, support: str) -> np.ndarray:
        return self._w["hold" if support == "double" else "swing"]

    #: The Jacobian rows are ``ctx.stance.foot`` (the controller may take them in place).
    stance_rows = slice(3, 9)

    def fill(self, ctx: TickContext, jacobian: np.ndarray, velocity: np.ndarray) -> None:
        self.fill_velocity(ctx, velocity)
        jacobian[:] = ctx.stance.foot

    def fill_velocity(self, ctx: TickContext, velocity: np.ndarray) -> None:
        """The velocity rows of :meth:`fill` alone."""
        cfg, t = ctx.config, ctx.targets
        p_ref, r_ref = t.foot(ctx.other)
        e = p_ref - cfg.sole_position[ctx.other]
        velocity[0:3] = self._kp * e if self._kp is not None else self.position.gain @ e
        velocity[3:6] = _angular_command(cfg.sole_rotation[ctx.other], r_ref, self._ko, self.orientation)
        if t.swing_velocity is not None:  # (the walk sends zero in double support)
            velocity += t.swing_velocity


class TorsoStackTask(StackTask):
    """Torso orientation rows (3.34, 4.6): ``ω = R_ref K (-u λ)`` toward ``targets.torso_rotation``."""

    dim = 3

    def __init__(
        self,
        gain: float | np.ndarray = (55.0, 55.0, 55.0),
        weight: float | np.ndarray = 10.0,
        priority: int = 0,
        name: str = "torso",
    ) -> None:
        self.name = name
        self.task = OrientationTask(gain, name=name)
        self._k = _diagonal_or_none(self.task.gain)
        # isotropic K = k I: R_ref (-k log3(R_ref^T R)) = -k log3(R R_ref^T) (one product fewer)
        k = self._k
        self._k_iso = float(k[0]) if k is not None and k[0] == k[1] == k[2] else None
        self.weight = as_weight_vector(f"{name}.weight", weight, 3)
        self.priority = _check_priority(priority)

    def weights(self, support: str) -> np.ndarray:
        return self.weight

    #: The Jacobian rows are ``ctx.stance.torso_angular`` (the controller may take them in place).
    stance_rows = slice(9, 12)

    def fill(self, ctx: TickContext, jacobian: np.ndarray, velocity: np.ndarray) -> None:
        self.fill_velocity(ctx, velocity)
        jacobian[:] = ctx.stance.torso_angular

    def fill_velocity(self, ctx: TickContext, velocity: np.ndarray) -> None:
        """The velocity rows of :meth:`fill` alone."""
        if self._k_iso is not None:
            np.multiply(
                pin.log3(ctx.config.base_rotation.dot(ctx.targets.torso_rotation.T)),
                self._k_iso,
                out=velocity,
            )
            return
        velocity[:] = _angular_command(
            ctx.config.base_rotation, ctx.targets.torso_rotation, self._k, self.task
        )


class PostureStackTask(StackTask):
    """Joint posture rows: ``q̇ = K (q_posture - q)`` with J = I (nj rows) [rad/s].

    A regularisation with a meaning (pull toward a posture at rate K) rather than a bare
    ``μ |q̇|²``: with a small weight it fixes the directions no other task determines (singular
    postures) and leaves the others nearly untouched.

    Args:
        posture: joint angles [rad] (nj,).
        gain: K [1/s] >= 0 (0: a pure velocity damping, the ``μ |q̇|²`` term with μ = weight).
        weight: row weight(s) > 0.
    """

    def __init__(
        self,
        posture: np.ndarray,
        gain: float = 1.0,
        weight: float | np.ndarray = 1e-2,
        priority: int = 0,
        name: str = "posture",
    ) -> None:
        post = np.asarray(posture, dtype=float)
        if post.ndim != 1 or not np.isfinite(post).all():
            raise WbcInputError(f"{name}.posture must be a finite (nj,) array [rad], got {post.shape}")
        self.dim = post.shape[0]
        self.name = name
        self.posture = post
        g = float(gain)
        if not np.isfinite(g) or g < 0.0:
            raise WbcInputError(f"{name}.gain must be finite and in [0, inf) [1/s], got {gain!r}")
        self.gain = g
        self.weight = as_weight_vector(f"{name}.weight", weight, self.dim)
        self.priority = _check_priority(priority)

    def weights(self, support: str) -> np.ndarray:
        return self.weight

    def fill(self, ctx: TickContext, jacobian: np.ndarray, velocity: np.ndarray) -> None:
        if jacobian.shape[1] != self.dim:
            raise WbcInputError(
                f"{self.name}.posture must have {jacobian.shape[1]} joints, got {self.dim}"
            )
        velocity[:] = self.gain * (self.posture - ctx.config.q[7:])
        jacobian[:] = 0.0
        np.fill_diagonal(jacobian, 1.0)


def _is_diagonal(m: np.ndarray) -> bool:
    return bool(np.all(m == np.diag(np.diag(m))))


def _diagonal_or_none(m: np.ndarray) -> np.ndarray | None:
    """-diag(K) for a diagonal gain (the sign of e = -u λ folded in), else None."""
    return -np.diag(m) if _is_diagonal(m) else None


def _angular_command(
    rotation: np.ndarray, target: np.ndarray, neg_k: np.ndarray | None, task: OrientationTask
) -> np.ndarray:
    """:meth:`OrientationTask.world_velocity` without feed-forward, R_ref K (-u λ) [rad/s]."""
    if neg_k is None:
        return task.world_velocity(rotation, target)
    return target.dot(neg_k * pin.log3(target.T.dot(rotation)))  # (.dot: cheaper than @ here)
