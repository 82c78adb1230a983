"""Robot profiles: schema, loading errors, and agreement with the MuJoCo / pinocchio models."""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model import (
    FLOOR_GEOM,
    load_mujoco_model,
    load_pinocchio_model,
    mujoco_index,
    robot_license_path,
    robot_xml_path,
)
from gmpctl.core.robot_profile import (
    RobotProfile,
    list_robot_profiles,
    load_robot_profile,
    robots_dir,
)

PROFILES = list_robot_profiles()

G1_ACTIVE = [
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_hip_yaw_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
    "left_ankle_roll_joint",
    "right_hip_pitch_joint",
    "right_hip_roll_joint",
    "right_hip_yaw_joint",
    "right_knee_joint",
    "right_ankle_pitch_joint",
    "right_ankle_roll_joint",
    "waist_yaw_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
]


@cache
def _profile(name: str) -> RobotProfile:
    return load_robot_profile(name)


@cache
def _sim_model(name: str) -> mujoco.MjModel:
    """Simulation model: scene, locked joints welded, one torque motor per active joint."""
    return load_mujoco_model(_profile(name))


@cache
def _full_model(name: str) -> mujoco.MjModel:
    """All joints of the MJCF kept, with the MJCF's own actuators."""
    return load_mujoco_model(_profile(name), lock_joints=False, actuators="model")


def _hinges(model: mujoco.MjModel) -> set[str]:
    return {
        model.joint(j).name
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    }


# ---------------------------------------------------------------- shipped files


def test_shipped_profiles_include_g1_and_h1() -> None:
    assert {"unitree_g1", "unitree_h1"} <= set(PROFILES)


@pytest.mark.parametrize("name", PROFILES)
def test_profile_loads_and_round_trips(name: str) -> None:
    profile = _profile(name)
    assert profile.name == name
    assert profile.source == (robots_dir() / f"{name}.toml").resolve()
    canonical = profile.canonical_dict()
    assert json.loads(json.dumps(canonical)) == canonical
    assert RobotProfile.model_validate(canonical).canonical_dict() == canonical
    assert profile.json_dict()["source"] == str(profile.source)
    assert robot_xml_path(profile).is_file()
    assert robot_license_path(profile).is_file()
    assert load_robot_profile(str(profile.source)).canonical_dict() == canonical


def test_g1_has_the_papers_21_active_joints_in_order() -> None:
    profile = _profile("unitree_g1")
    assert profile.joints.active == G1_ACTIVE
    assert profile.num_active == 21
    assert sorted(profile.joints.locked) == sorted(
        ["waist_roll_joint", "waist_pitch_joint"]
        + [f"{s}_wrist_{a}_joint" for s in ("left", "right") for a in ("roll", "pitch", "yaw")]
    )
    assert all(v == 0.0 for v in profile.joints.locked.values())


def test_h1_has_all_19_joints_active() -> None:
    profile = _profile("unitree_h1")
    assert profile.num_active == 19 and not profile.joints.locked


# ------------------------------------------------------ profile vs MuJoCo model


