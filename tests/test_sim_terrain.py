"""Terrain (sim.terrain): the geoms' poses by MuJoCo ray casts and box corners, and a foot resting
on a plate measuring the plate's height through MuJoCo contact."""

import math

import mujoco
import numpy as np
import pytest

from sim.terrain import Terrain, TerrainError, parse_terrain, terrain_model

TEXT = "plate:0.02@1.0,step:0.02@2.0,step:-0.02@3.0,ramp:3deg@4.0+1.0,ramp:-3deg@6.0+1.0"
RISE = math.tan(math.radians(3.0))  # 0.0524 m over the 1 m ramp


def heights_by_hand(x):
    if 1.0 <= x <= 1.5 or 2.0 <= x <= 3.0:
        return 0.02
    if 4.0 <= x <= 5.0:
        return (x - 4.0) * RISE
    if 5.0 <= x <= 6.0:
        return RISE
    if 6.0 <= x <= 7.0:
        return RISE - (x - 6.0) * RISE
    return 0.0


@pytest.fixture(scope="module")
def legs_terrain():
    terrain = parse_terrain(TEXT)
    model = terrain_model(terrain)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return terrain, model, data


def test_profile_matches_the_text():
    terrain = parse_terrain(TEXT)
    for x in np.linspace(0.013, 7.993, 161):  # off the edges (discontinuous there)
        assert terrain.height(float(x)) == pytest.approx(heights_by_hand(float(x)), abs=1e-12)
    assert Terrain([]).height(3.0) == 0.0


def test_geoms_are_world_boxes_at_the_profile(legs_terrain):
    _, m, d = legs_terrain
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)]
    ids = [i for i, n in enumerate(names) if n and n.startswith("terrain_")]
    assert len(ids) == 5  # plate, raised level, ramp up, plateau, ramp down
    floor = names.index("floor")
    for g in ids:
        assert m.geom_bodyid[g] == 0 and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        assert (m.geom_contype[g], m.geom_conaffinity[g]) == (
            m.geom_contype[floor],
            m.geom_conaffinity[floor],
        )
        np.testing.assert_allclose(m.geom_friction[g], m.geom_friction[floor])
    # The plate: a box from the floor to 0.02 m over x in [1.0, 1.5].
    plate = names.index("terrain_0")
    np.testing.assert_allclose(m.geom_pos[plate], (1.25, 0.0, 0.01), atol=1e-12)
    np.testing.assert_allclose(m.geom_size[plate], (0.25, 1.0, 0.01), atol=1e-12)
    # The up-ramp's top face corners are the slope's ends (box frame from MuJoCo's kinematics).
    ramp = names.index("terrain_2")
    c, r, s = d.geom_xpos[ramp], d.geom_xmat[ramp].reshape(3, 3), m.geom_size[ramp]
    ends = [c + r @ np.array([sx * s[0], 0.0, s[2]]) for sx in (-1.0, 1.0)]
    np.testing.assert_allclose(ends[0], (4.0, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(ends[1], (5.0, 0.0, RISE), atol=1e-12)
    # Rays cast straight down by MuJoCo hit the profile's height everywhere.
    gid = np.zeros(1, dtype=np.int32)
    for x in np.linspace(0.53, 7.93, 75):
        for y in (-0.9, 0.0, 0.9):
            dist = mujoco.mj_ray(
                m, d, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid
            )
            assert 1.0 - dist == pytest.approx(heights_by_hand(float(x)), abs=1e-9), (x, y)


def stand(model, dx, dz, seconds=0.5):
    """The robot at home moved by (dx, 0, dz), standing on its servos; (sole positions, contacts)."""
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home"))
    d.qpos[0] += dx
    d.qpos[2] += dz
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, d)
    sites = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site") for s in ("left", "right")
    ]
    pairs = {tuple(sorted((int(c.geom[0]), int(c.geom[1])))) for c in d.contact[: d.ncon]}
    return d.site_xpos[sites].copy(), pairs


