"""The robot's feature frame in torch equals the one owner of the layout (core.features)."""

from __future__ import annotations

import numpy as np
import torch

from gmpctl.core.features import FeatureLayout, motion_to_features
from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.frames import quat_rotate, quat_rotate_inverse, robot_features


def test_robot_features_match_motion_to_features(
    prior_store: tuple[ArtifactStore, Artifact],
) -> None:
    store, _ = prior_store
    motion = next(iter(load_motions(store.artifacts("motion")[0]).values()))
    expected = motion_to_features(motion)
    key_vel = np.gradient(motion.keypoint_pos, 1.0 / motion.fps, axis=0)
    t = lambda a: torch.from_numpy(np.ascontiguousarray(a))  # noqa: E731
    got = robot_features(
        FeatureLayout.of(motion),
        t(motion.base_pos),
        t(motion.base_quat),
        t(motion.base_lin_vel),
        t(motion.base_ang_vel),
        t(motion.joint_pos),
        t(motion.keypoint_pos),
        t(key_vel),
    )
    np.testing.assert_allclose(got.numpy(), expected, atol=1e-9)


def test_rotations_invert() -> None:
    q = torch.nn.functional.normalize(torch.randn(5, 4, dtype=torch.float64), dim=1)
    v = torch.randn(5, 3, dtype=torch.float64)
    torch.testing.assert_close(quat_rotate_inverse(q, quat_rotate(q, v)), v)
