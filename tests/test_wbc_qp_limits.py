"""Joint limits as bounds on qdot: feasible by construction, exact where the intervals overlap."""

from __future__ import annotations

import numpy as np
import pytest

from sim.robot import load_pinocchio, velocity_limit_vector
from wbc_qp import Bounds, JointLimits, WbcInputError

MODEL = load_pinocchio()
LO, HI = MODEL.lowerPositionLimit[7:].copy(), MODEL.upperPositionLimit[7:].copy()
VEL = velocity_limit_vector(MODEL)
GAIN_TIME, DT = 0.008, 0.001


def _expected_interval(lo: float, hi: float, anchor: float, half: float) -> tuple[float, float]:
    """Reference per joint: the overlap, or the reachable end nearest to the range."""
    a_lo, a_hi = anchor - half, anchor + half
    if a_hi < lo:
        return a_hi, a_hi
    if a_lo > hi:
        return a_lo, a_lo
    return max(lo, a_lo), min(hi, a_hi)


@pytest.mark.parametrize("mode", ["reference_rate", "increment", "none"])
def test_bounds_are_feasible_and_exact(mode: str) -> None:
    lim = JointLimits(LO, HI, VEL, velocity_mode=mode)
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(LO - 0.3, HI + 0.3)  # measured state, possibly outside the range
        prev = rng.uniform(LO - 0.01, HI + 0.01) if rng.random() < 0.8 else None
        b = lim.bounds(q, GAIN_TIME, DT, prev)
        assert np.all(b.lower <= b.upper)
        q_lo, q_hi = q + b.lower * GAIN_TIME, q + b.upper * GAIN_TIME
        for i in range(12):
            if mode == "none":
                exp = (LO[i], HI[i])
            elif mode == "increment":
                exp = _expected_interval(LO[i], HI[i], q[i], VEL[i] * GAIN_TIME)
            else:
                anchor = q[i] if prev is None else prev[i]
                exp = _expected_interval(LO[i], HI[i], anchor, VEL[i] * DT)
            assert abs(q_lo[i] - exp[0]) <= 1e-12 and abs(q_hi[i] - exp[1]) <= 1e-12


def test_kinematic_use_bounds_joint_velocity_by_the_limit() -> None:
    """With δt = dt and q_ref,prev = q, both velocity readings give |qdot| <= v_max."""
    q = 0.5 * (LO + HI)
    for mode in ("reference_rate", "increment"):
        b = JointLimits(LO, HI, VEL, velocity_mode=mode).bounds(q, DT, DT, q.copy())
        assert np.allclose(b.upper, VEL) and np.allclose(b.lower, -VEL)


def test_box_as_constraint() -> None:
    b = Bounds(np.array([-1.0, 0.0]), np.array([2.0, 0.5]))
    g, h = b.as_constraint()
    for x, inside in (([0.0, 0.2], True), ([2.1, 0.2], False), ([0.0, -0.1], False)):
        assert bool(np.all(g @ np.array(x) <= h)) == inside


def test_margin_and_scaling() -> None:
    lim = JointLimits(LO, HI, VEL, margin=0.01)
    assert np.allclose(lim.lower, LO + 0.01) and np.allclose(lim.upper, HI - 0.01)
    assert np.allclose(lim.scaled(0.5).velocity, 0.5 * VEL)


def test_validation() -> None:
    with pytest.raises(WbcInputError, match="velocity limits"):
        JointLimits(LO, HI, -VEL)
    with pytest.raises(WbcInputError, match="velocity_mode"):
        JointLimits(LO, HI, VEL, velocity_mode="fast")
    with pytest.raises(WbcInputError, match="margin"):
        JointLimits(LO, HI, VEL, margin=10.0)
    with pytest.raises(WbcInputError, match="upper > lower"):
        JointLimits(HI, LO, VEL)
