"""Viewer and video helpers: an interactive ``mujoco.viewer`` and offscreen mp4/gif recording.

Both need things the Python packages alone do not guarantee, so both check first and raise
:class:`RenderUnavailableError` naming what is missing:

* the viewer needs a display (``DISPLAY`` or ``WAYLAND_DISPLAY`` on Linux);
* offscreen rendering needs an OpenGL backend: ``MUJOCO_GL`` if set, else GLFW when a display
  exists, then EGL (``libEGL``), then OSMesa (``libOSMesa``);
* writing ``.mp4`` needs an encoder: the ``imageio`` + ``imageio-ffmpeg`` packages (the latter
  ships an ffmpeg binary), or an ``ffmpeg`` executable on ``PATH``; ``.gif`` is written with
  Pillow (a matplotlib dependency) and needs nothing more.

Videos are written atomically: to a temporary file in the target's directory, renamed onto the
target when complete (a crash leaves the old file or none). A ``.gif`` stores frame delays in
centiseconds: the delays alternate between the two centisecond values around 1/fps so that
frame k is shown at round(100 k / fps) cs, i.e. the animation plays at the recorded speed
(30 fps: 3, 4, 3, 3, 4, 3, ... cs; a constant 3 cs would play 11 % fast).
"""

from __future__ import annotations

import contextlib
import importlib
import itertools
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np


class RenderUnavailableError(RuntimeError):
    """A display, an OpenGL backend or a video encoder is missing; the message says which."""


class RenderParameterError(ValueError):
    """A rendering parameter is out of range."""


