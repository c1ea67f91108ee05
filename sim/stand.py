"""``python -m sim stand``: the robot stands in ``home`` under its position servos.

The servos (kp = 3000 N m/rad, table A.1; joint damping 10 N m s/rad) hold the ``home``
keyframe's set-points, which include the static gravity offsets (see :mod:`sim.model_data`).
While it stands, the run measures what a standing test needs:

* CoM drift: the largest distance of the CoM from its ``home`` position [m];
* foot slip: the largest horizontal displacement of each sole site [m];
* contact: each foot's normal force and contact flag from its force-torque sensor, and the
  combined ZMP (2.1) from the sensors, compared with the CoM's ground projection;
* fall: the CoM below ``fall_height`` (default: 2/3 of its ``home`` height).

Any robot of :func:`sim.robots.get_robot` stands (``--robot NAME|FILE``): its MuJoCo plant is
built from its description (:func:`sim.robots.build_mujoco`), whose ``home`` keyframe holds the
gravity offsets in its servo set-points.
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

#: Longest stand [s] (one hour simulated: 3.6 million physics steps of 1 ms).
MAX_SECONDS = 3600.0


class StandParameterError(ValueError):
    """A stand parameter is out of range."""


@dataclass(frozen=True)
class StandParams:
    """Parameters of a standing run.

    Attributes
    ----------
    seconds:
        Simulated duration [s], within (0, 3600], and at least one physics step of the model
        (checked by :class:`StandSimulation`, which knows the step).
    fall_height:
        CoM height below which the robot counts as fallen [m], > 0; None: 2/3 of the CoM height
        at ``home`` (0.39 m for the bundled legs, 0.4 m before robots had descriptions).
    sensors:
        Foot force-torque sensing parameters (contact threshold, noise).
    robot:
        ``"legs"`` (the bundled model) or a name / description path of :func:`sim.robots.get_robot`.
    """

    seconds: float = 10.0
    fall_height: float | None = None
    sensors: FootSensorParams = field(default_factory=FootSensorParams)
    robot: str = "legs"

    def __post_init__(self) -> None:
        ok = isinstance(self.seconds, int | float) and not isinstance(self.seconds, bool)
        if not (ok and np.isfinite(self.seconds) and 0.0 < self.seconds <= MAX_SECONDS):
            raise StandParameterError(
                f"seconds must be within (0, {MAX_SECONDS:g}] s, got {self.seconds!r}"
            )
        if self.fall_height is not None and not (
            np.isfinite(self.fall_height) and self.fall_height > 0.0
        ):
            raise StandParameterError(f"fall_height must be > 0 m, got {self.fall_height}")
        if not isinstance(self.robot, str) or not self.robot:
            raise StandParameterError(
                f"robot must be a robot name or a description path, got {self.robot!r}"
            )


class StandReport(NamedTuple):
    """Outcome of a standing run (SI units; per-foot arrays are (left, right))."""

    seconds: float  #: simulated time [s]
    fell: bool  #: the CoM went below ``fall_height``
    fall_height: float  #: the fall threshold of the CoM height [m]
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
        A MuJoCo model of the robot; default: the bundled legs, or the plant built from the
        description of ``params.robot``.

    Raises :class:`StandParameterError` when ``params.seconds`` is shorter than one physics step.
    """

    def __init__(self, params: StandParams | None = None, model: mujoco.MjModel | None = None):
        self.params = params or StandParams()
        if model is None:
            if self.params.robot == "legs":
                model = load_mujoco()
            else:
                from sim.robots import build_mujoco, get_robot

                model = build_mujoco(get_robot(self.params.robot))
        self.model = model
        dt = float(model.opt.timestep)
        if self.params.seconds < dt:
            raise StandParameterError(
                f"seconds must be within [{dt:g}, {MAX_SECONDS:g}] s (at least one physics step "
                f"of {dt:g} s), got {self.params.seconds!r}"
            )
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
        sole_z = float(self.data.site_xpos[self._sites, 2].mean())
        #: CoM height below which the robot counts as fallen [m] (world z).
        self.fall_height = (
            self.params.fall_height
            if self.params.fall_height is not None
            else float(sole_z + 2.0 / 3.0 * (self.com0[2] - sole_z))
        )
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
        if com[2] < self.fall_height:
            self._fell = True

    def report(self, wall_time: float = 0.0) -> StandReport:
        """The measurements so far."""
        n = max(self.steps, 1)
        return StandReport(
            seconds=float(self.data.time),
            fell=self._fell,
            fall_height=self.fall_height,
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
    """Stand for ``params.seconds``; optionally in the viewer or recording a video (mp4/gif).

    The viewer and the video are those of the walk (:func:`sim.render.run_viewer`,
    :func:`sim.render.video_frames`); a recording takes its frames after the physics steps and
    does not change the report.
    """
    return _run(StandSimulation(params, model), viewer, video)


def _run(sim: StandSimulation, viewer: bool, video: str | None) -> StandReport:
    n_steps = max(1, round(sim.params.seconds / sim.model.opt.timestep))
    start = time.perf_counter()
    if viewer:
        from sim.render import run_viewer

        run_viewer(sim.model, sim.data, sim.step, sim.params.seconds)
    elif video is not None:
        from sim.render import video_frames

        with video_frames(sim.model, sim.data, video) as capture:
            for _ in range(n_steps):
                sim.step()
                capture()
    else:
        for _ in range(n_steps):
            sim.step()
    return sim.report(time.perf_counter() - start)


def format_report(report: StandReport, params: StandParams) -> str:
    """A short human-readable table of a :class:`StandReport`."""
    r = report
    mm = 1e3
    rows = [
        f"stand: {params.robot}, {r.seconds:.3f} s in 'home' under position servos",
        "  fell                  " + (f"YES (CoM below {r.fall_height:.3g} m)" if r.fell else "no"),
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
    """Entry point of ``python -m sim stand``: 0 stood, 1 fell, 2 bad input (one stderr line,
    before the run)."""
    from lipm_opt.io import OutputPathError
    from sim.cli import CliInputError, check_video, fail, resolve_robot
    from sim.render import RenderParameterError, RenderUnavailableError, check_viewer

    try:
        resolve_robot(args.robot)
        params = StandParams(seconds=args.seconds, robot=args.robot)
        if args.video is not None:
            check_video(args.video)
        if args.viewer:
            check_viewer()
        sim = StandSimulation(params)  # checks --seconds against the physics step
    except StandParameterError as exc:
        return fail(str(exc).replace("seconds must", "--seconds must", 1))
    except (CliInputError, OutputPathError, RenderUnavailableError) as exc:
        return fail(exc)
    try:
        report = _run(sim, args.viewer, args.video)
    except (RenderUnavailableError, RenderParameterError) as exc:
        return fail(exc)
    print(format_report(report, params))
    if args.video is not None:
        print(f"  video                 {args.video}")
    return 1 if report.fell else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``stand`` subcommand."""
    from sim.cli import number_arg

    p = subparsers.add_parser(
        "stand",
        help="stand in 'home' under the position servos; print CoM drift, foot slip, contact, ZMP",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument(
        "--robot", default="legs", metavar="NAME|FILE",
        help="robot: a name of 'python -m sim robots' (legs, talos) or a description file (legs)",
    )  # fmt: skip
    p.add_argument(
        "--seconds", type=number_arg(float, "--seconds", 0.0, MAX_SECONDS, "s", open_low=True),
        default=10.0,
        help=f"simulated time [s], at least one physics step (0.001 s), at most {MAX_SECONDS:g} (10)",
    )  # fmt: skip
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--viewer", action="store_true", help="show the run in mujoco.viewer (needs a display)"
    )
    out.add_argument(
        "--video", metavar="OUT", default=None,
        help="record offscreen to OUT: .gif (Pillow) or .mp4 (imageio-ffmpeg or ffmpeg)",
    )  # fmt: skip
    p.set_defaults(func=main)
