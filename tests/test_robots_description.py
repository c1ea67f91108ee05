"""The TOML robot description: a user's file next to a copied model, every bad key named, the
registry (get_robot / list_robots / python -m sim robots) and the missing-package message."""

from __future__ import annotations

import copy
import importlib.metadata
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import sim.robots
from sim.__main__ import main as sim_main
from sim.robots import build_mujoco, get_robot, list_robots
from sim.robots.mujoco_model import simulation_settings
from sim.state import StateMap
from wbc_qp.robot import (
    ModelPackageMissingError,
    RobotDescriptionError,
    description_from_mapping,
    load_description,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

LEGS_TOML = Path(sim.robots.__file__).parent / "legs.toml"
LEGS_XML = Path(sim.robots.__file__).parent.parent / "models" / "legs.xml"


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return repr(v)


def write_toml(path: Path, data: dict[str, Any]) -> Path:
    """A minimal TOML writer (inline tables), enough for descriptions."""
    path.write_text("\n".join(f"{k} = {_toml_value(v)}" for k, v in data.items()) + "\n")
    return path


@pytest.fixture(scope="module")
def legs_data() -> dict[str, Any]:
    data = tomllib.loads(LEGS_TOML.read_text())
    data["model"] = str(LEGS_XML)
    return data


def test_users_file_next_to_a_copied_model_with_offset_soles(tmp_path: Path) -> None:
    """A user's model without sole sites: soles as parent + offset; MuJoCo, Pinocchio and the
    bundled model's own sole sites agree on the sole frames."""
    text = LEGS_XML.read_text()
    text = re.sub(r'\s*<site name="(left|right)_sole_site"[^>]*/>', "", text)
    text = re.sub(r"\s*<sensor>.*?</sensor>", "", text, flags=re.S)
    (tmp_path / "mybot.xml").write_text(text)
    data = tomllib.loads(LEGS_TOML.read_text())
    data["name"] = "mybot"
    data["model"] = "mybot.xml"  # relative to the TOML file
    data["soles"] = {
        side: {"parent": f"{side}_ankle_roll_link", "offset": [0.0, 0.0, -0.117, 0.0, 0.0, 0.0]}
        for side in ("left", "right")
    }
    desc = load_description(write_toml(tmp_path / "mybot.toml", data))
    assert desc.model_file == (tmp_path / "mybot.xml").resolve()
    assert desc.pin_sole_frames == {"left": "left_sole_site", "right": "right_sole_site"}
    pm = desc.build_pinocchio()
    mj = build_mujoco(desc, pm)
    assert mj.body("left_sole_body").mass[0] == 0.0  # the jointless body that carries the F/T site
    reference = get_robot("legs")
    ref_mj = mujoco.MjModel.from_xml_path(str(LEGS_XML))
    smap, ref_map = StateMap(mj, pm), StateMap(ref_mj, reference.build_pinocchio())
    data_mj, data_ref = mujoco.MjData(mj), mujoco.MjData(ref_mj)
    pd = pm.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = pin.randomConfiguration(pm)
        q[:3] = rng.uniform(-1, 1, 3)
        data_mj.qpos[:] = smap.q_to_mujoco(q)
        data_ref.qpos[:] = ref_map.q_to_mujoco(q)  # same joint names, same order
        mujoco.mj_kinematics(mj, data_mj)
        mujoco.mj_kinematics(ref_mj, data_ref)
        pin.framesForwardKinematics(pm, pd, q)
        for side in ("left", "right"):
            frame = pd.oMf[pm.getFrameId(f"{side}_sole_site")]
            for d in (data_mj, data_ref):
                np.testing.assert_allclose(
                    frame.translation, d.site(f"{side}_sole_site").xpos, atol=1e-12
                )
                np.testing.assert_allclose(
                    frame.rotation, d.site(f"{side}_sole_site").xmat.reshape(3, 3), atol=1e-12
                )
    assert desc.com_height == pytest.approx(0.59, abs=1e-9)
    assert np.sum(mj.body_mass) == pytest.approx(pin.computeTotalMass(pm), abs=1e-12)


def test_legs_description_numbers() -> None:
    desc = get_robot("legs")
    assert desc.mass == pytest.approx(
        37.0 + 2 * (1.02901 + 0.69621 + 3.97852 + 2.86055 + 0.68213 + 2.00843 + 0.001)
    )
    assert desc.com_height == pytest.approx(0.59, abs=1e-9)  # thesis h0, sim/model_data.py
    assert desc.sole_spacing == pytest.approx(0.15, abs=1e-12)  # 2 x hip lateral offset 0.075
    assert desc.leg_length == pytest.approx(0.3 + 0.3 + 0.117, abs=1e-12)  # thigh, shank, ankle-sole
    assert desc.base_height == pytest.approx(0.750, abs=1e-5)
    deg = np.pi / 180
    assert desc.hip_yaw_range["left"] == pytest.approx((-45 * deg, 30 * deg))  # appendix, reflect -1
    assert desc.hip_yaw_range["right"] == pytest.approx((-30 * deg, 45 * deg))
    assert desc.servo_kp["left_knee"] == 3000.0 and desc.joint_damping["left_knee"] == 10.0
    assert desc.effort_limits["left_knee"] == 138.3 and desc.velocity_limits["left_knee"] == 3.225
    assert desc.locked == {}


def _mutate(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    out = copy.deepcopy(data)
    *parents, last = path.split(".")
    node = out
    for p in parents:
        node = node.setdefault(p, {})
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return out


_DELETE = object()
_LEFT = [
    "left_hip_yaw",
    "left_hip_roll",
    "left_hip_pitch",
    "left_knee",
    "left_ankle_pitch",
    "left_ankle_roll",
]

BAD = [
    ("colour", "red", "unknown key 'colour'"),
    (
        "legs.left",
        [*_LEFT[:2], "left_hip_pich", *_LEFT[3:]],
        r"legs.left\[2\]: joint 'left_hip_pich' is not a 1-dof joint of legs.xml",
    ),
    ("legs.left", _LEFT[:5], "legs.left: needs 6 joint names"),
    ("legs.left", [_LEFT[1], _LEFT[0], *_LEFT[2:]], r"legs.left\[1\].*kinematic order"),
    ("legs.right", _LEFT, r"legs.right\[0\]: joint 'left_hip_yaw' is listed twice"),
    ("legs.middle", _LEFT, "legs: unknown key 'middle'"),
    ("soles.left.name", "left_toe", "soles.left.name: frame 'left_toe' is not in legs.xml"),
    ("soles.left.name", "left_knee_link", "soles.left.name: .*not with the leg's last joint"),
    ("soles.left.offset", [0.0, 0.0], "soles.left"),
    ("feet.left.x_min", 0.01, r"feet.left: needs x_min < 0 < x_max"),
    ("feet.left.y_max", _DELETE, "feet.left.y_max: is required"),
    ("feet.left.z_max", 0.1, "feet.left: unknown key 'z_max'"),
    ("servo.kp", _DELETE, r"servo.kp: is required"),
    ("servo.kp", -5.0, r"servo.kp.left_hip_yaw: must be finite and > 0 \[N m/rad\]"),
    ("servo.kp", {"left_elbow": 1.0}, "servo.kp.left_elbow: is not a leg joint"),
    ("servo.kp", {"left_knee": 1.0}, r"servo.kp.left_hip_yaw: is missing \[N m/rad\]"),
    ("servo.kd", 1.0, "servo: unknown key 'kd'"),
    ("servo.damping", -1.0, r"servo.damping.left_hip_yaw: must be finite and >= 0"),
    ("home.keyframe", "crouch", "home.keyframe: 'crouch' is not a keyframe of legs.xml"),
    ("home.srdf_state", "half_sitting", "home: give at most one of keyframe and srdf_state"),
    (
        "home.joints",
        {"left_knee": 3.0},
        r"home.left_knee: 3.0 is outside the joint range \[0, 2.61799\] \[rad or m\]",
    ),
    ("home.joints", {"left_elbow": 0.0}, "home.joints.left_elbow: is not a 1-dof joint of legs.xml"),
    ("locked", {"left_knee": 0.3}, "locked.left_knee: is a leg joint"),
    ("limits.velocity", 0.0, r"limits.velocity.left_hip_yaw: must be finite and > 0 \[rad/s\]"),
    ("limits.torque", 1.0, "limits: unknown key 'torque'"),
    ("base_frame", "pelvis", "base_frame: frame 'pelvis' is not in legs.xml"),
    ("base_frame", "left_knee_link", "base_frame: frame 'left_knee_link' is not on the floating base"),
    ("model", "missing.xml", "model = 'missing.xml': no file at"),
    (
        "model",
        "package://zmp_walk_no_such_pkg/robot.urdf",
        "package 'zmp_walk_no_such_pkg' is not installed",
    ),
    ("name", _DELETE, "name: is required"),
]


@pytest.mark.parametrize(
    ("path", "value", "message"), BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)]
)
def test_each_bad_key_raises_a_typed_error_naming_it(
    legs_data: dict[str, Any], path: str, value: Any, message: str
) -> None:
    data = _mutate(legs_data, path, value)
    with pytest.raises(RobotDescriptionError, match=message) as info:
        description_from_mapping(data, LEGS_TOML.parent, LEGS_TOML)
    assert isinstance(info.value, ValueError)
    assert str(info.value).startswith("legs.toml: ")  # the file is named


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("timestep", 0.5, r"simulation.timestep: must be in \(0.0, 0.01\] \[s\], got 0.5"),
        ("integrator", "leapfrog", "simulation.integrator: must be one of"),
        ("friction", [1.0, 0.02], "simulation.friction: must be 3 finite numbers"),
        ("solref", [0.01, 0.0], "simulation.solref: damping ratio must be > 0"),
        ("contact", 1, "simulation.contact: unknown key"),
    ],
)
def test_bad_simulation_settings_are_named(key: str, value: Any, message: str) -> None:
    import dataclasses

    desc = get_robot("legs")
    bad = dataclasses.replace(desc, simulation={**desc.simulation, key: value})
    with pytest.raises(RobotDescriptionError, match=message):
        simulation_settings(bad)


