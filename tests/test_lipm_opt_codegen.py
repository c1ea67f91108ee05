"""lipm_opt.codegen (issue 14): the generated C planner, compiled with the system C compiler and
loaded back (casadi.external for the generated functions, ctypes for the C API), against the
Python planner (1e-12 on seeded random gaits), the LIPM ODE (scipy), boundary conditions and
finite differences; the C root finder against solve_period; the example program and the CLI."""

import json
import math
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lipm_opt import (
    GaitParameters,
    Lipm,
    NoRootError,
    case2_model,
    codegen,
    plan_step,
    quintic_swing,
    solve_period,
)
from lipm_opt.__main__ import main
from lipm_opt.period import case1_functions

TOL = 1e-12
FIG28 = {"v": 0.5, "double_support_ratio": 0.25, "single_support_length": 0.1}
needs_cc = pytest.mark.skipif(
    codegen.find_compiler() is None, reason="no C compiler (cc, gcc or clang) on PATH"
)


@pytest.fixture(scope="session")
def c_dir(tmp_path_factory):
    """Generated sources (3 preview steps, case I with 4 steps) and libzw_planner.so: one compile."""
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    out = tmp_path_factory.mktemp("zw_c")
    codegen.generate(out, 3, case1_steps=4)
    codegen.build_shared(out)
    return out


@pytest.fixture(scope="session")
def planner(c_dir):
    return codegen.load(c_dir)


def external(c_dir, name):
    return ca.external(name, str(c_dir / "libzw_planner.so"))


def random_gait(rng, i):
    return GaitParameters(
        period=rng.uniform(0.5, 1.5),
        double_support_ratio=rng.uniform(0.1, 0.4),
        single_support_length=rng.uniform(-0.05, 0.1),
        lateral_single_support_length=rng.uniform(-0.02, 0.02),
        swing_height=rng.uniform(0.0, 0.1),
        com_height=rng.uniform(0.3, 1.2),
        gravity=rng.uniform(9.7, 9.9),
        step_length=rng.uniform(-0.1, 0.4),
        step_width=rng.uniform(0.05, 0.3),
        velocity_policy=("measured", "thesis")[i % 2],
        landing_height=None if i % 3 else rng.uniform(-0.02, 0.02),
        n_preview=3,
    )


def assert_scaled(c_value, py_value, scale, what):
    """|C - Python| / scale <= 1e-12: scale L [m] for positions, L ω or L / T for rates."""
    err = np.max(np.abs(np.asarray(c_value) - np.asarray(py_value))) / scale
    assert err <= TOL, f"{what}: {err:.3g}"