@pytest.mark.parametrize("name", PROFILES)
def test_joints_cover_the_models_actuated_hinges(name: str) -> None:
    profile, model = _profile(name), _full_model(name)
    hinges = _hinges(model)
    for joint in [*profile.joints.active, *profile.joints.locked]:
        assert joint in hinges, f"{joint} is not a hinge joint of the model"
    actuated = {
        model.joint(model.actuator_trnid[a, 0]).name
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    assert actuated <= hinges
    assert set(profile.joints.active) | set(profile.joints.locked) == actuated


@pytest.mark.parametrize("name", PROFILES)
def test_default_pose_and_locked_values_within_limits(name: str) -> None:
    profile, model = _profile(name), _full_model(name)
    for joint, value in [*profile.default_pose.joints.items(), *profile.joints.locked.items()]:
        jid = model.joint(joint).id
        assert model.jnt_limited[jid]
        lo, hi = model.jnt_range[jid]
        assert lo <= value <= hi, f"{joint}={value} outside [{lo}, {hi}]"


@pytest.mark.parametrize("name", PROFILES)
def test_torque_limits_match_the_model(name: str) -> None:
    profile, model = _profile(name), _full_model(name)
    for joint in profile.joints.active:
        jid = model.joint(joint).id
        limits = []
        if model.jnt_actfrclimited[jid]:
            limits.append(float(model.jnt_actfrcrange[jid, 1]))
        for a in range(model.nu):
            is_motor = model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
            if model.actuator_trnid[a, 0] == jid and is_motor and model.actuator_ctrllimited[a]:
                limits.append(float(model.actuator_ctrlrange[a, 1] * model.actuator_gear[a, 0]))
        assert limits, f"the model states no torque limit for {joint}"
        assert profile.gains(joint).torque_limit == pytest.approx(min(limits)), joint


@pytest.mark.parametrize("name", PROFILES)
def test_compiled_mass_is_plausible(name: str) -> None:
    profile, model = _profile(name), _full_model(name)
    lo, hi = profile.model.mass_range_kg
    assert lo <= float(model.body_subtreemass[0]) <= hi
    # Welding the locked joints must not change the robot.
    assert float(_sim_model(name).body_subtreemass[0]) == pytest.approx(
        float(model.body_subtreemass[0])
    )


@pytest.mark.parametrize("name", PROFILES)
def test_keypoints_and_contact_bodies_resolve(name: str) -> None:
    profile, model = _profile(name), _full_model(name)
    index = mujoco_index(profile, model)
    assert index.keypoint_names == tuple(profile.keypoints)
    assert model.body(index.base_body_id).name == profile.model.base_body
    bodies = [model.body(b).name for b in range(model.nbody)]
    for pattern in profile.contacts.terminate:
        assert any(re.fullmatch(pattern, b) for b in bodies), pattern


@pytest.mark.parametrize("name", PROFILES)
def test_simulation_model_layout(name: str) -> None:
    profile, model = _profile(name), _sim_model(name)
    index = mujoco_index(profile, model)
    assert model.opt.timestep == profile.physics.timestep
    assert model.nq == 7 + profile.num_active
    assert set(_hinges(model)) == set(profile.joints.active)
    assert model.nu == profile.num_active
    assert list(index.actuator_ids) == list(range(profile.num_active))
    for i, joint in enumerate(profile.joints.active):
        assert model.joint(model.actuator_trnid[i, 0]).name == joint
        limit = profile.gains(joint).torque_limit
        assert list(model.actuator_ctrlrange[i]) == [-limit, limit]
    assert np.array_equal(model.key_qpos[0], index.qpos())
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM) >= 0
    assert not any(model.light_castshadow)


@pytest.mark.parametrize("name", PROFILES)
def test_default_pose_stands_on_the_floor(name: str) -> None:
    profile, model = _profile(name), _sim_model(name)
    index = mujoco_index(profile, model)
    data = mujoco.MjData(model)
    data.qpos[:] = index.qpos()
    mujoco.mj_forward(model, data)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    fromto = np.zeros(6)
    foot_gap, lowest = np.inf, np.inf
    for g in range(model.ngeom):
        if g == floor or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        gap = mujoco.mj_geomDistance(model, data, floor, g, 5.0, fromto)
        lowest = min(lowest, gap)
        if model.geom_bodyid[g] in index.foot_body_ids:
            foot_gap = min(foot_gap, gap)
    assert abs(foot_gap) <= 0.01, f"lowest foot geom {foot_gap:+.4f} m from the floor"
    assert lowest >= -0.01, f"penetration {lowest:+.4f} m"
    keypoints = dict(zip(index.keypoint_names, index.keypoints(data), strict=True))
    for foot in (profile.feet.left, profile.feet.right):
        sole = keypoints[foot.keypoint][2] - foot.sole_height
        assert abs(sole) <= 0.01, f"{foot.keypoint} sole at z={sole:+.4f} m"


# ------------------------------------------------------ pinocchio vs MuJoCo