def display_available() -> bool:
    """Whether a window can be opened (always assumed on macOS and Windows)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def check_viewer() -> None:
    """Raise :class:`RenderUnavailableError` if ``--viewer`` cannot open a window (no display)."""
    if not display_available():
        raise RenderUnavailableError(
            "--viewer needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set "
            "(use --video out.gif for offscreen rendering instead; .mp4 needs imageio-ffmpeg)"
        )


def gif_delays_cs(frames: int, fps: float) -> list[int]:
    """Per-frame GIF delays [cs] so that frame k starts at round(100 k / fps) cs (at least 1 cs)."""
    starts = [round(100.0 * k / fps) for k in range(frames + 1)]
    return [max(1, b - a) for a, b in itertools.pairwise(starts)]


def run_viewer(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    step: Callable[[], None],
    seconds: float,
    realtime: bool = True,
    fps: float = 60.0,
) -> None:
    """Run ``step()`` (one physics step) for ``seconds`` [s] of simulated time in a passive viewer.

    The viewer is synchronised ``fps`` times per simulated second and, with ``realtime``, the
    loop waits for the wall clock.  Closing the window ends the run early.
    """
    check_viewer()
    import mujoco.viewer

    before = set(threading.enumerate())
    try:
        handle = mujoco.viewer.launch_passive(model, data)
    except Exception as exc:  # the GLFW window could not be created
        raise RenderUnavailableError(f"mujoco.viewer could not open a window: {exc}") from exc
    ui_threads = [t for t in threading.enumerate() if t not in before]
    try:
        start_wall, start_sim = time.perf_counter(), data.time
        next_sync = start_sim
        while handle.is_running() and data.time - start_sim < seconds:
            step()
            if data.time >= next_sync:
                handle.sync()
                next_sync += 1.0 / fps
                if realtime:
                    lag = (data.time - start_sim) - (time.perf_counter() - start_wall)
                    if lag > 0.0:
                        time.sleep(lag)
    finally:
        handle.close()
        # The viewer's UI thread must finish before the interpreter's exit handlers terminate
        # GLFW, or the two race (a crash at exit).
        for t in ui_threads:
            t.join(timeout=10.0)


def _backend_order() -> list[str]:
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return [chosen]
    order = ["glfw"] if display_available() else []
    if sys.platform.startswith("linux"):
        order += ["egl", "osmesa"]
    return order or ["glfw"]


def offscreen_context(width: int, height: int) -> Any:
    """A current OpenGL context for offscreen rendering, from the first backend that works."""
    errors: list[str] = []
    for backend in _backend_order():
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            ctx = module.GLContext(width, height)
            ctx.make_current()
            return ctx
        except Exception as exc:  # missing library, no device, no display ...
            errors.append(f"{backend}: {type(exc).__name__}: {exc}")
    raise RenderUnavailableError(
        "no OpenGL backend for offscreen rendering (tried "
        + "; ".join(errors)
        + "). Install EGL (Debian: libegl1) or OSMesa (libosmesa6), or set MUJOCO_GL."
    )


class _Encoder:
    """Writes RGB frames to a video file with the first available encoder."""

    def __init__(self, path: Path, fps: float, width: int, height: int):
        self.path = path
        self.fps = fps
        # The file is written to a temporary name in the same directory, renamed when complete.
        self._tmp = path.parent / f".{path.stem}.{os.getpid()}.{id(self):x}.tmp{path.suffix}"
        self._frames: list[np.ndarray] = []
        self._writer: Any = None
        self._proc: subprocess.Popen[bytes] | None = None
        suffix = path.suffix.lower()
        if suffix == ".gif":
            try:
                importlib.import_module("PIL.Image")
            except ImportError as exc:
                raise RenderUnavailableError("writing .gif needs Pillow (pip install pillow)") from exc
            self.kind = "gif"
            return
        if suffix != ".mp4":
            raise RenderParameterError(f"video: file name must end in .mp4 or .gif, got {path.name!r}")
        try:
            imageio = importlib.import_module("imageio.v2")
            importlib.import_module("imageio_ffmpeg")
            self._writer = imageio.get_writer(
                str(self._tmp), fps=fps, codec="libx264", macro_block_size=1
            )
            self.kind = "imageio-ffmpeg"
            return
        except ImportError:
            pass
        exe = shutil.which("ffmpeg")
        if exe is None:
            raise RenderUnavailableError(
                "writing .mp4 needs an encoder: install the Python packages imageio and "
                "imageio-ffmpeg (pip install imageio imageio-ffmpeg) or an ffmpeg executable on "
                "PATH; or ask for a .gif instead"
            )
        cmd = [
            exe,
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{width}x{height}",
            "-r",
            f"{fps:g}",
            "-i",
            "-",
            "-pix_fmt",
            "yuv420p",
            str(self._tmp),
        ]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)
        self.kind = "ffmpeg"

    def append(self, frame: np.ndarray) -> None:
        if self.kind == "gif":
            self._frames.append(frame.copy())
        elif self._writer is not None:
            self._writer.append_data(frame)
        elif self._proc is not None and self._proc.stdin is not None:
            self._proc.stdin.write(np.ascontiguousarray(frame).tobytes())

    def close(self) -> None:
        """Finish the file: written under its temporary name, then renamed onto the target."""
        try:
            if self.kind == "gif":
                from PIL import Image

                images = [Image.fromarray(f) for f in self._frames]
                if images:
                    delays = [10 * cs for cs in gif_delays_cs(len(images), self.fps)]
                    images[0].save(
                        self._tmp,
                        format="GIF",
                        save_all=True,
                        append_images=images[1:],
                        duration=delays,
                        loop=0,
                    )
            elif self._writer is not None:
                self._writer.close()
            elif self._proc is not None and self._proc.stdin is not None:
                self._proc.stdin.close()
                if self._proc.wait() != 0:
                    raise RenderUnavailableError(f"ffmpeg failed writing {self.path}")
            if self._tmp.exists():
                os.replace(self._tmp, self.path)
        finally:
            self._tmp.unlink(missing_ok=True)

    def abort(self) -> None:
        """Drop the recording: no file is written (the target is left as it was)."""
        self._frames.clear()
        try:
            if self._writer is not None:
                self._writer.close()
            elif self._proc is not None and self._proc.stdin is not None:
                self._proc.stdin.close()
                self._proc.wait()
        finally:
            self._tmp.unlink(missing_ok=True)


class VideoRecorder:
    """Offscreen recorder: call :meth:`capture` after every physics step; frames are taken at ``fps``.

    The camera tracks the base body from the front-left.  Use as a context manager so that the
    file is finalised.  Raises :class:`RenderUnavailableError` at construction when no OpenGL
    backend or no encoder exists, before any simulation work is done.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        width: int = 640,
        height: int = 480,
        fps: float = 30.0,
    ):
        if (
            not 16 <= width <= model.vis.global_.offwidth
            or not 16 <= height <= model.vis.global_.offheight
        ):
            raise RenderParameterError(
                f"width, height must be within 16..{model.vis.global_.offwidth} and "
                f"16..{model.vis.global_.offheight} px, got {width}, {height}"
            )
        if not 1.0 <= fps <= 240.0:
            raise RenderParameterError(f"fps must be within 1..240, got {fps}")
        self.path = Path(path)
        self.fps = float(fps)
        self.width, self.height = int(width), int(height)
        self._gl = offscreen_context(self.width, self.height)
        try:
            self._encoder = _Encoder(self.path, self.fps, self.width, self.height)
        except Exception:
            self._gl.free()
            raise
        self._model = model
        self._scene = mujoco.MjvScene(model, maxgeom=1000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self._camera.trackbodyid = 1
        self._camera.distance = 2.2
        self._camera.azimuth = 135.0
        self._camera.elevation = -15.0
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._next_time = -np.inf
        self.frames = 0

    def capture(self, data: mujoco.MjData) -> None:
        """Render and store a frame if one is due at ``data.time``."""
        if data.time + 1e-12 < self._next_time:
            return
        self._next_time = (data.time if self.frames == 0 else self._next_time) + 1.0 / self.fps
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self._model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        self._encoder.append(np.flipud(self._pixels))
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        """Finish the file (``keep``; else drop it) and free the GL resources."""
        try:
            if keep:
                self._encoder.close()
            else:
                self._encoder.abort()
        finally:
            self._context.free()
            self._gl.free()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(keep=exc_type is None)


@contextlib.contextmanager
def video_frames(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    path: str | Path,
    fps: float = 30.0,
    size: tuple[int, int] = (640, 480),
) -> Iterator[Callable[[], None]]:
    """Record ``path`` (``size`` = width, height [px]) while the block runs: yields
    ``capture()``, to call after every physics step (a frame is taken when one is due at
    ``data.time``); the first frame is taken at entry. The file is complete when the block
    ends; an exception drops it."""
    with VideoRecorder(model, path, width=size[0], height=size[1], fps=fps) as rec:
        rec.capture(data)
        yield lambda: rec.capture(data)
