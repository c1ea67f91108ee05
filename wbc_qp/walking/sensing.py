"""The ZMP of the feet's force-torque sensors (thesis 2.1), from the wrenches in the sole frames.

With the ground reaction force ``f`` and moment ``τ`` about the sole frame origin (which lies in
the sole plane), both in the sole frame, the foot's ZMP (centre of pressure) in the sole plane is

    p = (-τ_y / f_z, τ_x / f_z, 0),

the moment-free point of (2.1); in the world it is ``R_sole p + p_sole``. The combined ZMP of the
double support is the normal-force weighted mean of the feet in contact,
``(f_zL p_L + f_zR p_R) / (f_zL + f_zR)``. A foot is in contact when its normal force exceeds
the threshold.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FootZmp", "feet_zmp", "feet_zmp_floats", "measured_feet_zmp"]


class FootZmp(NamedTuple):
    """Per-foot normal forces (2,) [N], contact flags (2,), combined ZMP (3,) [m] (world; the
    midpoint of the soles when no foot is in contact: check ``contact.any()``)."""

    normal_force: np.ndarray
    contact: np.ndarray
    zmp: np.ndarray


def feet_zmp(
    wrenches: np.ndarray, rotations: np.ndarray, positions: np.ndarray, threshold: float
) -> FootZmp:
    """ZMP (2.1) of two feet from their wrenches (2, 6) in the sole frames, the sole frames'
    world rotations (2, 3, 3) and origins (2, 3) [m], and the contact ``threshold`` [N]."""
    fz = wrenches[:, 2]
    contact = fz > threshold
    inv = contact / np.maximum(fz, 1e-9)
    local = np.zeros((2, 3))
    local[:, 0] = -wrenches[:, 4] * inv
    local[:, 1] = wrenches[:, 3] * inv
    foot = positions + np.einsum("kij,kj->ki", rotations, local)
    weight = fz * contact
    total = float(weight.sum())
    zmp = weight @ foot / total if total > 0.0 else 0.5 * (positions[0] + positions[1])
    return FootZmp(fz, contact, zmp)


def feet_zmp_floats(
    wrenches: list[list[float]],
    rotations: tuple[list[list[float]], list[list[float]]],
    positions: tuple[list[float], list[float]],
    threshold: float,
) -> tuple[float, float, bool, bool, float, float]:
    """:func:`feet_zmp` in plain floats (the per-tick form: numpy's per-call cost dominates on two
    feet): wrenches (2 x 6), sole rotations (2 x 3 x 3) and origins (2 x 3) [m] as nested lists.

    Returns (f_z left, f_z right [N], contact left, contact right, ZMP x, ZMP y [m]); the ZMP is
    the midpoint of the soles when no foot is in contact.
    """
    feet = []
    weights = []
    contacts = []
    for w, r, p in zip(wrenches, rotations, positions, strict=True):
        fz = w[2]
        c = fz > threshold
        inv = 1.0 / max(fz, 1e-9) if c else 0.0
        lx, ly = -w[4] * inv, w[3] * inv
        (r00, r01, r02), (r10, r11, r12), _ = r
        feet.append((p[0] + (r00 * lx + r01 * ly + r02 * 0.0), p[1] + (r10 * lx + r11 * ly + r12 * 0.0)))
        weights.append(fz * c)
        contacts.append(c)
    (fl, fr), (cl, cr) = weights, contacts
    total = fl + fr
    if total > 0.0:
        (xl, yl), (xr, yr) = feet
        zx, zy = (fl * xl + fr * xr) / total, (fl * yl + fr * yr) / total
    else:
        (pl, pr) = positions
        zx, zy = 0.5 * (pl[0] + pr[0]), 0.5 * (pl[1] + pr[1])
    return wrenches[0][2], wrenches[1][2], cl, cr, zx, zy


def measured_feet_zmp(
    wrenches: object,
    sole_rotation: dict[str, np.ndarray],
    sole_position: dict[str, np.ndarray],
    threshold: float,
) -> tuple[float, float, bool, bool, float, float]:
    """:func:`feet_zmp_floats` of a measurement's foot wrenches (2, 6) and the soles' world
    rotations and origins [m] by side (a :class:`~wbc_qp.configuration.Configuration`'s)."""
    return feet_zmp_floats(
        np.asarray(wrenches, dtype=float).tolist(),
        (sole_rotation["left"].tolist(), sole_rotation["right"].tolist()),
        (sole_position["left"].tolist(), sole_position["right"].tolist()),
        threshold,
    )