def test_c_replan_and_ticks_match_plan_step_on_random_gaits(planner):
    """C API (ctypes) vs plan_step: steps, footholds, CoM x, ẋ/ω, ẍ/ω², ZMP, swing (x, ẋ T, ẍ T²),
    all to 1e-12 of the plan's length scale L = max(1 m, largest foothold distance)."""
    rng = np.random.default_rng(14)
    for i in range(60):
        gait = random_gait(rng, i)
        w = gait.omega
        pos = rng.uniform(-0.05, 0.05, 2)
        zmp0 = rng.uniform(-0.05, 0.05, 2) + np.array([0.0, 0.1])
        side = ("left", "right")[int(rng.integers(2))]
        # a measured velocity that asks for a step (Δx, Δy) in the walking range (2.33)
        model = case2_model(3, gait.period, gait.double_support_ratio, w)
        sign = -1.0 if side == "left" else 1.0
        ds = (gait.single_support_length, sign * gait.lateral_single_support_length)
        want = (rng.uniform(-0.1, 0.4), sign * rng.uniform(0.05, 0.3))
        vel = np.array([
            w * (model.reductions[k].xu_coeffs @ [zmp0[d], ds[d], want[d]] - pos[d])
            for d, k in enumerate(("uniform", "alternating"))
        ]) + rng.uniform(-0.02, 0.02, 2)  # fmt: skip
        start = rng.uniform(-0.3, 0.3, 3) * [1, 1, 0.1]
        yaw = rng.uniform(-0.3, 0.3, 2)
        t0 = float(rng.uniform(0.0, 10.0))
        ref = plan_step(gait, pos, vel, zmp0, side, start, t0, swing_yaw=tuple(yaw))
        out = planner.plan_step(gait, pos, vel, zmp0, side, start, t0, swing_yaw=yaw)
        arr = planner.array
        # length scale of the plan [m]: C and Python agree to 1e-12 of it
        size = max(1.0, float(np.max(np.abs(ref.footholds - zmp0))))
        assert size < 3.0
        assert_scaled(arr(out.step_length), ref.step_length, 1.0, "step_length")
        assert_scaled(arr(out.shifts).reshape(-1, 2), ref.shifts, 1.0, "shifts")
        assert_scaled(arr(out.footholds).reshape(-1, 2), ref.footholds, 1.0, "footholds")
        assert_scaled(arr(out.com_ref_velocity0), ref.com_ref_velocity0, w, "velocity")
        assert_scaled(arr(out.xu_target), ref.xu_target, 1.0, "xu_target")
        assert out.end == pytest.approx(ref.end, abs=TOL) and out.t0 == t0
        times = t0 + np.concatenate([[0.0], rng.uniform(0.0, ref.end - t0 + 1.0, 12)])
        times = np.concatenate([times, ref.zmp_trajectory.knots[1:]])  # piece boundaries
        tsw = ref.swing_duration
        for t in times:
            c_pos, c_vel, c_acc = planner.com_at(out, t)
            p_pos, p_vel, p_acc = (a[0] for a in ref.com(float(t)))
            assert_scaled(c_pos, p_pos, size, f"CoM at {t}")
            assert_scaled(c_vel, p_vel, size * w, f"CoM velocity at {t}")
            assert_scaled(c_acc, p_acc, size * w * w, f"CoM acceleration at {t}")
            zmp, zmp_vel = planner.zmp_at(out, t)
            assert_scaled(zmp, ref.zmp(float(t))[0], size, f"ZMP at {t}")
            zmp_rate = ref.zmp_trajectory.evaluate(float(t), 1)[0]
            assert_scaled(zmp_vel, zmp_rate, size * w, f"ZMP rate at {t}")
            s_pos, s_vel, s_acc, s_yaw = planner.swing_at(out, t)
            r_pos, r_vel, r_acc = (a[0] for a in ref.swing(float(t)))
            assert_scaled(s_pos, r_pos, size, f"swing at {t}")
            assert_scaled(s_vel, r_vel, size / tsw, f"swing velocity at {t}")
            assert_scaled(s_acc, r_acc, size / tsw**2, f"swing acceleration at {t}")
            r_yaw = [float(np.asarray(v).reshape(-1)[0]) for v in ref.swing_yaw(float(t))]
            assert_scaled(s_yaw * [1.0, tsw, tsw**2], np.multiply(r_yaw, [1.0, tsw, tsw**2]), 1.0, "yaw")


def test_c_com_solves_the_lipm_with_the_c_zmp(planner):
    """Independent of the Python planner: integrate ẍ = ω² (x - x_zmp(t)) (2.9) with the C ZMP from
    the C initial state; the C CoM is that solution (bounded: it ends at the final ZMP, at rest)."""
    gait = GaitParameters(period=0.8, double_support_ratio=0.2)
    out = planner.plan_step(gait, (0.01, 0.0), (0.1, 0.35), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 0.5)
    w2 = gait.omega**2
    x0, v0, _ = planner.com_at(out, 0.5)

    def rhs(t, y):
        zmp = planner.zmp_at(out, t)[0]
        return np.concatenate([y[2:], w2 * (y[:2] - zmp)])

    t_end = out.end
    knots = [out.plan[1 + codegen.PIECE_SIZE * k] for k in range(7)]
    t_eval = np.linspace(0.5, t_end, 40)
    sol = solve_ivp(rhs, (0.5, t_end), np.concatenate([x0, v0]), t_eval=t_eval, rtol=1e-12,
                    atol=1e-13, method="DOP853", max_step=0.01)  # fmt: skip
    assert sol.success and knots[0] == 0.5
    for k, t in enumerate(t_eval):
        pos, vel, _ = planner.com_at(out, t)
        np.testing.assert_allclose(pos, sol.y[:2, k], atol=2e-8)
        np.testing.assert_allclose(vel, sol.y[2:, k], atol=2e-7)
    # long after the preview the CoM rests on the held ZMP (x_u* = final ZMP)
    pos, vel, _ = planner.com_at(out, t_end + 12.0)
    np.testing.assert_allclose(pos, planner.zmp_at(out, t_end)[0], atol=1e-12)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)


