"""``sim.sweep``: spec validation, the runner on the local pool and on a Dask LocalCluster
(through its scheduler address) giving identical rows, a killed sweep resumed to the same file,
a raising run as an error row, and the report against the rows it summarises."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

from sim.__main__ import main as sim_main
from sim.sweep import Perturbation, ResultsFile, Run, SpecError, load_spec, parse_spec, run_sweep
from sim.sweep.runner import execute, walk_summary, without_timing
from sim.walk import WalkParameters

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"steps": 1, "settle_time": 0.1, "start_duration": 0.5, "hold_time": 0.2}

# Three short walks: seeded joint samples of a plant perturbation, a sensor delay and F/T noise.
SPEC = """
name = "tiny"
description = "three one-step walks"
[base]
steps = 1
settle_time = 0.1
start_duration = 0.5
hold_time = 0.2
control_rate = 250.0
[random]
count = 3
seed = 7
[random.axes]
"perturb.mass_scale" = { uniform = [0.9, 1.1] }
"perturb.sensor_delay" = { integers = [0, 2] }
ft_force_noise = { uniform = [0.5, 2.0] }
"""


def _cli(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sim", "sweep", *args], cwd=ROOT, capture_output=True, text=True,
        timeout=300, **kw,
    )  # fmt: skip


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "tiny.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def pool_file(spec_file: Path) -> Path:
    out = spec_file.with_name("pool.jsonl")
    res = _cli(str(spec_file), "--workers", "2", "--out", str(out), "--no-progress")
    assert res.returncode == 0, res.stderr
    return out


# ----------------------------------------------------------------------------------- spec
def test_grids_lists_and_seeded_samples_expand_as_specified() -> None:
    spec = parse_spec(
        {
            "name": "g",
            "base": dict(SHORT, steps=2),
            "push": {"step": 2},
            "axes": {
                "push": {"force": {"start": 0, "stop": 300, "step": 50}},
                "period": {"start": 0.8, "stop": 1.2, "num": 5},
                "perturb.com_offset.y": [0.0, 0.01],
            },
            "random": {"count": 4, "seed": 3, "axes": {"push.direction": {"choice": ["x", "y"]}}},
        }
    )
    assert spec.axes["push.force"] == [0, 50, 100, 150, 200, 250, 300]
    assert spec.axes["period"] == pytest.approx([0.8, 0.9, 1.0, 1.1, 1.2], abs=1e-15)
    runs = spec.runs()
    assert len(runs) == spec.size == 7 * 5 * 2 * 4
    r = runs[-1]
    assert r.push is not None and r.push.force == 300 and r.push.step == 2
    assert r.params.period == pytest.approx(1.2) and r.perturbation.com_offset == (0.0, 0.01, 0.0)
    import numpy as np

    # The documented generator of the key; more samples keep the first ones.
    expected = np.random.default_rng([3, zlib.crc32(b"push.direction")]).integers(0, 2, 4)
    assert [s.sample["push.direction"] for s in runs[:4]] == [["x", "y"][i] for i in expected]
    assert len({x.key for x in runs}) == len(runs)  # equal draws stay distinct runs
    more = parse_spec({**spec.normalised(), "random": {
        "count": 6, "seed": 3, "axes": {"push.direction": {"choice": ["x", "y"]}}}})  # fmt: skip
    assert {r.key for r in runs} < {r.key for r in more.runs()}
    # The hash ignores the description; it changes with any hashed value.
    again = parse_spec({**spec.normalised(), "description": "other", "random": {
        "count": 4, "seed": 3, "axes": {"push.direction": {"choice": ["x", "y"]}}}})  # fmt: skip
    assert again.hash == spec.hash
    assert (
        parse_spec({"name": "g", "axes": {"period": [1.0]}}).hash
        != parse_spec({"name": "g", "axes": {"period": [0.9]}}).hash
    )


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("[axes]\nperiod = [1.0, 20.0]", ("axes.period[1]", "[0.2, 5] s")),
        ("[axes]\nperod = [1.0]", ("axes.perod", "unknown key")),
        ("[axes]\nperiod = { start = 0.8, stop = 1.0, num = 0 }", ("axes.period.num", "[1, 10000]")),
        ('[axes]\n"perturb.mass_scale" = [1.0, 3.0]', ("axes.perturb.mass_scale[1]", "[0.5, 2]")),
        ('[axes]\n"push.force" = [0, 100]\n[push]\nstep = 5', ("push.step", "[1, 1]")),
        ("[random]\ncount = 0\n[random.axes]\nseed = { integers = [0, 3] }", ("random.count",)),
        ("[random]\ncount = 2\n[random.axes]\nperiod = { gauss = [1, 0.1] }", ("random.axes.period",)),
        ("[axes]\nperiod = [1.0, 1.0]", ("axes.period[1]", "duplicate")),
        ('colour = "red"', ("colour", "unknown top-level key")),
    ],
)
def test_spec_errors_are_one_line_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, words: tuple[str, ...]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "bad"\n{body}\n[base]\nsteps = 1\n')
    with pytest.raises(SpecError):
        load_spec(path).runs()
    assert sim_main(["sweep", str(path), "--out", str(tmp_path / "x.jsonl")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: sweep: ")
    for w in words:
        assert w in err
    assert not (tmp_path / "x.jsonl").exists()


def test_cli_flag_errors_exit_2_before_running(
    tmp_path: Path, spec_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for args, word in [
        (("--workers", "0"), "--workers"),
        (("--workers", "1.5"), "--workers"),
        (("--dask", "not an address"), "--dask"),
        (("--out", str(tmp_path / "r.json")), "--out"),
        (("--out", str(tmp_path / "no" / "r.jsonl")), "does not exist"),
        (("--table", str(tmp_path / "t.txt")), "--table"),
        (("--by", "nope"), "--by nope"),
        (("--report", str(tmp_path / "none.jsonl")), "not both"),
    ]:
        assert sim_main(["sweep", str(spec_file), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and word in err, err
    res = _cli(str(spec_file), "--dask", "tcp://")  # end to end: no traceback, nothing run
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "--dask" in res.stderr
    assert "Traceback" not in res.stderr and not list(tmp_path.iterdir())


def test_default_path_does_not_import_dask() -> None:
    code = (
        "import sys, sim.__main__, sim.sweep, sim.sweep.cli, sim.sweep.report;"
        "sim.__main__.build_parser();"
        "assert not {'dask', 'distributed'} & set(sys.modules), 'dask imported'"
    )
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=120)


# --------------------------------------------------------------------------------- runner
def test_a_raising_run_is_a_row_and_pool_rows_equal_serial_walks(tmp_path: Path) -> None:
    bad = Run(WalkParameters(**SHORT), perturbation=Perturbation(body_mass_scale={"torso": 1.1}))
    row = execute(bad, {"name": "e", "hash": "0"})
    assert row["status"] == "error" and row["outcome"] is None
    assert row["error"].startswith("PerturbationError: body_mass_scale: no body named 'torso'")
    params = WalkParameters(**SHORT, control_rate=250.0, ft_force_noise=1.0, seed=3)
    good = Run(params, perturbation=Perturbation(mass_scale=1.1), index=1)
    out = tmp_path / "err.jsonl"
    outcome = run_sweep([bad, good], workers=1, out=out, progress=False, step_records=True)
    assert outcome.errors == 1 and outcome.ran == 2 and not outcome.lost
    rows = _rows(out)
    assert without_timing(rows[0]) == without_timing({**row, "spec": {}})
    # The pool's walk is the serial walk (same perturbed plant), timings aside.
    from sim.sweep import apply_perturbation
    from sim.walk import WalkSimulation

    sim = WalkSimulation(params)
    apply_perturbation(sim, Perturbation(mass_scale=1.1))
    serial = json.loads(json.dumps(sim.run().summary()))
    pooled = walk_summary(rows[1])
    timing = ("wall_time", "real_time_factor", "tick_us_median", "tick_us_p90")
    assert {k: v for k, v in pooled.items() if k not in timing} == {
        k: v for k, v in serial.items() if k not in timing
    }
    assert rows[1]["outcome"]["survived"] == (not serial["fell"] and serial["stopped"])
    again = run_sweep([bad, good], workers=1, out=out, progress=False)  # nothing is run again
    assert again.ran == 0 and again.skipped == 2 and len(_rows(out)) == 2


def test_torn_last_line_is_dropped_and_reported(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text('{"key": "a", "x": 1}\n{"key": "b", "x": 2}\n{"key": "c", "x')
    f = ResultsFile(path)
    assert [r["key"] for r in f.read(repair=True)] == ["a", "b"] and f.dropped == 1
    assert path.read_text() == '{"key": "a", "x": 1}\n{"key": "b", "x": 2}\n'
    f.append({"key": "d"})
    assert [r["key"] for r in ResultsFile(path).read()] == ["a", "b", "d"]


@pytest.mark.filterwarnings("ignore:Port .* is already in use")
def test_dask_local_cluster_gives_the_pool_rows(spec_file: Path, pool_file: Path) -> None:
    distributed = pytest.importorskip("distributed")
    import logging

    rows = _rows(pool_file)
    spec = load_spec(spec_file)
    runs = spec.runs()
    assert [r["key"] for r in rows] == [r.key for r in runs]  # run order, all there
    assert all(r["status"] == "ok" and r["spec"] == spec.meta for r in rows)
    assert {r["perturbation"]["sensor_delay"] for r in rows} == {
        s.perturbation.sensor_delay for s in runs
    }
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        out = spec_file.with_name("dask.jsonl")
        res = _cli(str(spec_file), "--dask", address, "--out", str(out), "--no-progress")
    assert res.returncode == 0, res.stderr
    assert "Dask" in res.stdout
    dask_rows = _rows(out)
    assert [without_timing(r) for r in dask_rows] == [without_timing(r) for r in rows]
    # Different processes ran them: the rows are equal, not copies of one run.
    workers = {r["timing"]["worker"] for r in rows} | {r["timing"]["worker"] for r in dask_rows}
    assert len(workers) >= 3


def test_killed_sweep_resumes_to_the_same_file(spec_file: Path, pool_file: Path) -> None:
    out = spec_file.with_name("killed.jsonl")
    cmd = [sys.executable, "-m", "sim", "sweep", str(spec_file), "--out", str(out), "--no-progress"]
    cmd += ["--workers", "1"]  # rows one after the other
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and out.read_text().endswith("\n"):
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its pool workers
        proc.wait()
    first = _rows(out)
    assert 1 <= len(first) < 3, "the kill must come after the first rows and before the last"
    with out.open("a") as f:  # and a torn line, as a kill during a write leaves it
        f.write('{"key": "deadbeef", "status": "o')
    res = _cli(str(spec_file), "--out", str(out), "--no-progress")
    assert res.returncode == 0, res.stderr
    assert f"{len(first)} already there" in res.stdout and "1 torn line dropped" in res.stdout
    final = _rows(out)
    keys = [r["key"] for r in final]
    assert len(keys) == len(set(keys)) == 3
    assert [without_timing(r) for r in final] == [without_timing(r) for r in _rows(pool_file)]
    # The rows written before the kill were kept, not recomputed.
    by_key = {r["key"]: r for r in final}
    assert all(by_key[r["key"]]["timing"] == r["timing"] for r in first)


# --------------------------------------------------------------------------------- report
def test_report_groups_and_plots_a_results_file(
    tmp_path: Path, pool_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "t.csv"
    args = [
        "sweep",
        "--report",
        str(pool_file),
        "--plots",
        str(tmp_path / "plots"),
        "--table",
        str(table),
    ]
    assert sim_main(args) == 0
    rows = _rows(pool_file)
    (line,) = list(csv.DictReader(table.open()))  # no grid axes: one group of all the rows
    assert int(line["runs"]) == 3
    assert int(line["survived"]) == sum(r["outcome"]["survived"] for r in rows)
    mean = sum(r["outcome"]["com_rms_xy"] for r in rows) / 3 * 1e3
    assert float(line["CoM RMS xy [mm]"]) == pytest.approx(mean, rel=1e-12)
    pngs = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert "rms_vs_perturb_mass_scale.png" in pngs and "rms_vs_ft_force_noise.png" in pngs
    assert all((tmp_path / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    capsys.readouterr()
    assert sim_main(["sweep", "--report", str(pool_file), "--by", "perturb.sensor_delay"]) == 0
    delays = {r["perturbation"]["sensor_delay"] for r in rows}
    assert capsys.readouterr().out.count("\n| ") == len(delays)  # a line per delay


def test_a_terrain_axis_reaches_the_plant() -> None:
    """The terrain of a spec's axis is the walk's ground: each run's plant has the terrain's
    world boxes with their tops at the profile's height (MuJoCo's compiled geoms), and a bad
    terrain text is refused naming its axis entry."""
    import mujoco

    from sim.walk import WalkSimulation

    spec = load_spec(ROOT / "sim" / "sweep" / "specs" / "terrain.toml")
    runs = spec.runs()
    terrains = {r.params.terrain for r in runs}
    assert len(runs) == 36 and terrains >= {"plate:0.02@1.0", "ramp:3deg@1.15+1.0"}
    assert {r.params.ground_adaptation for r in runs} == {False, True}
    for text, top, x0 in (("plate:0.02@1.0", 0.02, 1.0), ("step:0.01@1.15", 0.01, 1.15)):
        run = next(r for r in runs if r.params.terrain == text)
        m = WalkSimulation(run.params).model
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "terrain_0")
        assert g >= 0 and m.geom_bodyid[g] == 0
        assert m.geom_pos[g, 2] + m.geom_size[g, 2] == pytest.approx(top, abs=1e-12)
        assert m.geom_pos[g, 0] - m.geom_size[g, 0] == pytest.approx(x0, abs=1e-12)
    with pytest.raises(SpecError, match=r"axes\.terrain\[1\].*terrain"):
        parse_spec({"name": "t", "axes": {"terrain": ["", "plate:9@1"]}}).runs()


def test_every_example_spec_validates() -> None:
    """The example specs load and build every run (what --dry-run checks before a sweep)."""
    sizes = {}
    for path in sorted((ROOT / "sim" / "sweep" / "specs").glob("*.toml")):
        sizes[path.stem] = len(load_spec(path).runs())
    assert sizes["robustness"] >= 500 and sizes["push_map"] == 112
    assert sizes["push_map_feedback"] == 9 * 3 * 2 * 8 * 2 and sizes["terrain"] == 36
    assert sizes["terrain_edges"] == 2 * 2 * 10
    assert min(sizes.values()) >= 1 and len(sizes) >= 9