def test_an_edited_model_file_is_read_again_and_each_load_has_its_own_model(
    tmp_path: Path, legs_data: dict[str, Any]
) -> None:
    """The parsed model file is cached by its modification time and size (wbc_qp.robot): a
    description loaded after the file was edited has the edited model, every load gets its own
    copy. Reference: MuJoCo's body masses of each version of the file."""
    xml = tmp_path / "mybot.xml"
    xml.write_text(LEGS_XML.read_text())
    data = copy.deepcopy(legs_data)
    data["model"] = "mybot.xml"
    toml = write_toml(tmp_path / "mybot.toml", data)

    def total_mass(desc: Any) -> float:
        model = desc.build_pinocchio()
        return float(pin.computeTotalMass(model))

    first = load_description(toml)
    mass_0 = float(mujoco.MjModel.from_xml_path(str(xml)).body_mass.sum())
    assert total_mass(first) == pytest.approx(mass_0, abs=1e-9)
    # the base body 37 kg -> 40.25 kg (the file's size changes too)
    xml.write_text(LEGS_XML.read_text().replace('mass="37"', 'mass="40.25"', 1))
    second = load_description(toml)
    mass_1 = float(mujoco.MjModel.from_xml_path(str(xml)).body_mass.sum())
    assert mass_1 == pytest.approx(mass_0 + 3.25, abs=1e-9)
    assert total_mass(second) == pytest.approx(mass_1, abs=1e-9)
    assert total_mass(first) == pytest.approx(mass_0, abs=1e-9)  # the first load kept its model
    # two loads of one version do not share a model: a change to one leaves the other
    third = load_description(toml)
    model_2, model_3 = second._full_model, third._full_model
    assert model_2 is not model_3
    model_2.inertias[1].mass = 1.0
    assert total_mass(third) == pytest.approx(mass_1, abs=1e-9)


