"""The AMP baseline: the expert data amp-rsl-rl loads and the environment's AMP state
describe the same quantities, in the same order and frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from gmpctl.core.evaluable import lineage_motion
from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.amp import write_dataset
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.frames import quat_rotate_inverse
from helpers import Payload

PROFILE = load_robot_profile("unitree_g1")
NAMES = list(PROFILE.joints.active)


def test_expert_data_round_trips_through_amp_rsl_rl(
    prior_store: tuple[ArtifactStore, Artifact], tmp_path: Path
) -> None:
    from amp_rsl_rl.utils import AMPLoader

    from gmpctl.locomotion.amp import safe_loader

    safe_loader()
    store, prior = prior_store
    motion_art = lineage_motion(store, prior)
    assert motion_art is not None
    motions = load_motions(motion_art)
    datasets = write_dataset(motions, NAMES, tmp_path)
    assert sum(datasets.values()) == pytest.approx(1.0)
    loader = AMPLoader(
        device="cpu",
        dataset_path_root=tmp_path,
        datasets=datasets,
        simulation_dt=0.02,
        slow_down_factor=1,
        expected_joint_names=NAMES,
    )
    for data, (name, motion) in zip(loader.motion_data, motions.items(), strict=True):
        j = len(NAMES)
        obs = data.get_amp_dataset_obs(torch.arange(50, 150)).numpy()
        assert obs.shape[1] == 2 * j + 6
        q = motion.joint_pos[50:150, [motion.joint_names.index(n) for n in NAMES]]
        # amp-rsl-rl resamples onto its own time grid: allow a fraction of a frame's motion
        assert np.abs(obs[:, :j] - q).max() < 0.05, name
        rot = Rotation.from_quat(motion.base_quat[50:150][:, [1, 2, 3, 0]])
        v_body = rot.inv().apply(np.array(motion.base_lin_vel[50:150]))
        assert np.median(np.abs(obs[:, 2 * j : 2 * j + 3] - v_body)) < 0.05, name


def test_a_pickled_clip_file_cannot_run_code(tmp_path: Path) -> None:
    from amp_rsl_rl.utils import AMPLoader

    from gmpctl.locomotion.amp import safe_loader

    safe_loader()
    marker = tmp_path / "ran.txt"
    np.save(tmp_path / "evil.npy", np.array(Payload(marker), dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="pickle"):
        AMPLoader(
            device="cpu",
            dataset_path_root=tmp_path,
            datasets={"evil": 1.0},
            simulation_dt=0.02,
            slow_down_factor=1,
            expected_joint_names=NAMES,
        )
    assert not marker.exists()


def test_environment_amp_state_is_joint_state_then_body_velocities() -> None:
    config = TaskConfig(guidance="amp", randomization=Randomization.off())
    env = LocomotionEnv(PROFILE, config, num_envs=3, seed=0, nthread=1)
    for _ in range(5):
        obs, *_ = env.step(torch.randn(3, env.num_actions))
    amp = obs["amp"]
    j = env.num_actions
    assert amp.shape == (3, 2 * j + 6)
    torch.testing.assert_close(amp[:, :j], env.dof_pos)
    torch.testing.assert_close(amp[:, j : 2 * j], env.dof_vel)
    torch.testing.assert_close(
        amp[:, 2 * j : 2 * j + 3], quat_rotate_inverse(env.base_quat, env.lin_vel_w)
    )
    torch.testing.assert_close(amp[:, 2 * j + 3 :], env.ang_vel_b)
    plain = config.model_copy(update={"guidance": "none"})
    obs = LocomotionEnv(PROFILE, plain, num_envs=1, seed=0, nthread=1).get_observations()
    assert "amp" not in obs
