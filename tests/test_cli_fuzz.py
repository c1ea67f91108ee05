"""Fuzz of the command lines (issue 13): every value-taking flag gets non-numbers, NaN, ±inf, 0,
negatives, 1e308 and out-of-range values; each must exit 2 with exactly one line on stderr that
names the flag, no traceback, and nothing run.

The table is per (CLI, flag): add a row for a new flag (the import path of a ``main(argv) -> int``
and the fixed leading arguments); lipm_opt's and sim's CLIs (stand, walk, push, bench, robots).
Runs in-process through ``main(argv)``; a few cases go through a subprocess end to end.
"""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

NON_NUMBERS = ("abc", "", "0x", "1,5", "nan", "NaN", "inf", "-inf", "1e308", "-1e308")
"""Bad for every numeric flag (1e308: every flag has a physical or size range)."""


@dataclass(frozen=True)
class Flag:
    cli: str
    """``module:function`` of the entry point, ``main(argv) -> int``."""
    prefix: tuple[str, ...]
    """Arguments before the flag (the subcommand)."""
    flag: str
    nargs: int
    bad: tuple[str, ...]
    """Values that must be rejected in addition to NON_NUMBERS (where those apply)."""
    numeric: bool = True
    valid: str = "0.1"
    """A valid value for the other positions of a multi-value flag."""


PERIOD = ("lipm_opt.__main__:main", ("period",))
STEP = ("lipm_opt.__main__:main", ("step",))
BENCH = ("lipm_opt.bench:main", ())
INTS = ("1.5", "1e9", "10**9", "True", "-1", "0", "1000000000")

SIM = "sim.__main__:main"
WALK = (SIM, ("walk", "--steps", "1"))
STAND = (SIM, ("stand", "--seconds", "0.01"))
SIM_BENCH = (SIM, ("bench", "--quick", "--no-progress"))
PUSH = (SIM, ("push", "--quick", "--no-progress"))
ROBOTS = (SIM, ("robots",))
SWEEP = (SIM, ("sweep", str(ROOT / "sim" / "sweep" / "specs" / "throughput.toml"), "--dry-run"))
REPORT = (SIM, ("sweep",))
SIM_INTS = ("1.5", "1e9", "10**9", "True", "-1")
ROBOT_BAD = ("bogus", "", "nope.toml", "missing/bot.toml", "LEGS")
JSON_BAD = ("x.txt", "noext", ".", "/", "/proc/x/w.json", "missing/w.json")
VIDEO_BAD = ("w.avi", "w", "w.mp3", ".", "/proc/x/w.gif", "missing/w.gif")
CSV_BAD = ("x.txt", "noext", ".", "/", "/proc/x/w.csv", "missing/w.csv")