def test_a_foot_resting_on_a_plate_measures_its_height():
    flat = terrain_model(parse_terrain("plate:0.03@5+1"))
    plate = terrain_model(parse_terrain("plate:0.03@0.6+1.2"))
    soles_flat, pairs_flat = stand(flat, 0.0, 0.0)
    soles_plate, pairs_plate = stand(plate, 1.2, 0.03)
    # Same contact penetration on the plate as on the floor: the sole is 0.03 m higher.
    np.testing.assert_allclose(soles_plate[:, 2] - soles_flat[:, 2], 0.03, atol=1e-6)
    np.testing.assert_allclose(soles_plate[:, 0] - soles_flat[:, 0], 1.2, atol=1e-6)
    geom = {
        n: mujoco.mj_name2id(plate, mujoco.mjtObj.mjOBJ_GEOM, n)
        for n in ("terrain_0", "left_foot", "right_foot")
    }
    feet_on_plate = {tuple(sorted((geom["terrain_0"], geom[f]))) for f in ("left_foot", "right_foot")}
    assert pairs_plate == feet_on_plate
    assert all(mujoco.mj_name2id(flat, mujoco.mjtObj.mjOBJ_GEOM, "floor") in p for p in pairs_flat)


def test_terrain_on_a_described_robot_keeps_its_home():
    model = terrain_model(parse_terrain("ramp:3deg@0.5+1.0"), "talos")
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain_0")
    assert g >= 0 and model.geom_bodyid[g] == 0
    assert model.nkey == 1 and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") == 0


@pytest.mark.parametrize(
    "text",
    ["", "plate", "plate:0.02", "plate:0.3@1.0", "ramp:20deg@1.0", "step:0.02@1.0+0.5", "plate:1deg@1",
     "plate:0.02@0.0", "plate:0.02@1.0+0.0", "step:-0.02@1.0", "plate:0.02@2.0,plate:0.02@1.0",
     "ramp:-3deg@1.0", "hill:0.1@1.0"],
)  # fmt: skip
def test_bad_terrain_names_the_flag(text):
    with pytest.raises(TerrainError, match="--terrain"):
        parse_terrain(text)


def test_ground_adaptation_walks_onto_and_off_an_unknown_plate() -> None:
    """A 2 cm plate the planner does not know (issue 11): without ground adaptation the walk
    falls; with it the landed feet hold their measured height, the plate's height by the terrain
    profile, and the CoM height reference follows the stance foot up and down again."""
    from sim.walk import WalkParameters, WalkSimulation

    text = "plate:0.02@1.15+1.0"  # the plate's edges lie between the footprints
    profile = parse_terrain(text)
    sim = WalkSimulation(WalkParameters(steps=8, terrain=text, ground_adaptation=True))
    c = sim.controller
    holds: list[tuple[float, float, float]] = []  # (x, hold z, measured sole z) at each landing
    zrefs: list[tuple[float, float]] = []  # (stance sole z, z_ref) at the end of each single support
    settled: list[tuple[float, ...]] = []  # (x, z) of the landed sole at the end of its DS
    last = c.phase
    while sim.step():
        if c.phase != last and c.phase.double_support_of_step:
            landed = "right" if c.stance == "left" else "left"
            i = 0 if landed == "left" else 1
            mj = sim.plant.sole_positions()[i]
            holds.append((float(mj[0]), float(c._feet_hold[landed][2]), float(mj[2])))
        if last.single_support and c.phase != last:
            i = 0 if c.stance == "left" else 1
            zrefs.append((float(sim.plant.sole_positions()[i][2]), c.z_ref))
        if last.double_support_of_step and c.phase != last:  # settled: the end of the DS
            i = 0 if c.stance == "left" else 1  # the foot landed last is the new stance
            settled.append(tuple(float(v) for v in sim.plant.sole_positions()[i][[0, 2]]))
        last = c.phase
    report = sim.report()
    assert not report.fell and report.steps_completed == 8 and report.stopped
    on_plate = [h for h in holds if 1.15 + 0.08 < h[0] < 2.15 - 0.13]
    assert len(on_plate) >= 3
    for _, hold, measured in holds:
        assert hold == pytest.approx(measured, abs=1e-3)  # the measured pose is the hold
    for x, z in settled:  # MuJoCo's settled sole against the terrain profile
        assert z == pytest.approx(profile.height(x), abs=1.5e-3)
    z_walk = c.z_walk
    for stance_z, z_ref in zrefs:  # the CoM height follows the support
        assert z_ref - z_walk == pytest.approx(stance_z - c.sole_z_home, abs=2.5e-3)
    assert max(z for _, z in zrefs) > 0.015
    blind = WalkSimulation(WalkParameters(steps=8, terrain=text)).run()
    assert blind.fell  # the level-ground walk (the thesis') does not cross it


