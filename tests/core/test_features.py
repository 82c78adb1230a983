"""The motion feature layout: names/slices, round trip, base-frame invariance."""

from __future__ import annotations

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.features import (
    MIN_STD,
    FeatureLayout,
    Normalisation,
    features_to_motion,
    motion_to_features,
    quat_from_yaw_roll_pitch,
    roll_pitch,
)
from gmpctl.core.heading import quat_multiply, quat_rotate, yaw_from_quat, yaw_quat
from gmpctl.core.motion import Motion
from helpers import motion_of

FPS = 50.0
JOINTS = ("hip", "knee", "ankle")
KEYS = ("pelvis", "left_foot", "right_foot", "head")
FEET = ("left_foot", "right_foot")
OFFSETS = np.array([[0.0, 0.0, 0.0], [0.05, 0.1, -0.7], [0.05, -0.1, -0.7], [0.0, 0.0, 0.5]])


def synthetic(n: int = 150) -> Motion:
    """A smooth curved walk with swaying roll/pitch, moving joints and keypoints."""
    t = np.arange(n) / FPS
    yaw = 0.3 + 0.4 * t + 0.1 * np.sin(2 * t)
    roll, pitch = 0.05 * np.sin(3 * t), 0.08 * np.cos(2 * t)
    quat = quat_from_yaw_roll_pitch(yaw, roll, pitch)
    pos = np.stack((np.cos(0.4 * t) * 2, np.sin(0.4 * t) * 2, 0.75 + 0.02 * np.sin(6 * t)), 1)
    wiggle = 0.03 * np.sin(5 * t)[:, None, None] * np.ones((1, len(KEYS), 3))
    keys = pos[:, None, :] + quat_rotate(quat[:, None, :], OFFSETS[None] + wiggle)
    joints = np.stack([0.3 * np.sin(2 * t + k) for k in range(len(JOINTS))], 1)
    return motion_of(FPS, JOINTS, KEYS, pos, quat, joints, keys)


def test_layout_names_slices_units_agree() -> None:
    layout = FeatureLayout(JOINTS, KEYS, FEET, FPS, "toy")
    assert layout.dim == 1 + 2 + 3 + 3 + 3 + 6 * 4
    assert len(layout.names) == len(layout.units) == layout.dim
    slices = layout.slices
    assert slices["height"] == slice(0, 1) and slices["v_key"].stop == layout.dim
    assert layout.names[slices["q"]] == ["q.hip", "q.knee", "q.ankle"]
    assert layout.names[slices["p_key"]][3:6] == [
        "p_key.left_foot.x",
        "p_key.left_foot.y",
        "p_key.left_foot.z",
    ]
    assert FeatureLayout.from_dict(layout.to_dict()) == layout
    with pytest.raises(InputError, match="layout version"):
        FeatureLayout.from_dict({**layout.to_dict(), "layout_version": 99})


def test_roll_pitch_inverts_the_euler_construction() -> None:
    yaw, roll, pitch = np.array([1.2, -2.0]), np.array([0.1, -0.3]), np.array([-0.2, 0.4])
    quat = quat_from_yaw_roll_pitch(yaw, roll, pitch)
    np.testing.assert_allclose(roll_pitch(quat), np.stack((roll, pitch), 1), atol=1e-12)
    np.testing.assert_allclose(yaw_from_quat(quat), yaw, atol=1e-12)


