"""``python -m sim stand``: the robot stands in ``home`` under its position servos.

The servos (kp = 3000 N m/rad, table A.1; joint damping 10 N m s/rad) hold the ``home``
keyframe's set-points, which include the static gravity offsets (see :mod:`sim.model_data`).
While it stands, the run measures what a standing test needs:

* CoM drift: the largest distance of the CoM from its ``home`` position [m];
* foot slip: the largest horizontal displacement of each sole site [m];
* contact: each foot's normal force and contact flag from its force-torque sensor, and the
  combined ZMP (2.1) from the sensors, compared with the CoM's ground projection;
* fall: the CoM below ``fall_height``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np

from sim.robot import SOLE_SITES, load_mujoco
from sim.sensors import SIDES, FootForceTorque, FootReading, FootSensorParams


class StandParameterError(ValueError):
    """A stand parameter is out of range."""


@dataclass(frozen=True)
class StandParams:
    """Parameters of a standing run.

    Attributes
    ----------
    seconds:
        Simulated duration [s], within (0, 3600].
    fall_height:
        CoM height below which the robot counts as fallen [m], > 0.
    sensors:
        Foot force-torque sensing parameters (contact threshold, noise).
    """

    seconds: float = 10.0
    fall_height: float = 0.4
    sensors: FootSensorParams = field(default_factory=FootSensorParams)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.seconds) and 0.0 < self.seconds <= 3600.0):
            raise StandParameterError(f"seconds must be within (0, 3600] s, got {self.seconds}")
        if not (np.isfinite(self.fall_height) and self.fall_height > 0.0):
            raise StandParameterError(f"fall_height must be > 0 m, got {self.fall_height}")


class StandReport(NamedTuple):
    """Outcome of a standing run (SI units; per-foot arrays are (left, right))."""

    seconds: float  #: simulated time [s]
    fell: bool  #: the CoM went below ``fall_height``
    com_drift: float  #: max |CoM(t) - CoM(0)| [m]
    com_final_offset: np.ndarray  #: CoM(end) - CoM(0) [m], (3,)
    foot_slip: np.ndarray  #: max horizontal displacement of each sole site [m], (2,)
    contact_fraction: np.ndarray  #: fraction of steps each foot was in contact [-], (2,)
    final: FootReading  #: the sensors' last reading
    com: np.ndarray  #: CoM at the end [m], (3,)
    wall_time: float  #: wall-clock time of the simulation loop [s]

    @property
    def zmp_com_distance(self) -> float:
        """Horizontal distance between the final F/T ZMP and the CoM's ground projection [m]."""
        return float(np.linalg.norm(self.final.zmp[:2] - self.com[:2]))


class StandSimulation:
    """A MuJoCo model and data reset to ``home``, stepped one physics step at a time.

    Parameters
    ----------
    params:
        Run parameters.
    model:
        A MuJoCo model of the legs; default: the bundled one.
    """

    def __init__(self, params: StandParams | None = None, model: mujoco.MjModel | None = None):
        self.params = params or StandParams()
        self.model = model if model is not None else load_mujoco()
        self.data = mujoco.MjData(self.model)
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key < 0:
            raise StandParameterError("model: no keyframe named 'home'")
        mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        mujoco.mj_forward(self.model, self.data)
        self.sensors = FootForceTorque(self.model, self.params.sensors)
        self._sites = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, s) for s in SOLE_SITES]
        )
        self.com0 = self.data.subtree_com[0].copy()
        self.sole0 = self.data.site_xpos[self._sites, :2].copy()
        self.steps = 0
        self._com_drift = 0.0
        self._slip = np.zeros(2)
        self._contact_steps = np.zeros(2)
        self._fell = False
        self.last = self.sensors.read(self.data)

    def step(self) -> None:
        """One physics step (``mj_step``) and the bookkeeping of drift, slip and contact."""
        mujoco.mj_step(self.model, self.data)
        self.steps += 1
        # mj_step leaves positions-dependent quantities of the state before the step; that lag
        # of one step (1 ms) does not matter for the drift and slip measured here.
        com = self.data.subtree_com[0]
        self._com_drift = max(self._com_drift, float(np.linalg.norm(com - self.com0)))
        slip = np.linalg.norm(self.data.site_xpos[self._sites, :2] - self.sole0, axis=1)
        np.maximum(self._slip, slip, out=self._slip)
        self.last = self.sensors.read(self.data)
        self._contact_steps += self.last.in_contact
        if com[2] < self.params.fall_height:
            self._fell = True

    def report(self, wall_time: float = 0.0) -> StandReport:
        """The measurements so far."""
        n = max(self.steps, 1)
        return StandReport(
            seconds=float(self.data.time),
            fell=self._fell,
            com_drift=self._com_drift,
            com_final_offset=self.data.subtree_com[0] - self.com0,
            foot_slip=self._slip.copy(),
            contact_fraction=self._contact_steps / n,
            final=self.last,
            com=self.data.subtree_com[0].copy(),
            wall_time=wall_time,
        )