def test_ground_adaptation_parameters_are_checked() -> None:
    from wbc_qp.walking import WalkingParameterError, WalkingParameters

    with pytest.raises(WalkingParameterError, match="ground_adaptation must be True or False"):
        WalkingParameters(ground_adaptation=1)  # type: ignore[arg-type]
    with pytest.raises(WalkingParameterError, match=r"touchdown_descent_speed .*\(0, 1\] m/s"):
        WalkingParameters(touchdown_descent_speed=0.0)
    with pytest.raises(WalkingParameterError, match=r"touchdown_max_descent .*\[0, 0.2\] m"):
        WalkingParameters(touchdown_max_descent=0.5)
    with pytest.raises(WalkingParameterError, match=r"landing_xy_fraction .*\[0.5, 1\]"):
        WalkingParameters(landing_xy_fraction=0.2)
    for bad in (0.0, 1.5, "0.4"):
        with pytest.raises(WalkingParameterError, match=r"landing_cop_band .*\(0, 1\]"):
            WalkingParameters(landing_cop_band=bad)  # type: ignore[arg-type]
    for bad in (0.0, 0.6, "0.1"):
        with pytest.raises(WalkingParameterError, match=r"ground_slope_limit .*\(0, 0.5\] rad"):
            WalkingParameters(ground_slope_limit=bad)  # type: ignore[arg-type]
    for bad in (-0.01, 0.6, math.nan, True, "0.035"):
        with pytest.raises(WalkingParameterError, match=r"edge_release_tilt .*\[0, 0.5\] rad"):
            WalkingParameters(edge_release_tilt=bad)  # type: ignore[arg-type]
    assert WalkingParameters(edge_release_tilt=0.0).edge_release_tilt == 0.0  # 0: off


def test_ground_adaptation_settles_the_feet_onto_an_unknown_ramp() -> None:
    """A 3° ramp the planner does not know: each landed foot settles onto it (its CoP admittance
    tilts the held rotation), so at the end of every double support the sole's pitch in MuJoCo
    is the slope of the terrain profile under it, and the walk does not fall."""
    import math

    from sim.walk import WalkParameters, WalkSimulation

    text = "ramp:3deg@1.15+1.0"
    profile = parse_terrain(text)
    sim = WalkSimulation(WalkParameters(steps=10, terrain=text, ground_adaptation=True))
    c = sim.controller
    pitches = []  # (measured sole pitch, ground pitch) [deg]
    last = c.phase
    while sim.step():
        if last.double_support_of_step and c.phase != last:
            i = 0 if c.stance == "left" else 1  # the foot that landed last, now the stance
            x = float(sim.plant.sole_positions()[i][0])
            rot = sim.data.site_xmat[sim.plant.sole_site[i]].reshape(3, 3)
            slope = (profile.height(x + 0.01) - profile.height(x - 0.01)) / 0.02
            pitches.append(
                (math.degrees(math.atan2(-rot[2, 0], rot[2, 2])), -math.degrees(math.atan(slope)))
            )
        last = c.phase
    report = sim.report()
    assert not report.fell and report.steps_completed == 10
    on_ramp = [p for p in pitches if abs(p[1]) > 2.9]
    assert len(on_ramp) >= 3
    for measured, ground in pitches:
        assert measured == pytest.approx(ground, abs=0.5)