def test_generated_functions_loaded_by_casadi_external(c_dir):
    """zw_gen_case2_coeffs vs Case2Model, zw_gen_swing_plan vs quintic_swing, zw_gen_case1_xu vs
    case1_functions and finite differences, on seeded random inputs (casadi.external)."""
    rng = np.random.default_rng(41)
    coeffs = external(c_dir, "zw_gen_case2_coeffs")
    for _ in range(30):
        period, ratio, omega = rng.uniform(0.4, 2.0), rng.uniform(0.05, 0.6), rng.uniform(2.5, 6.0)
        cx, cy = (np.array(o).reshape(-1) for o in coeffs(period, ratio, omega))
        model = case2_model(3, period, ratio, omega)
        np.testing.assert_allclose(cx, model.reductions["uniform"].xu_coeffs, rtol=TOL, atol=TOL)
        np.testing.assert_allclose(cy, model.reductions["alternating"].xu_coeffs, rtol=TOL, atol=TOL)

    swing_plan = external(c_dir, "zw_gen_swing_plan")
    swing_at = external(c_dir, "zw_gen_swing_at")
    for _ in range(20):
        t0, dur = rng.uniform(0, 5), rng.uniform(0.3, 1.5)
        start, v0, a0 = rng.uniform(-0.3, 0.3, 3), rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3)
        land, z1, h = rng.uniform(-0.3, 0.3, 2), rng.uniform(-0.05, 0.05), rng.uniform(0, 0.1)
        yaw0, yaw1 = rng.uniform(-1, 1, 2)
        table = swing_plan(t0, dur, start, v0, a0, land, z1, z1 + h, yaw0, yaw1)
        ref = quintic_swing(start, land, t0, dur, h, start_vel=v0, start_acc=a0, start_yaw=yaw0,
                            landing_yaw=yaw1, landing_height=z1)  # fmt: skip
        for t in t0 + np.concatenate([[0.0, 0.5 * dur, dur], rng.uniform(0, 1.2 * dur, 6)]):
            pos, vel, acc, yaw = (np.array(o).reshape(-1) for o in swing_at(table, t))
            r_pos, r_vel, r_acc = (a[0] for a in ref(float(t)))
            assert_scaled(pos, r_pos, 1.0, "swing")
            assert_scaled(vel, r_vel, 1.0 / dur, "swing velocity")
            assert_scaled(acc, r_acc, 1.0 / dur**2, "swing acceleration")
        # boundary conditions of tables 4.3, 4.4, independent of the Python swing
        pos, vel, acc, yaw = (np.array(o).reshape(-1) for o in swing_at(table, t0))
        np.testing.assert_allclose(np.concatenate([pos, vel, acc]), np.concatenate([start, v0, a0]),
                                   atol=1e-12)  # fmt: skip
        pos, vel, acc, yaw = (np.array(o).reshape(-1) for o in swing_at(table, t0 + dur))
        np.testing.assert_allclose(pos, [*land, z1], atol=1e-12)
        np.testing.assert_allclose(np.concatenate([vel, acc]), 0.0, atol=1e-9)
        assert yaw[0] == pytest.approx(yaw1, abs=1e-12)
        apex = np.array(swing_at(table, t0 + 0.5 * dur)[0]).reshape(-1)[2]
        assert apex == pytest.approx(z1 + h, abs=1e-12)

    xu = external(c_dir, "zw_gen_case1_xu")
    py = case1_functions(4).xu
    for _ in range(30):
        p = [rng.uniform(0.2, 1.0), rng.uniform(0.1, 0.5), rng.uniform(0, 0.15), rng.uniform(2.5, 5.5),
             rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)]  # fmt: skip
        period = rng.uniform(0.1, 10.0)
        c_out = np.array([float(o) for o in xu(period, p)])
        p_out = np.array([float(o) for o in py(period, p)])
        np.testing.assert_allclose(c_out, p_out, rtol=TOL, atol=TOL)
        h = 1e-5 * period
        fd = (float(xu(period + h, p)[0]) - float(xu(period - h, p)[0])) / (2 * h)
        assert c_out[1] == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_c_root_finder_finds_the_roots_of_solve_period(planner):
    lip = Lipm(0.59)
    status, sol = planner.solve_period(lip, **FIG28, com_pos=0.0, com_vel=1.0, zmp0=0.0)
    ref = solve_period(lip, **FIG28, n_steps=4, com_pos=0.0, com_vel=1.0, zmp0=0.0)
    roots = planner.array(sol.roots)[: sol.n_roots]
    assert status == 0 and sol.n_roots == 2
    np.testing.assert_allclose(roots, ref.roots, rtol=0, atol=TOL)
    assert roots[0] == pytest.approx(0.9056, abs=5e-5) and roots[1] == pytest.approx(8.975, abs=5e-4)
    assert sol.period == pytest.approx(ref.period, abs=TOL)
    assert sol.step_length == pytest.approx(0.5 * sol.period, rel=1e-15)
    rng = np.random.default_rng(8)
    for _ in range(25):
        kw = {
            "v": rng.uniform(0.2, 0.8),
            "double_support_ratio": rng.uniform(0.1, 0.4),
            "single_support_length": rng.uniform(0.0, 0.15),
            "com_pos": rng.uniform(-0.05, 0.05),
            "com_vel": rng.uniform(0.3, 1.2),
            "zmp0": rng.uniform(-0.05, 0.05),
            "zmp_vel0": rng.uniform(-0.1, 0.1),
        }
        lip = Lipm(rng.uniform(0.4, 1.0))
        status, sol = planner.solve_period(lip, **kw, period_max=25.0)
        try:
            ref = solve_period(lip, n_steps=4, **kw, period_max=25.0)
        except NoRootError as exc:
            assert status == 1
            assert sol.xu_max == pytest.approx(exc.max_value, abs=1e-12)
            assert sol.period_at_xu_max == pytest.approx(exc.period_at_max, abs=1e-9)
            continue
        assert status == 0
        np.testing.assert_allclose(planner.array(sol.roots)[: sol.n_roots], ref.roots, atol=TOL)
        # each root is a root: x_u*(0, T) = x_c(0) + ẋ_c(0)/ω (2.31), evaluated by Python
        for r in ref.roots:
            assert float(ref.xu_star_curve(np.array([r]))[0]) == pytest.approx(sol.target, abs=1e-11)
    # no root (figure 2.8 with a 5 m/s push), and roots outside the feasible window
    status, sol = planner.solve_period(Lipm(0.59), **FIG28, com_pos=0.0, com_vel=5.0, zmp0=0.0)
    with pytest.raises(NoRootError) as exc:
        solve_period(Lipm(0.59), **FIG28, n_steps=4, com_pos=0.0, com_vel=5.0, zmp0=0.0)
    assert status == 1 and sol.n_roots == 0
    assert sol.xu_max == pytest.approx(exc.value.max_value, abs=1e-12)
    status, sol = planner.solve_period(
        Lipm(0.59), **FIG28, com_pos=0.0, com_vel=1.0, zmp0=0.0, period_min=1.0, period_max=2.0
    )
    assert status == 2 and sol.n_roots == 2


