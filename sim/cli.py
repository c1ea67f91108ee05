"""Shared pieces of the ``python -m sim`` command lines (issue 13's exit-code convention).

Exit codes: 0 done, 1 the robot fell (or a single push was not survived), 2 bad input or an
unusable output path, always checked before any simulation starts, with ONE line on stderr
(``error: ...``) naming the flag, its unit and its allowed range.

* :func:`number_arg`: an argparse ``type`` converting to ``int``/``float`` and checking a range;
* :func:`check_json`, :func:`check_video`, :func:`check_directory`: output paths, checked first;
* :func:`write_json`: strict JSON (no NaN), written atomically (:func:`lipm_opt.io.atomic_write_text`);
* :func:`resolve_robot`: ``--robot NAME|FILE`` to a robot description (None for the bundled legs);
* :func:`fail`: print the one error line on stderr and return 2.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lipm_opt.io import OutputPathError, atomic_write_text, check_output_path

__all__ = [
    "CliInputError",
    "check_directory",
    "check_json",
    "check_video",
    "fail",
    "number_arg",
    "resolve_robot",
    "write_json",
]

#: What each video format needs (the message of a bad ``--video``).
VIDEO_NEEDS = (
    ".gif needs only Pillow (installed with matplotlib); .mp4 needs the packages imageio and "
    "imageio-ffmpeg (pip install imageio imageio-ffmpeg) or an ffmpeg executable on PATH"
)


class CliInputError(ValueError):
    """A command-line value is unusable; the message names the flag, its unit and its range."""


def _range_text(low: float | None, high: float | None, open_low: bool, open_high: bool) -> str:
    def fmt(x: float) -> str:
        return str(x) if isinstance(x, int) else f"{x:g}"

    lo = "-inf" if low is None else fmt(low)
    hi = "inf" if high is None else fmt(high)
    left = "(" if open_low or low is None else "["
    right = ")" if open_high or high is None else "]"
    return f"{left}{lo}, {hi}{right}"


def number_arg(
    kind: type,
    flag: str,
    low: float | None = None,
    high: float | None = None,
    unit: str = "",
    *,
    open_low: bool = False,
    open_high: bool = False,
) -> Callable[[str], Any]:
    """An argparse ``type``: ``kind(text)`` (``int`` or ``float``), finite, within the range.

    The error names ``flag``, the unit and the range, e.g. ``--period must be a number in
    [0.2, 5] s, got 'nan'``.
    """
    u = f" {unit}" if unit else ""
    what = "an integer" if kind is int else "a number"
    rng = _range_text(low, high, open_low, open_high)

    def parse(text: str) -> Any:
        try:
            value = kind(text.strip())
        except ValueError:
            value = None
        ok = value is not None and math.isfinite(value)
        if ok and low is not None:
            ok = value > low if open_low else value >= low
        if ok and high is not None:
            ok = value < high if open_high else value <= high
        if not ok:
            raise argparse.ArgumentTypeError(f"{flag} must be {what} in {rng}{u}, got {text!r}")
        return value

    return parse


def fail(error: BaseException | str) -> int:
    """Print ``error: <message>`` as one line on stderr; return 2."""
    text = " ".join(str(error).split())
    print(f"error: {text}", file=sys.stderr)
    return 2


def check_json(path: str, flag: str = "--json") -> Path:
    """A ``.json`` output path that can be written (raises :class:`lipm_opt.io.OutputPathError`)."""
    return check_output_path(path, flag, (".json",))


def check_video(path: str, flag: str = "--video") -> Path:
    """A ``.gif`` or ``.mp4`` output path that can be written; the error says what each needs."""
    if Path(path).suffix.lower() not in (".gif", ".mp4"):
        raise OutputPathError(
            flag,
            f"the file name must end in .gif or .mp4 (got {Path(path).suffix or 'none'!r}); "
            + VIDEO_NEEDS,
            path,
        )
    return check_output_path(path, flag, (".gif", ".mp4"))


def check_directory(path: str, flag: str) -> Path:
    """A directory to write files into: an existing writable directory, or a new one whose
    parent exists (created by the writer). Raises :class:`lipm_opt.io.OutputPathError`."""
    import os

    out = Path(path)
    if not path:
        raise OutputPathError(flag, "must name a directory", path)
    if out.exists():
        if not out.is_dir():
            raise OutputPathError(flag, "is an existing file; it must name a directory", path)
        if not os.access(out, os.W_OK | os.X_OK):
            raise OutputPathError(flag, "the directory is not writable", path)
        return out
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputPathError(flag, f"the directory {str(parent)!r} does not exist", path)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(flag, f"the directory {str(parent)!r} is not writable", path)
    return out


def write_json(path: str | Path, payload: Any) -> Path:
    """Write ``payload`` as strict JSON (NaN/inf refused) atomically; returns the path."""
    return atomic_write_text(path, json.dumps(payload, indent=1, allow_nan=False) + "\n")


#: A Dask scheduler address (``tcp://HOST:PORT``, or HOST:PORT).
_DASK_ADDRESS = re.compile(r"^((tcp|tls|ucx|inproc)://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")


def check_dask(text: str | None, flag: str = "--dask") -> str | None:
    """A ``--dask`` value: None (the local pool), ``"local"`` or a scheduler address."""
    if text is None or text == "local":
        return text
    if not _DASK_ADDRESS.match(text):
        raise CliInputError(
            f"{flag} must be 'local' or a scheduler address such as tcp://HOST:PORT, got {text!r}"
        )
    return text


def resolve_robot(name: str, flag: str = "--robot") -> Any:
    """The robot description of ``--robot NAME|FILE`` (None for the bundled ``legs``).

    Raises :class:`CliInputError` naming the flag when the name is unknown, the file is not a
    description or the robot's optional package is missing.
    """
    if name == "legs":
        return None
    from sim.robots import RobotDescriptionError, get_robot

    try:
        return get_robot(name)
    except (RobotDescriptionError, OSError, ValueError) as exc:
        msg = str(exc)
        msg = msg[len("robot: ") :] if msg.startswith("robot: ") else msg
        raise CliInputError(f"{flag} {name}: {msg}") from exc