@pytest.mark.parametrize("feedback_rate, steps", [(0.0, 6), (50.0, 20)])
def test_talos_crosses_an_unknown_step_up(feedback_rate: float, steps: int) -> None:
    """Talos (the second robot) over an unknown 2 cm step-up at the foot advance of 0.3 m
    (Δx 0.25 m), whose footprints leave gaps at x = 0.3 k + 0.145 m where the edge lies: MuJoCo's
    soles end on the raised level (the terrain profile's height), and at the end of every double
    support the new stance sole rests flat (its MuJoCo normal vertical, as the ground's) with the
    normal the controller holds for it (its compensator's aim) within 0.75° of MuJoCo's (the normal
    measured at the touchdown, held before, was 1-2.6° off on flat ground and Talos fell). With
    feedback stepping, 20 steps (its touchdown replans from the measured CoM position fell in
    step 14). With the default ``landing_cop_band`` 0.7: Talos' own 0.4, tuned at its default 0.2 m
    advance, lets the CoP admittance tilt the held normal up to 1.1° off MuJoCo's here."""
    from sim.walk import WalkSimulation, walk_parameters

    text = "step:0.02@1.045"
    profile = parse_terrain(text)
    kw = {"steps": steps, "step_length": 0.25, "terrain": text, "feedback_rate": feedback_rate}
    kw["landing_cop_band"] = 0.7
    sim = WalkSimulation(walk_parameters("talos", ground_adaptation=True, **kw))
    c = sim.controller
    settled = []  # (x, z, angle of the MuJoCo sole normal from the vertical, from the held one)
    last = c.phase
    while sim.step():
        if last.double_support_of_step and c.phase != last:  # the end of a double support
            i = 0 if c.stance == "left" else 1  # the foot landed last, now the stance
            x, _, z = sim.plant.sole_positions()[i].tolist()
            n = sim.data.site_xmat[sim.plant.sole_site[i]].reshape(3, 3)[:, 2]
            held = np.array(c._ground_normal[c.stance])
            settled.append(
                (
                    x,
                    z,
                    math.degrees(math.acos(min(n[2], 1.0))),
                    math.degrees(math.acos(min(n @ held, 1.0))),
                )
            )
        last = c.phase
    report = sim.report()
    assert not report.fell and report.stopped and report.steps_completed == steps
    raised = [s for s in settled if s[0] > 1.045 + 0.11]
    assert len(raised) >= 3
    for x, z, tilt, aim in settled:
        assert z == pytest.approx(profile.height(x), abs=1.5e-3)
        assert tilt < 0.5 and aim < 0.75  # deg (measured: at most 0.37 and 0.53)
    soles = sim.plant.sole_positions()
    assert (soles[:, 0] > 1.045 + 0.11).all()
    assert soles[:, 2] == pytest.approx([0.02, 0.02], abs=1.5e-3)


