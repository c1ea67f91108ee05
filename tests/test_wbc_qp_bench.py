"""The benchmark command runs and meets the per-tick accuracy target (timings are not asserted)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wbc_qp import bench
from wbc_qp.bench import main


def test_bench_writes_json_and_meets_the_accuracy_target(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    assert main(["--ticks", "40", "--solvers", "daqp", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    methods = {(r["scenario"], r["method"]) for r in report["results"]}
    assert {("squat", "pinv"), ("squat", "qp/daqp"), ("swing", "qp/daqp/qpsolvers")} <= methods
    for r in report["results"]:
        if r["method"].startswith("pink/"):  # a peer's row (compare extra): its accuracy is its own
            continue
        assert r["tick_error_m"] <= report["target_tick_error_m"]
        assert r["fallbacks"] == 0
        assert r["p90_us"] >= r["median_us"] > 0.0


def _fail_if_run() -> None:
    raise AssertionError("the benchmark started before its arguments were checked")


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--ticks", "1000000000"], "--ticks must be in [20, 1000000]"),
        (["--ticks", "abc"], "--ticks must be an integer"),
        (["--out", "/proc/no_such_dir/w.json"], "--out directory"),
        (["--out", "."], "--out must be a file path"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_before_the_run(
    argv: list[str], needle: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(bench, "load_model", _fail_if_run)
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


def test_stress_rows_have_no_violation_and_no_fallback(tmp_path: Path) -> None:
    out = tmp_path / "stress.json"
    out.write_text("old")
    assert main(["--ticks", "60", "--solvers", "osqp", "--scenarios", "stress", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert len(report["stress"]) == 4  # double/left x gain_time 1 ms / 8 ms
    for r in report["stress"]:
        assert r["position_violation_rad"] <= 1e-9 and r["velocity_violation_rad_s"] <= 1e-9
        assert r["fallbacks"] == 0 and r["qp_failures"] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["stress.json"]  # no temporary file left


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    out.write_text("old")

    with pytest.raises(TypeError):
        bench.write_atomic(out, 123)  # type: ignore[arg-type]  # write fails mid-way
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
