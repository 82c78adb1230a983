"""Quality figures on small synthetic clips with hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from gmpctl.core.robot_model import joint_limits
from gmpctl.core.robot_profile import RobotProfile, load_robot_profile
from gmpctl.retarget.human import HumanMotion
from gmpctl.retarget.quality import foot_skate, horizontal_speed, quality_figures
from gmpctl.retarget.solver import RobotTrajectory, SolverStats

FPS = 50.0
FRAMES = 20


@pytest.fixture(scope="module")
def profile() -> RobotProfile:
    return load_robot_profile("unitree_g1")


def stats() -> SolverStats:
    return SolverStats(0, 0, 0, True, {"total": 0.0}, 0.0, 0.0, 0.0)


def human_standing(profile: RobotProfile) -> HumanMotion:
    """Every semantic joint of the segments at the robot keypoint's rest direction."""
    names = sorted({j for seg in profile.retarget.segments for j in seg.human})
    positions = np.zeros((FRAMES, len(names), 3))
    return HumanMotion(
        name="synthetic",
        source="synthetic",
        skeleton="none",
        mirrored=False,
        fps=FPS,
        joints=tuple(names),
        positions=positions,
        contacts=np.ones((FRAMES, 2), dtype=np.bool_),
        scale=1.0,
        source_fps=FPS,
    )


def trajectory(profile: RobotProfile, keypoints: np.ndarray, joints: np.ndarray) -> RobotTrajectory:
    return RobotTrajectory(
        name="synthetic",
        fps=FPS,
        joint_names=tuple(profile.joints.active),
        keypoint_names=tuple(profile.keypoints),
        base_pos=np.zeros((FRAMES, 3)),
        base_quat=np.tile([1.0, 0.0, 0.0, 0.0], (FRAMES, 1)),
        joint_pos=joints,
        keypoint_pos=keypoints,
        foot_clearance=np.zeros((FRAMES, 2)),
        stats=stats(),
    )


def test_horizontal_speed_ignores_height() -> None:
    t = np.arange(FRAMES) / FPS
    points = np.stack([0.1 * t, 0.0 * t, np.sin(t)], axis=1)
    assert np.allclose(horizontal_speed(points, FPS), 0.1)


def test_foot_skate_per_foot_and_max() -> None:
    t = np.arange(FRAMES) / FPS
    feet = np.zeros((FRAMES, 2, 3))
    feet[:, 0, 0] = 0.2 * t  # left slides at 0.2 m/s
    feet[:, 1, 1] = 1.0 * t  # right moves at 1 m/s but only while in swing
    contacts = np.ones((FRAMES, 2), dtype=np.bool_)
    contacts[:, 1] = False
    skate = foot_skate(feet, contacts, FPS)
    assert skate["left"] == pytest.approx(0.2)
    assert np.isnan(skate["right"])
    assert skate["max"] == pytest.approx(0.2)


def test_quality_figures_hand_values(profile: RobotProfile) -> None:
    human = human_standing(profile)
    kp = {name: i for i, name in enumerate(profile.keypoints)}
    col = {name: i for i, name in enumerate(human.joints)}
    keypoints = np.zeros((FRAMES, len(kp), 3))
    # Every segment: human along +z, robot along +z (cosine 1) except the left thigh,
    # whose robot direction is +x (cosine 0).
    for seg in profile.retarget.segments:
        human.positions[:, col[seg.human[1]], 2] = human.positions[:, col[seg.human[0]], 2] + 1.0
    for seg in profile.retarget.segments:
        a, b = kp[seg.robot[0]], kp[seg.robot[1]]
        keypoints[:, b] = keypoints[:, a] + [0.0, 0.0, 1.0]
    thigh = next(s for s in profile.retarget.segments if s.human == ("left_hip", "left_knee"))
    cascade = keypoints[:, kp[thigh.robot[1]]].copy()
    keypoints[:, kp[thigh.robot[1]]] = keypoints[:, kp[thigh.robot[0]]] + [1.0, 0.0, 0.0]
    shift = keypoints[:, kp[thigh.robot[1]]] - cascade
    for name in ("left_ankle", "left_toe", "left_foot"):
        keypoints[:, kp[name]] += shift
    # Left contact foot slides at 0.05 m/s along y.
    keypoints[:, kp["left_foot"], 1] += 0.05 * np.arange(FRAMES) / FPS
    joints = np.tile(np.array(profile.default_joint_positions()), (FRAMES, 1))
    _, upper = joint_limits(profile)
    joints[3, 0] = upper[0] + 0.1  # one violation
    joints[:, 1] += 0.5 * (np.arange(FRAMES) / FPS) ** 2  # 1 rad/s^2 on one joint of 21
    traj = trajectory(profile, keypoints, joints)
    clearance = np.full((FRAMES, 2), 0.004)
    clearance[5, 1] = -0.003
    traj = RobotTrajectory(**{**traj.__dict__, "foot_clearance": clearance})
    figures = quality_figures(human, traj, profile)
    n_seg = len(profile.retarget.segments)
    assert figures["bone_cosine"] == pytest.approx((n_seg - 1) / n_seg)
    assert figures["bone_cosine_min"] == pytest.approx(0.0)
    assert figures["joint_limit_violations"] == 1
    assert figures["penetration"] == pytest.approx(0.003)
    assert figures["float"]["left"] == pytest.approx(0.004)
    assert figures["float"]["max"] == pytest.approx(0.004)
    assert figures["foot_skate"]["left"] == pytest.approx(0.05)
    assert figures["foot_skate"]["right"] == pytest.approx(0.0)
    assert figures["source_foot_skate"]["max"] == pytest.approx(0.0)
    # RMS over (T-2) x 21 accelerations, one joint at 1 rad/s^2 except the violation's jump.
    acc = (joints[2:] - 2 * joints[1:-1] + joints[:-2]) * FPS**2
    assert figures["smoothness"] == pytest.approx(float(np.sqrt(np.mean(acc**2))))
    assert figures["frames"] == FRAMES


def test_no_penetration_reports_zero(profile: RobotProfile) -> None:
    human = human_standing(profile)
    for i in range(len(human.joints)):
        human.positions[:, i, 2] = i  # distinct points: every segment has a direction
    keypoints = np.zeros((FRAMES, len(profile.keypoints), 3))
    keypoints[..., 2] = np.arange(len(profile.keypoints))
    joints = np.tile(np.array(profile.default_joint_positions()), (FRAMES, 1))
    figures = quality_figures(human, trajectory(profile, keypoints, joints), profile)
    assert figures["penetration"] == 0.0
    assert figures["joint_limit_violations"] == 0
    assert figures["smoothness"] == pytest.approx(0.0)