def test_c_bad_input_is_a_typed_status_naming_the_parameter(planner):
    gait = GaitParameters()
    args = ((0.0, 0.0), (0.1, 0.3), (0.0, 0.1), "left", (0.0, -0.1, 0.0), 0.0)
    out = planner.plan_step(gait, *args)
    for t, ok in ((0.0, True), (-1e-10, True), (-1e-6, False), (math.nan, False), (math.inf, False)):
        if ok:
            planner.com_at(out, t)
        else:
            with pytest.raises(codegen.CodegenError, match="t must be a finite time >= the plan start"):
                planner.com_at(out, t)
    with pytest.raises(codegen.CodegenError, match="stance_side must be"):
        planner.plan_step(gait, *args[:3], "middle", *args[4:])
    with pytest.raises(codegen.CodegenError, match=r"com_pos must be 2 finite numbers \[m\]"):
        planner.plan_step(gait, (math.nan, 0.0), *args[1:])
    with pytest.raises(codegen.CodegenError, match=r"t0 must be a finite number \[s\]"):
        planner.plan_step(gait, *args[:5], math.inf)
    bad = GaitParameters()
    object.__setattr__(bad, "double_support_ratio", 1.0)  # bypass the Python check
    with pytest.raises(
        codegen.CodegenError, match=r"double_support_ratio must be a finite number in \(0, 1\)"
    ):
        planner.plan_step(bad, *args)
    with pytest.raises(
        codegen.CodegenError, match=r"period_max must be a finite number in \(period_min"
    ):
        planner.solve_period(Lipm(0.59), **FIG28, com_pos=0, com_vel=1, zmp0=0, period_max=0.01)
    with pytest.raises(codegen.CodegenError, match="search_lo, search_hi"):
        planner.solve_period(Lipm(0.59), **FIG28, com_pos=0, com_vel=1, zmp0=0, search_range=(2, 1))


def _parse_example(text):
    values = {}
    for line in text.splitlines():
        name, *nums = line.split()
        values.setdefault(name, []).append([float(v) for v in nums])
    return values