def run_stand(
    params: StandParams | None = None,
    viewer: bool = False,
    video: str | None = None,
    model: mujoco.MjModel | None = None,
) -> StandReport:
    """Stand for ``params.seconds``; optionally in the viewer or recording a video (mp4/gif)."""
    sim = StandSimulation(params, model)
    n_steps = round(sim.params.seconds / sim.model.opt.timestep)
    start = time.perf_counter()
    if viewer:
        from sim.render import run_viewer

        run_viewer(sim.model, sim.data, sim.step, sim.params.seconds)
    elif video is not None:
        from sim.render import VideoRecorder

        with VideoRecorder(sim.model, video) as rec:
            rec.capture(sim.data)
            for _ in range(n_steps):
                sim.step()
                rec.capture(sim.data)
    else:
        for _ in range(n_steps):
            sim.step()
    return sim.report(time.perf_counter() - start)


def format_report(report: StandReport, params: StandParams) -> str:
    """A short human-readable table of a :class:`StandReport`."""
    r = report
    mm = 1e3
    rows = [
        f"stand: {r.seconds:.3f} s in 'home' under position servos",
        f"  fell                  {'YES' if r.fell else 'no'} (CoM below {params.fall_height:g} m)",
        f"  CoM drift (max)       {r.com_drift * mm:.3f} mm; final offset "
        f"[{', '.join(f'{v * mm:+.3f}' for v in r.com_final_offset)}] mm",
        "  foot slip (max)       "
        + ", ".join(f"{s} {v * mm:.3f} mm" for s, v in zip(SIDES, r.foot_slip, strict=True)),
        "  contact (F/T)         "
        + ", ".join(
            f"{s} {'yes' if c else 'no'} ({fr * 100:.0f} % of steps, {fz:.1f} N)"
            for s, c, fr, fz in zip(
                SIDES, r.final.in_contact, r.contact_fraction, r.final.normal_force, strict=True
            )
        ),
        f"  ZMP (F/T, 2.1)        x {r.final.zmp[0]:+.4f} m, y {r.final.zmp[1]:+.4f} m; "
        f"CoM x {r.com[0]:+.4f} m, y {r.com[1]:+.4f} m, z {r.com[2]:.4f} m",
        f"  |ZMP - CoM_xy|        {r.zmp_com_distance * mm:.3f} mm",
    ]
    if r.wall_time > 0.0:
        rows.append(
            f"  wall time             {r.wall_time:.2f} s ({r.seconds / r.wall_time:.1f}x real time)"
        )
    return "\n".join(rows)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``python -m sim stand``; returns 1 if the robot fell, else 0."""
    from sim.render import RenderUnavailableError

    params = StandParams(seconds=args.seconds)
    try:
        report = run_stand(params, viewer=args.viewer, video=args.video)
    except RenderUnavailableError as exc:
        print(f"error: {exc}")
        return 2
    print(format_report(report, params))
    if args.video is not None:
        print(f"  video                 {args.video}")
    return 1 if report.fell else 0


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--seconds must be a number, got {text!r}") from exc
    if not (np.isfinite(value) and 0.0 < value <= 3600.0):
        raise argparse.ArgumentTypeError(f"--seconds must be within (0, 3600], got {value}")
    return value


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``stand`` subcommand."""
    p = subparsers.add_parser(
        "stand",
        help="stand in 'home' under the position servos; print CoM drift, foot slip, contact, ZMP",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument("--seconds", type=_seconds, default=10.0, help="simulated time [s] (default 10)")
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--viewer", action="store_true", help="show the run in mujoco.viewer (needs a display)"
    )
    out.add_argument(
        "--video", metavar="OUT", default=None, help="record offscreen to OUT (.mp4 or .gif)"
    )
    p.set_defaults(func=main)