def _random_pose(
    model: mujoco.MjModel, joint_ids: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo, hi = model.jnt_range[joint_ids].T
    quat = rng.normal(size=4)
    return rng.uniform(-1.0, 1.0, size=3), quat / np.linalg.norm(quat), rng.uniform(lo, hi)


@pytest.mark.parametrize("lock", [True, False], ids=["locked", "full"])
@pytest.mark.parametrize("name", PROFILES)
def test_pinocchio_keypoints_match_mujoco(name: str, lock: bool) -> None:
    profile = _profile(name)
    model = _sim_model(name) if lock else _full_model(name)
    index = mujoco_index(profile, model)
    robot = load_pinocchio_model(profile, lock_joints=lock)
    assert robot.model.nq == model.nq and robot.model.nv == model.nv
    assert robot.keypoint_names == index.keypoint_names
    for j, q_i, v_i in zip(profile.joints.active, robot.q_idx, robot.v_idx, strict=True):
        joint = robot.model.joints[robot.model.getJointId(j)]
        assert (joint.idx_q, joint.idx_v) == (q_i, v_i)
    mass = sum(inertia.mass for inertia in robot.model.inertias)
    assert mass == pytest.approx(float(model.body_subtreemass[0]))

    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    poses = [(None, None, None), *(_random_pose(model, index.joint_ids, rng) for _ in range(3))]
    for base_pos, base_quat, joints in poses:
        data.qpos[:] = index.qpos(base_pos, base_quat, joints)
        mujoco.mj_kinematics(model, data)
        expected = index.keypoints(data)
        got = robot.keypoints(robot.q(base_pos, base_quat, joints))
        np.testing.assert_allclose(got, expected, atol=1e-6, rtol=0)


def test_nonzero_locked_angles_are_welded_exactly(tmp_path: Path) -> None:
    """Welding a joint at a nonzero angle == keeping it and holding that angle."""
    text = (
        _g1_text()
        .replace("waist_roll_joint = 0.0", "waist_roll_joint = 0.1", 1)
        .replace("left_wrist_pitch_joint = 0.0", "left_wrist_pitch_joint = 0.3", 1)
    )
    profile = load_robot_profile(str(_write(tmp_path, text)))
    welded = load_mujoco_model(profile, scene=False)
    full = load_mujoco_model(profile, scene=False, lock_joints=False)
    welded_index, full_index = mujoco_index(profile, welded), mujoco_index(profile, full)
    robot = load_pinocchio_model(profile)
    welded_data, full_data = mujoco.MjData(welded), mujoco.MjData(full)
    rng = np.random.default_rng(3)
    for _ in range(2):
        pose = _random_pose(welded, welded_index.joint_ids, rng)
        welded_data.qpos[:] = welded_index.qpos(*pose)
        full_data.qpos[:] = full_index.qpos(*pose)
        mujoco.mj_kinematics(welded, welded_data)
        mujoco.mj_kinematics(full, full_data)
        expected = full_index.keypoints(full_data)
        np.testing.assert_allclose(welded_index.keypoints(welded_data), expected, atol=1e-9)
        np.testing.assert_allclose(robot.keypoints(robot.q(*pose)), expected, atol=1e-6)


# ---------------------------------------------------------------- error paths


def _g1_text() -> str:
    return (robots_dir() / "unitree_g1.toml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "unitree_g1.toml"
    path.write_text(text)
    return path


def test_unknown_name_lists_available_profiles() -> None:
    with pytest.raises(InputError) as err:
        load_robot_profile("no_such_robot")
    message = str(err.value)
    assert "no_such_robot" in message and "\n" not in message
    for name in PROFILES:
        assert name in message


def test_missing_path_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_robot_profile(str(tmp_path / "absent.toml"))


def test_extra_field_is_named(tmp_path: Path) -> None:
    text = _g1_text().replace("[physics]\n", "[physics]\nsubsteps = 3\n", 1)
    with pytest.raises(InputError) as err:
        load_robot_profile(str(_write(tmp_path, text)))
    message = str(err.value)
    assert "physics.substeps" in message and "unitree_g1.toml" in message
    assert "\n" not in message


def test_toml_syntax_error_names_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path, _g1_text().replace("timestep = 0.005", "timestep = = 0.005", 1))
    with pytest.raises(InputError) as err:
        load_robot_profile(str(path))
    assert str(path) in str(err.value) and "TOML" in str(err.value)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            '    "waist_yaw_joint",\n',
            '    "waist_yaw_joint",\n    "waist_yaw_joint",\n',
            "duplicate",
        ),
        ("waist_roll_joint = 0.0\n", "waist_roll_joint = 0.0\nwaist_yaw_joint = 0.0\n", "also"),
        ("waist_yaw_joint = 0.0\nleft_shoulder", "left_shoulder", "default_pose.joints"),
        ('joints = ["waist_yaw_joint"]', 'joints = ["waist_yaw"]', "waist_yaw_joint"),
        ('robot = ["left_knee", "left_ankle"]', 'robot = ["left_knee", "left_heel"]', "left_heel"),
        ('human = ["left_hip", "left_knee"]', 'human = ["left_hip", "left_kne"]', "left_kne"),
        ("lin_vel_y = [-0.3, 0.3]", "lin_vel_y = [0.3, -0.3]", "commands.lin_vel_y"),
        ("decimation = 4", "decimation = 5", "motion_fps"),
        ('name = "unitree_g1"', 'name = "g1"', "file name"),
        ('keypoint = "left_foot"', 'keypoint = "left_heel"', "feet.left.keypoint"),
    ],
    ids=[
        "duplicate-joint",
        "active-and-locked",
        "pose-keys",
        "gains-coverage",
        "segment-keypoint",
        "human-vocabulary",
        "range-order",
        "rates",
        "name-vs-file",
        "foot-keypoint",
    ],
)
def test_validation_errors_are_one_line_input_errors(
    tmp_path: Path, old: str, new: str, expected: str
) -> None:
    text = _g1_text()
    assert old in text
    with pytest.raises(InputError) as err:
        load_robot_profile(str(_write(tmp_path, text.replace(old, new, 1))))
    message = str(err.value)
    assert expected in message and "unitree_g1.toml" in message
    assert "\n" not in message