def test_round_trip_features_motion_features() -> None:
    motion = synthetic()
    layout = FeatureLayout.of(motion)
    feats = motion_to_features(motion)
    assert feats.shape == (motion.n_frames, layout.dim)
    rebuilt = features_to_motion(
        feats,
        layout,
        start_xy=motion.base_pos[0, :2],
        start_yaw=float(yaw_from_quat(motion.base_quat[0])),
    )
    again = motion_to_features(rebuilt)
    exact = [b for b in layout.slices if b != "v_key"]
    for block in exact:
        s = layout.slices[block]
        np.testing.assert_allclose(again[:, s], feats[:, s], atol=1e-9, err_msg=block)
    # keypoint velocities are finite differences of the rebuilt (integrated) trajectory
    s = layout.slices["v_key"]
    np.testing.assert_allclose(again[1:-1, s], feats[1:-1, s], atol=0.02)
    # the integrated base trajectory follows the original one closely
    np.testing.assert_allclose(rebuilt.base_pos, motion.base_pos, atol=2e-2)
    np.testing.assert_allclose(rebuilt.keypoint_pos, motion.keypoint_pos, atol=2e-2)
    assert rebuilt.metadata["profile"] == "toy"


def test_features_invariant_to_yaw_rotation_and_horizontal_translation() -> None:
    motion = synthetic()
    angle, shift = 2.1, np.array([3.0, -1.5, 0.0])
    rot = yaw_quat(np.array(angle))
    moved = Motion(
        fps=motion.fps,
        joint_names=motion.joint_names,
        keypoint_names=motion.keypoint_names,
        foot_names=motion.foot_names,
        base_pos=quat_rotate(rot, motion.base_pos) + shift,
        base_quat=quat_multiply(np.broadcast_to(rot, motion.base_quat.shape), motion.base_quat),
        joint_pos=motion.joint_pos,
        base_lin_vel=quat_rotate(rot, motion.base_lin_vel),
        base_ang_vel=quat_rotate(rot, motion.base_ang_vel),
        keypoint_pos=quat_rotate(rot, motion.keypoint_pos) + shift,
        foot_contact=motion.foot_contact,
    )
    np.testing.assert_allclose(motion_to_features(moved), motion_to_features(motion), atol=1e-9)


def test_contacts_are_estimated_from_the_feet() -> None:
    motion = synthetic()
    rebuilt = features_to_motion(motion_to_features(motion), FeatureLayout.of(motion))
    assert rebuilt.foot_contact.shape == (motion.n_frames, 2)


def test_bad_feature_shapes_are_input_errors() -> None:
    layout = FeatureLayout.of(synthetic(10))
    with pytest.raises(InputError, match="expected"):
        features_to_motion(np.zeros((5, layout.dim + 1)), layout)
    with pytest.raises(InputError, match="non-finite"):
        features_to_motion(np.full((5, layout.dim), np.nan), layout)
    other = FeatureLayout(("a",), KEYS, FEET, FPS)
    with pytest.raises(InputError, match="joint_names"):
        other.check(synthetic(10))


def test_normalisation_round_trip_and_floor() -> None:
    rng = np.random.default_rng(0)
    frames = rng.normal(size=(200, 4)) * [1.0, 2.0, 0.5, 0.0] + [0.0, 1.0, -1.0, 3.0]
    norm = Normalisation.fit(frames)
    assert norm.std[3] == MIN_STD
    z = norm.normalise(frames)
    np.testing.assert_allclose(z[:, :3].mean(0), 0.0, atol=1e-12)
    np.testing.assert_allclose(z[:, :3].std(0), 1.0, atol=1e-12)
    np.testing.assert_allclose(norm.denormalise(z), frames, atol=1e-12)
    with pytest.raises(InputError):
        Normalisation.fit(frames[:1])


def test_command_index_reads_the_heading_frame_velocity_and_yaw_rate() -> None:
    motion = synthetic()
    layout = FeatureLayout.of(motion)
    assert [layout.names[i] for i in layout.command_index] == ["v_base.x", "v_base.y", "w_base.z"]
    vel = motion_to_features(motion)[:, layout.command_index]
    heading = yaw_from_quat(motion.base_quat)
    forward = np.stack((np.cos(heading), np.sin(heading)), 1)
    np.testing.assert_allclose(vel[:, 0], (motion.base_lin_vel[:, :2] * forward).sum(1), atol=1e-9)
    np.testing.assert_allclose(vel[:, 2], motion.base_ang_vel[:, 2], atol=1e-9)