@pytest.mark.parametrize("robot", ["legs", "talos"])
def test_feedback_stepping_swings_clear_an_unknown_ramp(robot: str) -> None:
    """Feedback stepping with ground adaptation over an unknown 3° ramp up: each step's swing
    plans to land at the stance sole's height with its apex ``swing_height`` above it (the steps
    planned for feedback stepping started from a gait landing at z = 0 with the apex 5 cm above
    z = 0, so the clearance shrank as the ramp rose; Talos' swings scuffed the ramp, touched down
    ever earlier and stalled at its top). Against the terrain profile: in every swing on the ramp
    MuJoCo's swing sole rises at least 0.8 ``swing_height`` above the ground under it."""
    from sim.walk import WalkSimulation, walk_parameters

    text = "ramp:3deg@1.15+1.0"
    profile = parse_terrain(text)
    params = walk_parameters(robot, steps=9, terrain=text, ground_adaptation=True, feedback_rate=50.0)
    sim = WalkSimulation(params)
    c = sim.controller
    clearance: dict[int, tuple[float, float]] = {}  # step: (start x, largest sole height above ground)
    while sim.step():
        if not c.phase.single_support:
            continue
        i = 1 if c.stance == "left" else 0  # the swing foot
        x, _, z = sim.plant.sole_positions()[i].tolist()
        x0, best = clearance.get(c.step_index, (x, -1.0))
        clearance[c.step_index] = (x0, max(best, z - profile.height(x)))
    report = sim.report()
    assert not report.fell and report.steps_completed == 9
    on_ramp = [h for x0, h in clearance.values() if 1.15 < x0 < 2.15]
    assert len(on_ramp) >= 3
    assert min(on_ramp) >= 0.8 * params.swing_height


def test_talos_walks_unknown_ramps_up_and_down_without_feedback() -> None:
    """Talos (QP, no feedback stepping) at its default 0.2 m foot advance, 20 steps over an
    unknown 3° ramp up, 0.5 m level, and 3° down (issue 11's ramps). Planned at the stance
    height, its swings fell in step 15 on the way down; planned low (the swing lands on the lower
    of the start level and the stance height, its apex above the higher), it walks. Against the
    terrain profile: at the end of every double support the new stance sole's MuJoCo height and
    pitch are the ground's under it (1.5 mm, 0.75°) wherever its footprint lies on one plane."""
    from sim.walk import WalkSimulation, walk_parameters

    text, kinks = "ramp:3deg@1.15+1.0,ramp:-3deg@2.65+1.0", (1.15, 2.15, 2.65, 3.65)
    profile = parse_terrain(text)
    sim = WalkSimulation(walk_parameters("talos", steps=20, terrain=text, ground_adaptation=True))
    c = sim.controller
    half = 0.5 * (c.robot.feet["left"].x_max - c.robot.feet["left"].x_min)
    settled = []  # (x, z, pitch [deg], ground pitch [deg]) of the new stance sole at each DS end
    last = c.phase
    while sim.step():
        if last.double_support_of_step and c.phase != last:
            i = 0 if c.stance == "left" else 1
            x, _, z = sim.plant.sole_positions()[i].tolist()
            rot = sim.data.site_xmat[sim.plant.sole_site[i]].reshape(3, 3)
            slope = (profile.height(x + 0.01) - profile.height(x - 0.01)) / 0.02
            pitch = math.degrees(math.atan2(-rot[2, 0], rot[2, 2]))
            settled.append((x, z, pitch, -math.degrees(math.atan(slope))))
        last = c.phase
    report = sim.report()
    assert not report.fell and report.stopped and report.steps_completed == 20
    plane = [s for s in settled if all(abs(s[0] - k) > half + 0.01 for k in kinks)]
    assert sum(abs(s[3]) > 2.9 for s in plane) >= 4  # soles on both ramps
    for x, z, pitch, ground in plane:
        assert z == pytest.approx(profile.height(x), abs=1.5e-3)
        assert pitch == pytest.approx(ground, abs=0.75)


