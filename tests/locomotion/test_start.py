"""Episode start states from motion: the simulated robot is in the motion's frame."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gmpctl.core.errors import InputError
from gmpctl.core.features import FeatureLayout
from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.frames import robot_features
from gmpctl.locomotion.start import EDGE_FRAMES, start_states

PROFILE = load_robot_profile("unitree_g1")
LOW, HIGH = np.array([0.0, -0.3, -0.3]), np.array([1.5, 0.3, 0.3])


def _motions(prior_store: tuple[ArtifactStore, Artifact]) -> dict:
    store, prior = prior_store
    motion = store.by_id(prior.manifest.inputs[0].id)
    assert motion is not None
    return load_motions(motion, None)


def test_a_sampled_start_puts_the_robot_in_the_motion_frame(
    prior_store: tuple[ArtifactStore, Artifact],
) -> None:
    motions = _motions(prior_store)
    starts = start_states(motions, tuple(PROFILE.joints.active), LOW, HIGH)
    assert len(starts) == sum(m.n_frames - 2 * EDGE_FRAMES for m in motions.values())
    assert (starts.command >= LOW).all() and (starts.command <= HIGH).all()
    task = TaskConfig(guidance="none", randomization=Randomization.off())
    env = LocomotionEnv(PROFILE, task, num_envs=4, seed=0, nthread=1)
    heading = np.array([0.0, 1.0, -2.0, 3.0])
    h, quat, joints, lin, ang, jvel, feats, _ = starts.sample(np.random.default_rng(0), 4, heading)
    qpos = np.tile(env.init_qpos, (4, 1))
    qvel = np.zeros((4, env.scene.model.nv))
    qpos[:, env.bq + 2], qpos[:, env.bq + 3 : env.bq + 7] = h, quat
    qpos[:, env.q_adr], qvel[:, env.v_adr] = joints, jvel
    qvel[:, env.bv : env.bv + 3], qvel[:, env.bv + 3 : env.bv + 6] = lin, ang
    env.backend.reset(np.arange(4), qpos, qvel)
    env._read()
    yaw = np.arctan2(
        2 * (quat[:, 0] * quat[:, 3] + quat[:, 1] * quat[:, 2]),
        1 - 2 * (quat[:, 2] ** 2 + quat[:, 3] ** 2),
    )
    np.testing.assert_allclose(yaw, heading, atol=1e-6)
    layout = FeatureLayout.of(next(iter(motions.values())))
    sim = robot_features(
        layout,
        env.base_pos,
        env.base_quat,
        env.lin_vel_w,
        env.ang_vel_w,
        env.dof_pos,
        env.keypoints,
        torch.zeros_like(env.keypoints),
    ).numpy()
    s = layout.slices
    for block, tol in (("height", 1e-5), ("roll_pitch", 1e-4), ("v_base", 1e-4), ("w_base", 1e-4)):
        np.testing.assert_allclose(sim[:, s[block]], feats[:, s[block]], atol=tol, err_msg=block)
    np.testing.assert_allclose(sim[:, s["q"]], feats[:, s["q"]], atol=1e-5)
    # MuJoCo's keypoints against the retargeting's (pinocchio) kinematics: same model
    np.testing.assert_allclose(sim[:, s["p_key"]], feats[:, s["p_key"]], atol=5e-3)


def test_episodes_start_from_motion_with_its_command(
    prior_store: tuple[ArtifactStore, Artifact],
) -> None:
    motions = _motions(prior_store)
    starts = start_states(motions, tuple(PROFILE.joints.active), LOW, HIGH)
    task = TaskConfig(guidance="none", randomization=Randomization.off(), start_from_motion=1.0)
    env = LocomotionEnv(PROFILE, task, num_envs=16, seed=0, nthread=1, starts=starts)
    # every robot starts in a motion frame: joints and commands are the data's
    q = env.dof_pos.numpy()
    dist = np.abs(q[:, None, :] - starts.joints[None]).max(axis=2).min(axis=1)
    assert dist.max() < 1e-5
    assert (env.command[:, 0] > 0.2).float().mean() > 0.5  # walking clips: forward commands


def test_joint_order_is_checked(prior_store: tuple[ArtifactStore, Artifact]) -> None:
    motions = _motions(prior_store)
    with pytest.raises(InputError, match="joint order"):
        start_states(motions, tuple(reversed(PROFILE.joints.active)), LOW, HIGH)