def test_example_program_builds_and_prints_the_python_plan(c_dir):
    make = shutil.which("make")
    if make:
        subprocess.run([make, "-s", "zw_example"], cwd=c_dir, check=True, capture_output=True)
        exe = c_dir / "zw_example"
    else:
        exe = codegen.build_example(c_dir)
    proc = subprocess.run([str(exe)], capture_output=True, text=True, check=True)
    got = _parse_example(proc.stdout)
    # the inputs written in main.c
    ref = plan_step(
        GaitParameters(), (0.0, 0.0), (0.07, 0.39), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 1.0
    )
    assert got["n_steps"] == [[3.0]]
    np.testing.assert_allclose(got["step_length"][0], ref.step_length, atol=TOL)
    np.testing.assert_allclose(got["footholds"][0], ref.footholds.reshape(-1), atol=TOL)
    for t, *pos in got["com"]:
        np.testing.assert_allclose(pos, ref.com(t)[0][0], atol=TOL)
    for t, *vel in got["com_vel"]:
        np.testing.assert_allclose(vel, ref.com(t)[1][0], atol=TOL * GaitParameters().omega)
    for t, *zmp in got["zmp"]:
        np.testing.assert_allclose(zmp, ref.zmp(t)[0], atol=TOL)
    for t, *pos in got["swing"]:
        np.testing.assert_allclose(pos, ref.swing(t)[0][0], atol=TOL)
    fig = solve_period(Lipm(0.59), **FIG28, n_steps=4, com_pos=0.0, com_vel=1.0, zmp0=0.0)
    np.testing.assert_allclose(got["roots"][0], fig.roots, atol=TOL)
    assert got["period"][0][0] == pytest.approx(fig.period, abs=TOL)


def test_cli_codegen_validates_flags_and_writes_a_working_planner(tmp_path, capsys):
    for flags, text in (
        (["--n-steps", "0"], "--n-steps must be an integer in [1, 20]"),
        (["--n-steps", "three"], "--n-steps must be an integer in [1, 20]"),
        (["--case1-steps", "21"], "--case1-steps must be an integer in [1, 20]"),
        (["--case1-grid", "2"], "--case1-grid must be an integer in [3, 4000]"),
    ):
        assert main(["codegen", "--out", str(tmp_path / "x"), *flags]) == 2
        err = capsys.readouterr().err
        assert text in err and err.count("\n") == 1
    blocker = tmp_path / "file"
    blocker.write_text("")
    for out in (blocker, tmp_path / "missing" / "deeper"):
        assert main(["codegen", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "--out must be a writable directory" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists() and blocker.read_text() == ""

    out = tmp_path / "gen5"
    assert main(["codegen", "--out", str(out), "--n-steps", "5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_steps"] == 5 and "Makefile" in summary["files"]
    for name in ("zw_generated.c", "zw_generated.h", "zw_planner.h", "main.c", "CMakeLists.txt"):
        assert (out / name).stat().st_size > 0
    assert "#define ZW_N_STEPS 5" in (out / "zw_config.h").read_text()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH: the 5-step build is not checked")
    codegen.build_shared(out)
    c5 = codegen.load(out)
    # The C planner has no reach rule (lipm_opt.replan): a state the Python plan does not clip
    # (the thesis policy plans the desired step), so both solve the same boundedness condition.
    gait = GaitParameters(n_preview=5, velocity_policy="thesis")
    args = ((0.0, 0.01), (0.2, 0.3), (0.0, 0.1), "right", (0.0, -0.1, 0.0), 2.0)
    ref, got = plan_step(gait, *args), c5.plan_step(gait, *args)
    np.testing.assert_allclose(c5.array(got.footholds).reshape(-1, 2), ref.footholds, atol=TOL)
    for t in (2.0, 3.3, 5.9, 9.0):
        np.testing.assert_allclose(c5.com_at(got, t)[0], ref.com(t)[0][0], atol=TOL)


@needs_cc
def test_c_bench_rows_report_per_call_times():
    rows = codegen.c_bench_rows(calls=10)
    replan = rows["C: case II 2D replan, zw_plan_step, n=3"]
    assert replan["target_us"] == 2 and replan["calls"] == 10 * replan["batch"]
    assert rows["C: case I all roots, zw_solve_period, n=4"]["target_us"] == 50
    assert rows["C: CoM (pos, vel, acc) at 1 instant, zw_com_at, n=3"]["target_us"] == 0.5
    for row in rows.values():
        assert 0 < row["min_us"] <= row["median_us"] <= row["p90_us"]
