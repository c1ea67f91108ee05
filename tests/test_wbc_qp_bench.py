"""The benchmark command runs and meets the per-tick accuracy target (timings are not asserted)."""

from __future__ import annotations

import json
from pathlib import Path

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
