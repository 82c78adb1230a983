"""The mirror maps: partners and signs, an involution, and consistent with physics: the
observation of a physically mirrored robot is the mirror of the robot's observation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.reference import reference_from_artifact
from gmpctl.locomotion.symmetry import (
    action_mirror,
    augment,
    joint_mirror,
    observation_mirror,
    partner,
)

PROFILE = load_robot_profile("unitree_g1")


def test_partners_and_joint_signs() -> None:
    assert partner("left_knee_joint") == "right_knee_joint"
    assert partner("right_toe") == "left_toe"
    assert partner("waist_yaw_joint") == "waist_yaw_joint"
    names = ["left_hip_roll_joint", "right_hip_roll_joint", "waist_yaw_joint", "left_knee"]
    names.append("right_knee")
    axes = np.array([[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 0]], dtype=float)
    perm, sign = joint_mirror(names, axes)
    assert perm == [1, 0, 2, 4, 3] and sign == [-1.0, -1.0, -1.0, 1.0, 1.0]
    with pytest.raises(InputError, match="no mirror partner"):
        joint_mirror(["left_knee"], np.array([[0.0, 1.0, 0.0]]))
    with pytest.raises(InputError, match="different local axes"):
        joint_mirror(["left_a", "right_a"], np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]))


def _env(reference: object, guidance: str = "gmp") -> LocomotionEnv:
    config = TaskConfig(guidance=guidance, randomization=Randomization.off())  # type: ignore[arg-type]
    return LocomotionEnv(PROFILE, config, num_envs=2, seed=0, reference=reference, nthread=1)


def _mirror_state(env: LocomotionEnv, rng: np.random.Generator) -> None:
    """Env 0 in a random moving state, env 1 its physical mirror image."""
    amap = action_mirror(env)
    perm, sign = amap.perm.numpy(), amap.scale.numpy().astype(np.float64)
    qpos = np.tile(env.init_qpos, (2, 1))
    qvel = np.zeros((2, env.scene.model.nv))
    qpos[0, env.bq : env.bq + 3] = [0.3, 0.2, 0.78]
    half = np.array([0.1, 0.05, 0.4]) / 2  # roll, pitch, yaw
    c, s = np.cos(half), np.sin(half)
    quat = np.array(
        [
            c[0] * c[1] * c[2] + s[0] * s[1] * s[2],
            s[0] * c[1] * c[2] - c[0] * s[1] * s[2],
            c[0] * s[1] * c[2] + s[0] * c[1] * s[2],
            c[0] * c[1] * s[2] - s[0] * s[1] * c[2],
        ]
    )
    qpos[0, env.bq + 3 : env.bq + 7] = quat
    qpos[0, env.q_adr] += rng.uniform(-0.3, 0.3, len(env.q_adr))
    qvel[0, env.bv : env.bv + 6] = [0.6, 0.2, -0.1, 0.3, -0.2, 0.4]
    qvel[0, env.v_adr] = rng.uniform(-2, 2, len(env.v_adr))
    qpos[1] = qpos[0]
    qpos[1, env.bq + 1] *= -1
    qpos[1, env.bq + 3 : env.bq + 7] = quat * [1, -1, 1, -1]
    qpos[1, env.q_adr] = sign * qpos[0, env.q_adr][perm]
    qvel[1, env.bv : env.bv + 6] = qvel[0, env.bv : env.bv + 6] * [1, -1, 1, -1, 1, -1]
    qvel[1, env.v_adr] = sign * qvel[0, env.v_adr][perm]
    env.backend.reset(np.arange(2), qpos, qvel)
    env._read()
    env.command[0] = torch.tensor([0.8, 0.2, 0.3])
    env.command[1] = torch.tensor([0.8, -0.2, -0.3])
    env.actions[0] = torch.from_numpy(rng.uniform(-1, 1, len(perm))).float()
    env.actions[1] = amap(env.actions[:1])[0]


def test_the_mirror_of_an_observation_is_the_observation_of_the_mirrored_robot(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:
    store, command = command_store
    ref = reference_from_artifact(store, command, 2)
    env = _env(ref)
    _mirror_state(env, np.random.default_rng(0))
    # the reference anchored on each robot's own frame: the mirrored robot's is the mirror
    ref.anchor(torch.arange(2), env.features())
    env.ref_next = ref.state.clone()
    obs = env.observations()
    maps = observation_mirror(env)
    for group in ("policy", "critic"):
        x = obs[group]
        # float32 kinematics, renormalised by stds down to a few mm: agreement to 2e-3 std
        torch.testing.assert_close(maps[group](x[:1])[0], x[1], atol=2e-3, rtol=1e-3)
        torch.testing.assert_close(maps[group](maps[group](x)), x, atol=1e-4, rtol=1e-4)


def test_clock_phase_and_augmented_batches() -> None:
    env = _env(None, guidance="clock")
    _mirror_state(env, np.random.default_rng(1))
    env.episode_length_buf[:] = torch.tensor([7, 7 + round(0.4 / env.dt)])  # half a period
    obs = env.observations()
    phase = slice(obs["policy"].shape[1] - 2, None)
    maps = observation_mirror(env)
    # env 1 is half a period on: its clock is env 0's mirror, and so is its gait block
    torch.testing.assert_close(
        maps["policy"](obs["policy"][:1])[0], obs["policy"][1], atol=1e-5, rtol=1e-5
    )
    aug, act = augment(env, obs, torch.ones(2, env.num_actions))
    assert aug is not None and act is not None
    assert aug.batch_size[0] == 4 and act.shape == (4, env.num_actions)
    torch.testing.assert_close(aug["policy"][:2], obs["policy"])
    torch.testing.assert_close(aug["policy"][2:, phase], -obs["policy"][:, phase])
    knee = env.idx.joint_names.index("left_knee_joint")
    roll = env.idx.joint_names.index("left_hip_roll_joint")
    assert act[2, knee] == 1.0 and act[2, roll] == -1.0
    assert not math.isnan(float(aug["critic"].sum()))
