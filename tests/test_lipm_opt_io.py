"""lipm_opt.io: output paths checked before a run, atomic writes (old file or new, never half)."""

import os

import pytest

from lipm_opt import InvalidParameterError
from lipm_opt.io import (
    OutputPathError,
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
    check_output_path,
)


def test_check_output_path(tmp_path):
    ok = check_output_path(tmp_path / "a.json", "--out", (".json",))
    assert ok == tmp_path / "a.json" and not ok.exists()  # nothing created
    assert check_output_path(tmp_path / "B.PNG", "--plot", (".png",)).name == "B.PNG"
    cases = [
        (tmp_path / "a.txt", "end in .json"),
        (tmp_path / "noext", "(got 'none')"),
        (tmp_path, "is a directory"),
        (f"{tmp_path}/", "must name a file"),
        (tmp_path / "missing" / "a.json", "does not exist"),
        ("", "must name a file"),
    ]
    for path, message in cases:
        with pytest.raises(OutputPathError, match=r"^--out ") as info:
            check_output_path(path, "--out", (".json",))
        assert message in str(info.value)
        assert isinstance(info.value, InvalidParameterError) and isinstance(info.value, ValueError)
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        with pytest.raises(OutputPathError, match="not writable"):
            check_output_path(ro / "a.json", "--out", (".json",))


def test_atomic_write_replaces_or_keeps_the_old_file(tmp_path):
    target = tmp_path / "r.json"
    atomic_write_text(target, '{"a": 1}')
    assert target.read_text() == '{"a": 1}'
    atomic_write_bytes(target, b'{"a": 2}')
    assert target.read_bytes() == b'{"a": 2}'

    def crash(tmp):
        tmp.write_text('{"a": 3, "half')  # a partial file, then a failure
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(target, crash)
    assert target.read_bytes() == b'{"a": 2}'  # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]  # no temporary left
    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "new.json", crash)
    assert not (tmp_path / "new.json").exists()  # none, not half of one
    mask = os.umask(0)
    os.umask(mask)
    assert (target.stat().st_mode & 0o777) == (0o666 & ~mask)  # a normal file, not mkstemp's 0600