def test_a_foot_settled_across_an_edge_is_not_taken_for_a_slope() -> None:
    """The legs over an unknown 2 cm plate whose far edge a footprint lands across: that foot
    settles bridging the edge and the floor, tilted beyond ``ground_slope_limit``, and the next
    swing keeps its own tilt instead of taking that one as the ground ahead (it did, landed 6°
    toe-down on the floor, and the walk fell in step 8). 20 steps; against the terrain profile,
    every sole settled with its whole footprint on one level rests flat at that level's height
    (MuJoCo: 1.5 mm, 0.75°), and some settled foot was tilted beyond the limit."""
    from sim.walk import WalkSimulation, walk_parameters

    text, edges = "plate:0.02@1.0", (1.0, 1.5)
    profile = parse_terrain(text)
    sim = WalkSimulation(walk_parameters("legs", steps=20, terrain=text, ground_adaptation=True))
    c = sim.controller
    feet = c.robot.feet["left"]
    settled = []  # (x, z, tilt [deg]) of the new stance sole at the end of each double support
    last = c.phase
    while sim.step():
        if last.double_support_of_step and c.phase != last:
            i = 0 if c.stance == "left" else 1
            x, _, z = sim.plant.sole_positions()[i].tolist()
            n = sim.data.site_xmat[sim.plant.sole_site[i]].reshape(3, 3)[2, 2]
            settled.append((x, z, math.degrees(math.acos(min(float(n), 1.0)))))
        last = c.phase
    report = sim.report()
    assert not report.fell and report.stopped and report.steps_completed == 20
    limit = math.degrees(c.params.ground_slope_limit)
    assert any(tilt > limit for _, _, tilt in settled)  # a foot bridged an edge
    whole = [
        s for s in settled if all(s[0] + feet.x_min > e + 0.01 or s[0] + feet.x_max < e - 0.01
                                  for e in edges)
    ]  # fmt: skip
    assert len(whole) >= 15
    for x, z, tilt in whole:
        assert z == pytest.approx(profile.height(x), abs=1.5e-3)
        assert tilt < 0.75


def test_a_stance_foot_pivoting_on_an_edge_under_its_sole_is_released_onto_the_floor() -> None:
    """The legs' left foot lands in step 3 with its toe on an unknown 2 cm step-up (the edge at
    x = 1.04 m lies under its sole, 4.7 cm ahead of the ankle): in step 4 it bears the robot on
    that edge. Held flat by the stance-ankle compensator, the robot turned back about the edge
    (MuJoCo base pitch 24°), its CoM stalled, and it fell 0.16 s into step 5. Released
    (``edge_release_tilt``), the foot turns heel down: from MuJoCo's contact list it rests on
    both the floor and the step within 0.15 s of the single support's start, the base stays
    within 8° of upright, and the walk stops standing."""
    from sim.walk import WalkSimulation, walk_parameters

    outcomes = {}
    for tilt in (0.035, 0.0):
        sim = WalkSimulation(
            walk_parameters("legs", steps=7, terrain="step:0.02@1.04", ground_adaptation=True,
                            edge_release_tilt=tilt)
        )  # fmt: skip
        m, d, c = sim.model, sim.data, sim.controller
        gid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in
               ("floor", "terrain_0", "left_foot")}  # fmt: skip
        bridged, pitch, t4 = [], 0.0, None
        while sim.step():
            if c.phase.single_support and c.step_index == 4:
                t4 = c.step_t0 if t4 is None else t4
                touching = set()
                for con in d.contact[: d.ncon]:
                    pair = {int(con.geom1), int(con.geom2)}
                    if gid["left_foot"] in pair:
                        touching |= pair
                if {gid["floor"], gid["terrain_0"]} <= touching:
                    bridged.append(float(d.time))
                rot = d.xmat[sim.plant.base_id].reshape(3, 3)
                pitch = max(pitch, abs(math.degrees(math.asin(float(rot[2, 0])))))
        outcomes[tilt] = (sim.report(), bridged, pitch, t4)
    report, bridged, pitch, t4 = outcomes[0.035]
    assert not report.fell and report.stopped and report.steps_completed == 7
    assert [s.get("edge_release", False) for s in report.steps[:7]] == [False] * 4 + [True] + [False] * 2
    assert report.metrics["edge_releases"] == 1
    assert "edge releases 1 " in report.format()  # counted and printed
    assert bridged and bridged[0] - t4 < 0.15
    assert pitch < 8.0
    held, _, held_pitch, _ = outcomes[0.0]
    assert held.fell and held.steps_completed == 5 and held_pitch > 15.0
    assert held.metrics["edge_releases"] == 0
