"""Output files: checked before any run, written atomically.

:func:`check_output_path` validates a path given on a command line *before* the work starts (the
parent directory exists and is writable, the path is not a directory, the suffix is allowed) and
raises :class:`OutputPathError` naming the flag. :func:`atomic_write_text` /
:func:`atomic_write_bytes` write a temporary file in the same directory and ``os.replace`` it onto
the target, so a crash leaves the old file or none, never half of one. ``wbc_qp`` and ``sim`` may
import this module (layering lipm_opt <- wbc_qp <- sim).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from .errors import InvalidParameterError

__all__ = [
    "CliParser",
    "OutputPathError",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
]


class OutputPathError(InvalidParameterError):
    """An output path that cannot be written (a ``ValueError``; CLIs exit 2 on it)."""

    def __init__(self, flag: str, reason: str, value: object) -> None:
        self.name = flag
        self.allowed = reason
        self.value = value
        ValueError.__init__(self, f"{flag} {value!s}: {reason}")


class CliParser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are ONE line on stderr (``error: ...``), exit status 2.

    The exit-code convention of the project's CLIs: 0 done, 1 no solution (or the robot fell), 2
    bad input or unusable output path, checked before any run.
    """

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def check_output_path(path: str | os.PathLike[str], flag: str, suffixes: Sequence[str]) -> Path:
    """Return ``path`` as a Path if a file can be written there, else raise :class:`OutputPathError`.

    ``suffixes`` are the allowed lower-case suffixes with the dot (e.g. ``(".json",)``); an empty
    sequence allows any. The parent directory must exist and be writable; ``path`` must not be a
    directory. Nothing is created.
    """
    text = os.fspath(path)
    if not text or text.endswith(("/", os.sep)):
        raise OutputPathError(flag, "must name a file, not a directory", text)
    out = Path(text)
    if out.is_dir():
        raise OutputPathError(flag, "is a directory; it must name a file", text)
    allowed = tuple(s.lower() for s in suffixes)
    if allowed and out.suffix.lower() not in allowed:
        raise OutputPathError(
            flag,
            f"the file name must end in {' or '.join(allowed)} (got {out.suffix or 'none'!r})",
            text,
        )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputPathError(flag, f"the directory {str(parent)!r} does not exist", text)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(flag, f"the directory {str(parent)!r} is not writable", text)
    if out.exists() and not os.access(out, os.W_OK):
        raise OutputPathError(flag, "the existing file is not writable", text)
    return out


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary path in the target's directory, then rename it onto
    ``path`` (``os.replace``). On any error the temporary file is removed and ``path`` untouched.

    ``write`` may be, e.g., ``lambda p: fig.savefig(p, format="png")`` (give the format: the
    temporary name ends in ``.tmp``).
    """
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        if out.exists():
            os.chmod(tmp, out.stat().st_mode & 0o777)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same directory + os.replace)."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same directory + os.replace)."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding=encoding))
