"""Whole-clip retargeting: constraints, determinism, the band solve and the quality
targets on real clips (the first 300 frames of a 100STYLE clip by default; every sample
clip, G1 and H1, in the slow test)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.human import HumanMotion
from gmpctl.retarget.kinematics import (
    BASE_DOF,
    Pose,
    RobotKinematics,
    load_robot_kinematics,
    so3_exp,
)
from gmpctl.retarget.preprocess import PreprocessConfig, load_human_motion, load_human_motions
from gmpctl.retarget.quality import quality_figures
from gmpctl.retarget.solver.clip import continuous_quaternions, retarget_clip
from gmpctl.retarget.solver.common import RobotTrajectory
from gmpctl.retarget.solver.loops import run_means
from gmpctl.retarget.solver.problem import human_pelvis_frame
from gmpctl.retarget.solver.steps import free_coordinates, projected_step
from gmpctl.retarget.solver.system import _System, band_matrix, solve_banded

REPO = Path(__file__).resolve().parents[2]
MOCAP = REPO / "data" / "mocap"
WALK = MOCAP / "100style_Neutral_FW_first1200.bvh"

#: The retargeting targets (see the stage's specification).
MAX_SKATE = 0.03
MAX_PENETRATION = 0.01
MAX_FLOAT = 0.01
MIN_BONE_COSINE = 0.95


@pytest.fixture(scope="module")
def g1() -> RobotKinematics:
    return load_robot_kinematics(load_robot_profile("unitree_g1"))


def first_frames(human: HumanMotion, frames: int) -> HumanMotion:
    return replace(human, positions=human.positions[:frames], contacts=human.contacts[:frames])


@pytest.fixture(scope="module")
def walk(g1: RobotKinematics) -> HumanMotion:
    return first_frames(load_human_motion(WALK, g1.profile), 300)


@pytest.fixture(scope="module")
def walk_trajectory(walk: HumanMotion, g1: RobotKinematics) -> RobotTrajectory:
    return retarget_clip(walk, g1)


def assert_targets(figures: dict[str, object], name: str) -> None:
    skate, floats = figures["foot_skate"], figures["float"]
    assert isinstance(skate, dict) and isinstance(floats, dict)
    assert figures["joint_limit_violations"] == 0, name
    assert figures["penetration"] <= MAX_PENETRATION, name  # type: ignore[operator]
    assert floats["max"] <= MAX_FLOAT, (name, floats)
    assert skate["max"] <= MAX_SKATE, (name, skate)
    assert figures["bone_cosine"] >= MIN_BONE_COSINE, name  # type: ignore[operator]


# --------------------------------------------------------------------------- real clip


def test_quality_targets_on_a_walking_clip(
    walk: HumanMotion, walk_trajectory: RobotTrajectory, g1: RobotKinematics
) -> None:
    figures = quality_figures(walk, walk_trajectory, g1.profile)
    assert_targets(figures, walk.name)


def test_trajectory_is_consistent(walk_trajectory: RobotTrajectory, g1: RobotKinematics) -> None:
    traj = walk_trajectory
    t, k = traj.n_frames, len(g1.profile.keypoints)
    assert traj.base_pos.shape == (t, 3) and traj.base_quat.shape == (t, 4)
    assert traj.joint_pos.shape == (t, g1.n_joints) and traj.keypoint_pos.shape == (t, k, 3)
    assert traj.joint_names == tuple(g1.profile.joints.active)
    assert np.allclose(np.linalg.norm(traj.base_quat, axis=1), 1.0)
    assert np.all(np.sum(traj.base_quat[1:] * traj.base_quat[:-1], axis=1) > 0.0)
    pin = g1.pinocchio
    for frame in (0, t // 2, t - 1):
        q = pin.q(traj.base_pos[frame], traj.base_quat[frame], traj.joint_pos[frame])
        assert np.allclose(pin.keypoints(q), traj.keypoint_pos[frame], atol=1e-9)
    assert traj.foot_clearance.min() >= 0.0
    stats = traj.stats
    assert {"L_vec", "L_foot", "L_smo", "total", "vec", "smooth"} <= set(stats.cost)
    assert stats.cost["total"] <= stats.initial_cost
    assert stats.iterations >= 1 and stats.seconds > 0.0


def test_same_input_gives_byte_identical_trajectories(
    walk: HumanMotion, walk_trajectory: RobotTrajectory, g1: RobotKinematics
) -> None:
    again = retarget_clip(walk, g1)
    assert again.joint_pos.tobytes() == walk_trajectory.joint_pos.tobytes()
    assert again.base_pos.tobytes() == walk_trajectory.base_pos.tobytes()
    assert again.base_quat.tobytes() == walk_trajectory.base_quat.tobytes()


def test_chunk_size_does_not_change_the_solution(walk: HumanMotion, g1: RobotKinematics) -> None:
    short = first_frames(walk, 120)
    a = retarget_clip(short, g1, SolverConfig(chunk_frames=128))
    b = retarget_clip(short, g1, SolverConfig(chunk_frames=17))
    assert np.allclose(a.joint_pos, b.joint_pos, atol=1e-6)
    assert a.stats.cost["total"] == pytest.approx(b.stats.cost["total"], rel=1e-6)


# --------------------------------------------------------------------------- constraints


def knees_bent_backwards(human: HumanMotion, angle: float = np.radians(45.0)) -> HumanMotion:
    """Each shank turned forward of the thigh line by ``angle`` (a hyperextended knee)."""
    positions = human.positions.copy()
    lateral = human_pelvis_frame(human, ("chest",))[:, :, 1]
    col = human.joints.index
    for side in ("left", "right"):
        hip, knee = positions[:, col(f"{side}_hip")], positions[:, col(f"{side}_knee")]
        ankle = positions[:, col(f"{side}_ankle")]
        thigh = (knee - hip) / np.linalg.norm(knee - hip, axis=1, keepdims=True)
        shank = so3_exp(-angle * lateral) @ thigh[:, :, None]
        new_ankle = knee + shank[..., 0] * np.linalg.norm(ankle - knee, axis=1, keepdims=True)
        positions[:, col(f"{side}_toe")] += new_ankle - ankle
        positions[:, col(f"{side}_ankle")] = new_ankle
    return replace(human, positions=positions)


def test_joint_limits_hold_when_the_human_goes_beyond_them(
    walk: HumanMotion, g1: RobotKinematics
) -> None:
    human = knees_bent_backwards(first_frames(walk, 100))
    traj = retarget_clip(human, g1)
    q = traj.joint_pos
    assert np.all(q >= g1.lower) and np.all(q <= g1.upper)
    knees = [g1.profile.joint_index(f"{side}_knee_joint") for side in ("left", "right")]
    assert np.all(q[:, knees].min(axis=0) == g1.lower[knees])
    assert traj.foot_clearance.min() >= 0.0


def test_short_clips(walk: HumanMotion, g1: RobotKinematics) -> None:
    for frames in (1, 2, 3):
        traj = retarget_clip(first_frames(walk, frames), g1)
        assert traj.joint_pos.shape == (frames, g1.n_joints)
        assert np.all(np.isfinite(traj.joint_pos))


def test_bad_human_input_is_an_input_error(walk: HumanMotion, g1: RobotKinematics) -> None:
    short = first_frames(walk, 5)
    broken = short.positions.copy()
    broken[2, 0, 0] = np.nan
    with pytest.raises(InputError, match="not all finite"):
        retarget_clip(replace(short, positions=broken), g1)
    with pytest.raises(InputError, match="root_human_joints"):
        retarget_clip(short, g1, SolverConfig(root_human_joints=("tail",)))
    with pytest.raises(InputError, match="no frames"):
        retarget_clip(first_frames(walk, 0), g1)


def test_a_zero_length_bone_names_the_file_the_bvh_joints_and_the_frame(
    walk: HumanMotion, g1: RobotKinematics
) -> None:
    short = first_frames(walk, 5)
    broken = short.positions.copy()
    left, right = short.joints.index("left_hip"), short.joints.index("right_hip")
    broken[3, left] = broken[3, right]  # the hips coincide in frame 3
    with pytest.raises(InputError) as err:
        human_pelvis_frame(replace(short, positions=broken), ("chest",))
    message = str(err.value)
    assert message.startswith(f"{short.source}: the human's right_hip -> left_hip")
    assert "BVH joints" in message and "frame 3" in message
    assert "'" + short.skeleton + "'" in message


# --------------------------------------------------------------------------- pieces


def random_system(frames: int, n: int, seed: int = 0) -> _System:
    rng = np.random.default_rng(seed)
    system = _System.zeros(frames, n)
    a = rng.standard_normal((frames, n, n))
    system.hd[:] = a @ np.swapaxes(a, 1, 2) + 3.0 * n * np.eye(n)
    system.h1[:] = rng.standard_normal((frames - 1, n, n))
    system.h2d[:] = rng.standard_normal((frames - 2, n))
    system.h2r[:] = rng.standard_normal((frames - 2, 3, 3))
    system.g[:] = rng.standard_normal((frames, n))
    return system


def dense_matrix(system: _System) -> np.ndarray:
    frames, n = system.hd.shape[:2]
    h = np.zeros((frames * n, frames * n))
    for t in range(frames):
        h[t * n : (t + 1) * n, t * n : (t + 1) * n] = system.hd[t]
        if t + 1 < frames:
            h[t * n : (t + 1) * n, (t + 1) * n : (t + 2) * n] = system.h1[t]
            h[(t + 1) * n : (t + 2) * n, t * n : (t + 1) * n] = system.h1[t].T
        if t + 2 < frames:
            block = np.diag(system.h2d[t])
            block[3:6, 3:6] += system.h2r[t]
            h[t * n : (t + 1) * n, (t + 2) * n : (t + 3) * n] = block
            h[(t + 2) * n : (t + 3) * n, t * n : (t + 1) * n] = block.T
    return h


def test_band_solve_matches_a_dense_solve() -> None:
    frames, n = 9, 10
    system = random_system(frames, n)
    free = np.random.default_rng(1).random((frames, n)) > 0.2
    f = free.ravel()
    h = dense_matrix(system) * np.outer(f, f) + np.diag(np.where(f, 0.5, 1.0))
    band = band_matrix(system, free, 0.5)
    kd = band.shape[0] - 1
    assert kd == 2 * n + 2
    lower = np.zeros_like(h)
    for o in range(kd + 1):
        idx = np.arange(frames * n - o)
        lower[idx + o, idx] = band[o, idx]
    assert np.array_equal(lower, np.tril(h))
    assert not np.tril(h, -kd - 1).any()
    step = solve_banded(system, free, 0.5)
    assert step is not None
    expected = np.linalg.solve(h, -np.where(f, system.g.ravel(), 0.0))
    assert np.allclose(step.ravel(), expected, atol=1e-10)
    assert np.all(step[~free] == 0.0)


def test_held_joints_and_projection(g1: RobotKinematics) -> None:
    n_joints = g1.n_joints
    joints = np.tile(g1.default_joints, (2, 1))
    joints[0, 0] = g1.lower[0]
    joints[1, 0] = g1.upper[0]
    pose = Pose(np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1)), joints)
    g = np.zeros((2, BASE_DOF + n_joints))
    g[:, BASE_DOF] = [1.0, 1.0]  # descent lowers joint 0: outwards at the lower bound only
    free = free_coordinates(pose, g, g1.lower, g1.upper)
    assert not free[0, BASE_DOF] and free[1, BASE_DOF] and free[:, :BASE_DOF].all()
    step = np.zeros_like(g)
    step[:, BASE_DOF:] = 10.0
    moved = projected_step(pose, step, g1.lower, g1.upper)
    assert np.array_equal(moved.joints, np.tile(g1.upper, (2, 1)))


def test_run_means_average_each_contact_run() -> None:
    values = np.arange(6.0).reshape(6, 1, 1)
    mask = np.array([[True], [True], [False], [True], [True], [True]])
    out = run_means(values, mask)
    assert np.allclose(out[:, 0, 0], [0.5, 0.5, 2.0, 4.0, 4.0, 4.0])


def test_continuous_quaternions_never_flip_sign() -> None:
    angles = np.linspace(0.0, 4.0 * np.pi, 200)
    rot = so3_exp(np.stack([np.zeros_like(angles), np.zeros_like(angles), angles], axis=1))
    quat = continuous_quaternions(rot)
    assert quat[0, 0] >= 0.0
    assert np.all(np.sum(quat[1:] * quat[:-1], axis=1) > 0.0)


# --------------------------------------------------------------------------- all clips


@pytest.mark.slow
@pytest.mark.parametrize("robot_name", ["unitree_g1", "unitree_h1"])
def test_quality_targets_on_every_sample_clip(robot_name: str) -> None:
    profile = load_robot_profile(robot_name)
    robot = load_robot_kinematics(profile)
    for path in sorted(MOCAP.glob("*.bvh")):
        for human in load_human_motions(path, profile, config=PreprocessConfig(mirror=True)):
            traj = retarget_clip(human, robot)
            assert_targets(quality_figures(human, traj, profile), human.name)