FLAGS = [
    Flag(*PERIOD, "--height", 1, ("0", "-0.59", "1e-320", "100")),
    Flag(*PERIOD, "--gravity", 1, ("0", "-9.81", "1e-9", "1000")),
    Flag(*PERIOD, "--v", 1, ("11", "-11")),
    Flag(*PERIOD, "--r", 1, ("0", "1", "-0.25", "1.5")),
    Flag(*PERIOD, "--ds", 1, ("1.5", "-2")),
    Flag(*PERIOD, "--n", 1, (*INTS, "201"), numeric=False),
    Flag(*PERIOD, "--com-pos", 1, ("1001", "-5000")),
    Flag(*PERIOD, "--com-vel", 1, ("10.5", "-20")),
    Flag(*PERIOD, "--zmp0", 1, ("2000",)),
    Flag(*PERIOD, "--zmp-vel0", 1, ("11",)),
    Flag(*PERIOD, "--t-min", 1, ("-1", "101")),
    Flag(*PERIOD, "--t-max", 1, ("0", "-1", "101", "0.01")),
    Flag(*PERIOD, "--search", 2, ("0", "-1", "1e-6", "1e-5", "101"), valid="0.05"),
    Flag(*PERIOD, "--plot", 1, ("f.xyz", "noext", "s.mp4", ".", "/", "/proc/x/f.png"), numeric=False),
    Flag(*STEP, "--height", 1, ("0", "-0.59", "1e-320", "100")),
    Flag(*STEP, "--gravity", 1, ("0", "-9.81", "1000")),
    Flag(*STEP, "--period", 1, ("0", "-1", "0.01", "11")),
    Flag(*STEP, "--r", 1, ("0", "1", "-0.1", "0.999999", "0.995")),
    Flag(*STEP, "--dss", 1, ("1.5", "-2")),
    Flag(*STEP, "--lateral-dss", 1, ("1.5",)),
    Flag(*STEP, "--n", 1, (*INTS, "201", "1000"), numeric=False),
    Flag(*STEP, "--com-pos", 2, ("1001", "-5000")),
    Flag(*STEP, "--com-vel", 2, ("11", "-20")),
    Flag(*STEP, "--zmp0", 2, ("1001",)),
    Flag(*STEP, "--swing-start", 3, ("1001",)),
    Flag(*STEP, "--swing-height", 1, ("-0.01", "1.5")),
    Flag(*STEP, "--step-length", 1, ("5", "-1", "0.81")),
    Flag(*STEP, "--step-width", 1, ("-0.1", "0.61", "5")),
    Flag(*STEP, "--thesis-offsets", 2, ("1.5", "-3")),
    Flag(*STEP, "--reach", 2, ("0", "-0.5", "1.5")),
    Flag(*STEP, "--step-length-bounds", 2, ("-1", "0.9"), valid="0.0"),
    Flag(*STEP, "--step-width-bounds", 2, ("-0.1", "0.7"), valid="0.1"),
    Flag(*STEP, "--stance", 1, ("middle", "LEFT", "0", ""), numeric=False),
    Flag(*STEP, "--policy", 1, ("psychic", "Thesis", ""), numeric=False),
    Flag(*STEP, "--plot", 1, ("f.xyz", "noext", "s.mp4", ".", "/proc/x/f.png"), numeric=False),
    Flag(*BENCH, "--calls", 1, (*INTS, "100001"), numeric=False),
    Flag(
        *BENCH,
        "--out",
        1,
        ("x.txt", "noext", ".", "/", "/proc/x/b.json", "missing/b.json"),
        numeric=False,
    ),
    # python -m sim walk (ranges of sim.walk.add_arguments = those of WalkParameters)
    Flag(*WALK, "--robot", 1, ROBOT_BAD, numeric=False),
    Flag(*WALK, "--controller", 1, ("QP", "mpc", ""), numeric=False),
    Flag(*WALK, "--qp-solver", 1, ("nope", "", "OSQP"), numeric=False),
    Flag(*WALK, "--steps", 1, (*SIM_INTS, "100001", "1000000000"), valid="1"),
    Flag(*WALK, "--period", 1, ("0", "-1", "0.19", "5.5")),
    Flag(*WALK, "--double-support-ratio", 1, ("0", "-0.1", "0.95", "1.5")),
    Flag(*WALK, "--single-support-length", 1, ("-0.2", "0.2")),
    Flag(*WALK, "--step-length", 1, ("-0.31", "0.61", "5")),
    Flag(*WALK, "--step-width", 1, ("-0.01", "0.41")),
    Flag(*WALK, "--swing-height", 1, ("0", "-0.05", "0.21")),
    Flag(*WALK, "--swing-cruise", 1, ("-0.1", "0.95", "nan")),
    Flag(*WALK, "--turn", 1, ("25", "-21", "20.5", "360")),
    Flag(*WALK, "--velocity-policy", 1, ("psychic", "Thesis", ""), numeric=False),
    Flag(*WALK, "--control-rate", 1, ("0", "-150", "49", "1001")),
    Flag(*WALK, "--gain-time", 1, ("0", "-0.008", "0.051", "0.02")),
    Flag(*WALK, "--seed", 1, (*SIM_INTS, "4294967296"), valid="0"),
    Flag(*WALK, "--ft-noise", 1, ("-1", "101")),
    Flag(*WALK, "--ft-torque-noise", 1, ("-1", "11")),
    Flag(*WALK, "--load-feedforward", 1, ("pid", ""), numeric=False),
    Flag(*WALK, "--base-state", 1, ("guess", ""), numeric=False),
    Flag(*WALK, "--imu-noise", 1, ("-0.01", "0.2")),
    Flag(*WALK, "--terrain", 1, ("x", "plate:abc@1", "plate:0.02", "ramp:90deg@1"), numeric=False),
    Flag(*WALK, "--feedback-rate", 1, ("-1", "1001")),
    Flag(*WALK, "--feedback-free-time", 1, ("sometimes", "Always", "1"), numeric=False),
    Flag(
        *WALK,
        "--feedback-period-range",
        1,
        ("0.8", "0:1.5", "1.1:1.5", "0.8:0.9", "0.8:6", "a:b", "nan:1.5", "0.8:1.5:2", ""),
        numeric=False,
    ),
    Flag(*WALK, "--stop-min-period", 1, ("-0.1", "5.1")),
    Flag(*WALK, "--speed-profile", 1, ("0:0,1", "1:0,0:1", "0:20", "a:b", ""), numeric=False),
    Flag(*WALK, "--base-angular-velocity", 1, ("guess", ""), numeric=False),
    Flag(*WALK, "--gyro-noise", 1, ("-0.01", "1.1")),
    Flag(*WALK, "--gyro-bias", 3, ("-0.11", "0.2"), valid="0.0"),
    Flag(*WALK, "--json", 1, JSON_BAD, numeric=False),
    Flag(*WALK, "--log", 1, CSV_BAD, numeric=False),
    Flag(*WALK, "--plots", 1, ("/proc/x/plots", "missing/plots", ""), numeric=False),
    Flag(*WALK, "--video", 1, VIDEO_BAD, numeric=False),
    # python -m sim stand
    Flag(*STAND, "--robot", 1, ROBOT_BAD, numeric=False),
    Flag(*STAND, "--seconds", 1, ("0", "-1", "1e-9", "0.0005", "3601")),
    Flag(*STAND, "--video", 1, VIDEO_BAD, numeric=False),
    # python -m sim bench
    Flag(*SIM_BENCH, "--robot", 1, ROBOT_BAD, numeric=False),
    Flag(*SIM_BENCH, "--workers", 1, (*SIM_INTS, "0", "65"), valid="1"),
    Flag(*SIM_BENCH, "--json", 1, JSON_BAD, numeric=False),
    Flag(*SIM_BENCH, "--only", 2, ("bogus", "", "Turning"), numeric=False, valid="turning"),
    # python -m sim push
    Flag(*PUSH, "--robot", 1, ROBOT_BAD, numeric=False),
    Flag(*PUSH, "--controller", 1, ("QP", ""), numeric=False),
    Flag(*PUSH, "--velocity-policy", 1, ("psychic", ""), numeric=False),
    Flag(*PUSH, "--direction", 1, ("z", "+x", "", "X"), numeric=False),
    Flag(*PUSH, "--force", 1, ("-1", "10001")),
    Flag(*PUSH, "--duration", 1, ("0", "-0.1", "1.5", "0.0001")),
    Flag(*PUSH, "--step", 1, (*SIM_INTS, "0", "5", "100001"), valid="1"),
    Flag(*PUSH, "--phase", 1, ("-0.1", "1", "1.5")),
    Flag(*PUSH, "--support", 1, ("", "triple", "1"), numeric=False),
    Flag(*PUSH, "--steps", 1, (*SIM_INTS, "0", "100001"), valid="4"),
    Flag(*PUSH, "--max-force", 1, ("0", "-1", "10001")),
    Flag(*PUSH, "--resolution", 1, ("0", "-1", "1e-300", "0.5", "10001", "500")),
    Flag(*PUSH, "--workers", 1, (*SIM_INTS, "0", "65"), valid="1"),
    Flag(*PUSH, "--json", 1, JSON_BAD, numeric=False),
    Flag(*PUSH, "--log", 1, CSV_BAD, numeric=False),
    Flag(*PUSH, "--out", 1, ("/proc/x/a.jsonl", "missing/a.jsonl", "a.json"), numeric=False),
    Flag(*PUSH, "--dask", 1, ("", "nonsense", "tcp://"), numeric=False),
    Flag(*PUSH, "--feedback-rate", 1, ("-1", "1001")),
    Flag(*PUSH, "--feedback-free-time", 1, ("sometimes", "Always", "1"), numeric=False),
    Flag(*PUSH, "--feedback-period-range", 1, ("0:1.5", "0.8:6", "a:b", ""), numeric=False),
    # python -m sim robots
    Flag(*ROBOTS, "--json", 1, JSON_BAD, numeric=False),
    # python -m sim sweep (the spec validated, no walk run: --dry-run)
    Flag(*SWEEP, "--workers", 1, (*SIM_INTS, "0", "65"), valid="1"),
    Flag(*SWEEP, "--dask", 1, ("", "nonsense", "tcp://"), numeric=False),
    Flag(*SWEEP, "--out", 1, ("/proc/x/a.jsonl", "missing/a.jsonl", "/etc/passwd"), numeric=False),
    Flag(*SWEEP, "--plots", 1, ("/etc/passwd",), numeric=False),
    Flag(*SWEEP, "--table", 1, ("/proc/x/t.md", "missing/t.csv"), numeric=False),
    Flag(*SWEEP, "--by", 1, ("nosuchkey", "seed,nosuch"), numeric=False),
    Flag(*REPORT, "--report", 1, ("/nonexistent/r.jsonl", "", "/etc/passwd"), numeric=False),
]