def test_a_feet_toe_is_a_later_setting_and_must_name_a_keypoint() -> None:
    profile = load_robot_profile("unitree_g1")
    assert profile.feet.left.toe is None  # the shipped profile keeps its hash
    assert "toe" not in profile.canonical_dict()["feet"]["left"]
    data = profile.model_dump(mode="json")
    data["feet"]["left"]["toe"], data["feet"]["right"]["toe"] = "left_toe", "right_toe"
    with_toes = RobotProfile.model_validate(data)
    assert with_toes.canonical_dict()["feet"]["left"]["toe"] == "left_toe"
    assert with_toes.task_dict() != profile.task_dict()  # a run with toes is another run
    data["feet"]["right"]["toe"] = "right_heel"
    with pytest.raises(ValueError, match=r"feet\.right\.toe: 'right_heel' is not a keypoint"):
        RobotProfile.model_validate(data)


GUIDANCE_KEYPOS = "keypoint_pos = { weight = 3.0, sigma = 1.4285714 }\n"


def test_guidance_joint_scale_gives_a_factor_per_joint(tmp_path: Path) -> None:
    assert _g1_text().count(GUIDANCE_KEYPOS) == 1
    scale = 'joint_scale = { ".*_elbow_joint" = 3.0, "waist_yaw_joint" = 2.0 }\n'
    prof = load_robot_profile(
        str(_write(tmp_path, _g1_text().replace(GUIDANCE_KEYPOS, GUIDANCE_KEYPOS + scale)))
    )
    factors = dict(zip(prof.joints.active, prof.guidance_joint_scale(), strict=True))
    assert factors["left_elbow_joint"] == factors["right_elbow_joint"] == 3.0
    assert factors["waist_yaw_joint"] == 2.0
    assert sum(f == 1.0 for f in factors.values()) == len(factors) - 3
    assert _profile("unitree_g1").guidance_joint_scale() == [1.0] * len(factors)


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ('{ "no_such_joint" = 2.0 }', "'no_such_joint' matches no joint"),
        ('{ ".*_elbow_joint" = 2.0, "left_.*" = 2.0 }', "'left_elbow_joint' matches two patterns"),
        ('{ ".*_elbow_joint" = 0.0 }', "expected > 0"),
    ],
)
def test_a_wrong_guidance_joint_scale_is_named(tmp_path: Path, table: str, expected: str) -> None:
    text = _g1_text().replace(GUIDANCE_KEYPOS, GUIDANCE_KEYPOS + f"joint_scale = {table}\n")
    with pytest.raises(InputError) as err:
        load_robot_profile(str(_write(tmp_path, text)))
    message = str(err.value)
    assert expected in message and "rewards.guidance" in message and "\n" not in message