def test_bad_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(RobotDescriptionError, match="path: no robot description file"):
        load_description(tmp_path / "nope.toml")
    (tmp_path / "broken.toml").write_text("name = [")
    with pytest.raises(RobotDescriptionError, match=r"broken\.toml: not valid TOML"):
        load_description(tmp_path / "broken.toml")
    with pytest.raises(RobotDescriptionError, match="neither a registered robot"):
        get_robot("asimo")
    data = tomllib.loads(LEGS_TOML.read_text())
    data["model"] = str(LEGS_XML)
    data["srdf"] = str(LEGS_XML)  # a file without that group_state
    data["home"] = {"srdf_state": "half_sitting"}
    with pytest.raises(
        RobotDescriptionError, match=r"home\.srdf_state: 'half_sitting' is not a group_state"
    ):
        description_from_mapping(data, tmp_path, tmp_path / "x.toml")


def test_get_robot_by_path_equals_by_name() -> None:
    by_path = get_robot(str(LEGS_TOML))
    by_name = get_robot("legs")
    assert by_path.home == by_name.home and by_path.joint_names == by_name.joint_names


def test_talos_without_example_robot_data_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.metadata.distribution

    def missing(name: str) -> importlib.metadata.Distribution:
        if name == "example-robot-data":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    with pytest.raises(RobotDescriptionError, match=re.escape('pip install -e ".[robots]"')) as info:
        get_robot("talos")
    assert isinstance(info.value.__cause__, ModelPackageMissingError)
    rows = {r["name"]: r for r in list_robots()}
    assert rows["legs"]["available"] is True
    assert rows["talos"]["available"] is False and ".[robots]" in str(rows["talos"]["reason"])


def test_sim_robots_cli_lists_both(tmp_path: Path) -> None:
    out = tmp_path / "robots.json"
    proc = subprocess.run(
        [sys.executable, "-m", "sim", "robots", "--json", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = {line.split()[0]: line for line in proc.stdout.splitlines()[2:]}
    assert re.search(r"59\.51\s+0\.590\s+0\.150\s+0\.750\s+yes", lines["legs"])
    assert re.search(
        r"example-robot-data: talos_reduced.urdf\s+90\.27\s+0\.877\s+0\.170", lines["talos"]
    )
    rows = json.loads(out.read_text())
    assert [r["name"] for r in rows] == ["legs", "talos"]
    assert rows[1]["mass"] == pytest.approx(90.272192, abs=1e-6)  # the URDF link masses' sum


def test_sim_robots_cli_bad_json_path_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert sim_main(["robots", "--json", "/nonexistent_dir_zmp/x.json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --json")


def test_wbc_qp_robot_imports_neither_mujoco_nor_sim() -> None:
    code = (
        "import sys, wbc_qp.robot as r; r.load_description(sys.argv[1]).build_pinocchio(); "
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'sim')); "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(LEGS_TOML)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
