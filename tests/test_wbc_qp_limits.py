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


def test_drive_speed_limit_is_the_damped_drive_steady_state() -> None:
    """τ_max / b against MuJoCo: a damped hinge driven at its effort limit settles at that speed."""
    import mujoco

    from wbc_qp.limits import drive_speed_limits

    tau, b = 55.7, 10.0
    xml = f"""<mujoco><option timestep="0.001" gravity="0 0 0" integrator="implicitfast"/>
      <worldbody><body><joint name="j" type="hinge" axis="0 1 0" damping="{b}" armature="0.1"/>
        <geom type="box" size="0.05 0.05 0.2" mass="3"/></body></worldbody>
      <actuator><motor joint="j" forcelimited="true" forcerange="-{tau} {tau}" ctrlrange="-1e4 1e4"
        ctrllimited="true"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.ctrl[0] = 1e4  # saturated: the actuator gives its effort limit
    for _ in range(3000):
        mujoco.mj_step(m, d)
    assert d.qvel[0] == pytest.approx(drive_speed_limits(np.array([tau]), np.array([b]))[0], rel=1e-6)


def test_walk_limits_are_the_plants_drive_speeds() -> None:
    """The simulated walk's velocity limits are effort / damping of the MuJoCo plant itself."""
    import mujoco

    from sim.walk import WalkSimulation

    sim = WalkSimulation()
    m, pm = sim.model, sim.controller.model
    expected = []
    for j in range(2, pm.njoints):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, pm.names[j])
        act = [a for a in range(m.nu) if m.actuator_trnid[a, 0] == jid]
        assert len(act) == 1
        expected.append(m.actuator_forcerange[act[0], 1] / m.dof_damping[m.jnt_dofadr[jid]])
    np.testing.assert_allclose(sim.wbc.limits.velocity, expected, rtol=1e-12)
    assert np.all(sim.wbc.limits.velocity > VEL)  # above every rated limit of the bundled legs


@pytest.mark.parametrize(
    ("effort", "damping", "match"),
    [
        ([1.0, -2.0], [1.0, 1.0], r"effort must be finite and in \(0, inf\) \[N m\]"),
        ([1.0, 2.0], [1.0, 0.0], r"damping must be finite and in \(0, inf\) \[N m s/rad\]"),
        ([1.0, 2.0], [1.0, np.nan], r"damping must be finite"),
        ([1.0, 2.0], [1.0], r"effort and damping must be \(n,\) arrays of one size"),
    ],
)
def test_drive_speed_limits_bad_input(effort: list, damping: list, match: str) -> None:
    from wbc_qp.limits import drive_speed_limits

    with pytest.raises(WbcInputError, match=match):
        drive_speed_limits(np.array(effort), np.array(damping))


def test_velocity_limits_are_read_only_and_reassignment_takes_effect() -> None:
    """The cached v_max dt follows an assigned velocity vector; in-place edits are refused."""
    lim = JointLimits(LO, HI, VEL)
    q = 0.5 * (LO + HI)
    b1 = lim.bounds(q, GAIN_TIME, DT, q)
    np.testing.assert_allclose(b1.upper * GAIN_TIME, VEL * DT, rtol=1e-12)  # mid-range: the rate
    with pytest.raises(ValueError, match="read-only"):
        lim.velocity[0] = 1.0
    lim.velocity = 2.0 * VEL
    b2 = lim.bounds(q, GAIN_TIME, DT, q)
    np.testing.assert_allclose(b2.upper * GAIN_TIME, 2.0 * VEL * DT, rtol=1e-12)
    assert VEL.flags.writeable  # the caller's array is not frozen