def _cases() -> list[tuple[Flag, list[str]]]:
    out = []
    for f in FLAGS:
        values = (*NON_NUMBERS, *f.bad) if f.numeric else f.bad
        for v in values:
            for pos in range(f.nargs):  # the bad value in each position, valid ones elsewhere
                argv = [f.valid] * f.nargs
                argv[pos] = v
                out.append((f, argv))
    # Seeded random garbage: printable junk and numbers far outside any range.
    rng = np.random.default_rng(13)
    alphabet = list("abcxyz!@#$%^&*()_+=-,;:'\"[]{}<>?/\\| ")
    for f in FLAGS:
        for _ in range(2):
            if f.numeric or f.flag in ("--n", "--calls"):
                junk = "".join(rng.choice(alphabet, size=int(rng.integers(1, 8))))
                big = f"{rng.choice([-1, 1]) * 10.0 ** rng.uniform(12, 300):.6g}"
                for v in (junk, big):
                    out.append((f, [v] + [f.valid] * (f.nargs - 1)))
    return out


CASES = _cases()


def _entry(path: str):  # type: ignore[no-untyped-def]
    mod, fn = path.split(":")
    return getattr(importlib.import_module(mod), fn)


@pytest.mark.parametrize(
    ("flag", "values"), CASES, ids=[f"{f.prefix[:1]}{f.flag}={'|'.join(v)}" for f, v in CASES]
)
def test_bad_value_exits_2_with_one_line(flag: Flag, values: list[str], capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative output paths land in a scratch directory
    argv = [*flag.prefix, flag.flag, *values]
    code = _entry(flag.cli)(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, (argv, code, captured.err)
    assert len(lines) == 1, (argv, captured.err)
    assert lines[0].startswith("error: ") and "Traceback" not in captured.err
    assert flag.flag in lines[0], (argv, lines[0])  # the flag the user typed, not an API field
    assert captured.out == "", (argv, captured.out)  # nothing ran, nothing printed
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_fuzz_covers_every_value_taking_flag():
    """A new flag of these CLIs must get a row in FLAGS."""
    from lipm_opt.__main__ import _parser

    parser = _parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, prefix in (("period", ("period",)), ("step", ("step",))):
        taking = {
            a.option_strings[-1]
            for a in sub.choices[name]._actions
            if a.option_strings and a.nargs != 0 and a.dest != "help"
        }
        covered = {f.flag for f in FLAGS if f.prefix == prefix}
        assert taking <= covered, taking - covered


def test_fuzz_covers_every_value_taking_sim_flag():
    """Every value-taking flag of python -m sim stand|walk|push|bench|robots has a row."""
    from sim.__main__ import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        taking = {
            a.option_strings[-1]
            for a in parser._actions
            if a.option_strings and a.nargs != 0 and a.dest != "help"
            and not isinstance(a, argparse.BooleanOptionalAction)
        }  # fmt: skip
        covered = {f.flag for f in FLAGS if f.cli == SIM and f.prefix[0] == name}
        assert taking and taking <= covered, (name, taking - covered)


@pytest.mark.parametrize(
    "argv",
    [
        ["-m", "lipm_opt", "step", "--com-pos", "1e308", "0"],
        ["-m", "lipm_opt", "period", "--plot", "f.xyz"],
        ["-m", "lipm_opt.bench", "--calls", "1000000000"],
        ["-m", "lipm_opt.bench", "--out", "/proc/x/b.json"],
        ["-m", "sim", "walk", "--seed", "-1"],
        ["-m", "sim", "bench", "--quick", "--only", "turning", "bogus"],
    ],
)
def test_end_to_end_subprocess(argv: list[str]):
    res = subprocess.run(
        [sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False
    )
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
