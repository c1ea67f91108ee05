"""The one episode loop: a plant, a controller at its control rate, a monitor, a recorder, hooks.

Per physics step: when a control tick is due (tick k at k / rate), the plant counts its drives at
their effort limit, the monitor checks the plant, the plant is measured, the controller computes
its command, the plant receives it, the monitor checks the controller's status and the recorder
records; then the hooks' ``before_physics``, one ``mj_step``, the hooks' ``after_physics``. The
loop ends when the controller has finished or the monitor reports a fall (a result, never an
exception). ``stand``, ``walk``, ``push`` and ``bench`` all run on it; pushes, video frames and
the viewer are hooks.
"""

from __future__ import annotations

import time
from typing import Protocol

from sim.monitor import Fall, FallCause, FallMonitor
from sim.plant import MujocoPlant
from sim.recorder import WalkRecorder
from wbc_qp.walking import ControllerError, ControllerStatus, JointCommand, Measurement

__all__ = ["Controller", "Episode", "Hook"]


class Controller(Protocol):
    """What the loop drives: :class:`~wbc_qp.walking.WalkingController` (a walk) or
    :class:`~wbc_qp.walking.HoldController` (a stand)."""

    finished: bool
    status: ControllerStatus

    def update(self, meas: Measurement) -> JointCommand: ...


class Hook(Protocol):
    """Something that acts on the plant around each physics step (a push, a video frame)."""

    def before_physics(self, episode: Episode) -> None: ...

    def after_physics(self, episode: Episode) -> None: ...


class Episode:
    """One run of ``controller`` on ``plant`` (see the module docstring).

    Attributes after the run: :attr:`fall` (None or a :class:`~sim.monitor.Fall`),
    :attr:`end_time` [s] (simulated time when the run ended; frames recorded after it by a video
    hook do not change it), :attr:`wall_time` [s] of the loop.
    """

    def __init__(
        self,
        plant: MujocoPlant,
        controller: Controller,
        monitor: FallMonitor,
        recorder: WalkRecorder | None,
        control_rate: float,
        hooks: list[Hook] | None = None,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.monitor = monitor
        self.recorder = recorder
        self.control_rate = float(control_rate)
        self.hooks: list[Hook] = list(hooks or [])
        self.fall: Fall | None = None
        self.end_time: float | None = None
        self.wall_time = 0.0
        self._tick_count = 0
        self._next_tick = 0.0

    @property
    def done(self) -> bool:
        """The run has ended (finished or fell)."""
        return self.end_time is not None

    def _end(self, fall: Fall | None = None) -> None:
        self.fall = fall
        self.end_time = self.plant.time

    def _tick(self) -> None:
        t0 = time.perf_counter_ns()
        self.plant.count_effort_saturation()
        fall = self.monitor.before_tick()
        if fall is not None:
            self._end(fall)
            return
        ctrl = self.controller
        try:
            command = ctrl.update(self.plant.measure())
        except ControllerError as exc:
            self._end(Fall(self.plant.time, FallCause.CONTROLLER_ERROR, str(exc)))
            return
        if ctrl.finished:
            self._end()
            return
        self.plant.apply(command)
        ns = time.perf_counter_ns() - t0
        fall = self.monitor.after_tick(ctrl.status)
        if self.recorder is not None:
            self.recorder.tick(ctrl.status, ns)
        if fall is not None:
            self._end(fall)
        self._tick_count += 1
        self._next_tick = self._tick_count / self.control_rate

    def step(self) -> bool:
        """One physics step, with a control tick when one is due; False once the run has ended.

        After the end the physics keeps stepping with the last command (for a viewer or a
        video's closing frames) but nothing is measured.
        """
        plant = self.plant
        if not self.done and plant.time >= self._next_tick - 1e-9:
            self._tick()
            if self.done:
                return False
        for h in self.hooks:
            h.before_physics(self)
        plant.step()
        for h in self.hooks:
            h.after_physics(self)
        return not self.done

    def run(self) -> Episode:
        """Step to the end (timed); returns self."""
        start = time.perf_counter()
        if not self.hooks:
            self._run_plain()
        else:
            while self.step():
                pass
        self.wall_time += time.perf_counter() - start
        return self

    def _run_plain(self) -> None:
        """:meth:`step` without hooks, with local names (the common, hot case)."""
        plant = self.plant
        d = plant.data
        step = plant.step
        tick = self._tick
        while True:
            if d.time >= self._next_tick - 1e-9:
                tick()
                if self.end_time is not None:
                    return
            step()
