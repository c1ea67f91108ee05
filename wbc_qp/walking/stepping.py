"""Stepping limits of the feedback replanner from a robot description (no hand-typed bounds per gait).

:func:`stepping_limits` measures the description's legs at its home configuration with Pinocchio
and hands the numbers to :meth:`lipm_opt.feedback.SteppingLimits.from_geometry`:

* ``leg_length``: :attr:`wbc_qp.robot.RobotDescription.leg_length` (hip pitch axis to sole, legs
  stretched) [m];
* ``hip_height``: the hip pitch joint's height above the sole plane at home [m] (mean of the legs);
* ``hip_spacing``: the lateral distance between the two hip pitch joints at home [m];
* ``foot_width``: the wider of the two contact rectangles (y extent) [m];
* ``max_swing_speed``: ``speed_fraction`` x leg length x the smallest hip pitch velocity limit
  [m/s] (the foot speed of a hip swing of the whole leg at that rate; capped at 10 m/s).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lipm_opt.feedback import SteppingLimits
from wbc_qp.robot import SIDES, RobotDescription

__all__ = ["hip_pitch_joints", "leg_geometry", "stepping_limits", "swing_speed"]


def hip_pitch_joints(desc: RobotDescription) -> dict[str, str]:
    """Each leg's hip pitch joint (the first joint along y from the hip), by side."""
    return {s: desc._first_joint_along(s, 1) or desc.legs[s][0] for s in SIDES}


def swing_speed(desc: RobotDescription, velocity_limits: dict[str, float] | None = None) -> float:
    """The swing foot's speed scale [m/s]: leg length x the slower hip pitch joint's velocity
    limit (``velocity_limits`` by joint name [rad/s]; default the description's rated ones), the
    foot speed of the stretched leg swung about the hip at that rate."""
    limits = desc.velocity_limits if velocity_limits is None else velocity_limits
    rate = min(float(limits[j]) for j in hip_pitch_joints(desc).values())
    return float(desc.leg_length) * rate


def leg_geometry(desc: RobotDescription) -> dict[str, float]:
    """(leg_length, hip_height, hip_spacing, foot_width [m], hip_velocity_limit [rad/s]) of ``desc``."""
    model = desc.build_pinocchio()
    data = model.createData()
    q = desc.home_configuration(model)
    pin.framesForwardKinematics(model, data, q)
    hips, soles, rates = [], [], []
    for side, hip in hip_pitch_joints(desc).items():
        hips.append(data.oMi[model.getJointId(hip)].translation.copy())
        soles.append(data.oMf[model.getFrameId(desc.pin_sole_frames[side])].translation.copy())
        rates.append(float(desc.velocity_limits[hip]))
    hip_height = float(np.mean([h[2] - s[2] for h, s in zip(hips, soles, strict=True)]))
    widths = [float(desc.feet[s].y_max - desc.feet[s].y_min) for s in SIDES]
    return {
        "leg_length": float(desc.leg_length),
        "hip_height": hip_height,
        "hip_spacing": float(abs(hips[0][1] - hips[1][1])),
        "foot_width": max(widths),
        "hip_velocity_limit": min(rates),
    }


def stepping_limits(
    desc: RobotDescription,
    *,
    period_bounds: tuple[float, float] = (0.3, 2.0),
    margin: float = 0.8,
    clearance: float = 0.005,
    speed_fraction: float = 0.5,
) -> SteppingLimits:
    """:class:`lipm_opt.feedback.SteppingLimits` of ``desc`` (module docstring).

    ``period_bounds`` (T_min, T_max) [s]; ``margin`` in (0, 1] of the stretched-leg reach;
    ``clearance`` [m] between the feet (the bundled legs stand 0.15 m apart on 0.14 m wide feet:
    5 mm keeps the home stance allowed); ``speed_fraction`` in (0, 1].
    """
    if not 0.0 < speed_fraction <= 1.0:
        from lipm_opt import InvalidParameterError

        raise InvalidParameterError("speed_fraction", "a number in (0, 1]", speed_fraction)
    geo = leg_geometry(desc)
    speed = min(speed_fraction * geo["leg_length"] * geo["hip_velocity_limit"], 10.0)
    return SteppingLimits.from_geometry(
        leg_length=geo["leg_length"],
        hip_height=geo["hip_height"],
        hip_spacing=geo["hip_spacing"],
        foot_width=geo["foot_width"],
        max_swing_speed=speed,
        period_bounds=period_bounds,
        margin=margin,
        clearance=clearance,
    )
