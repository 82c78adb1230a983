"""gmpctl.command.figures: the real-motion reference figures of the naturalness table."""

from __future__ import annotations

import numpy as np

from gmpctl.command.figures import real_at_speed
from gmpctl.core.motion import Motion
from gmpctl.metrics.fid import frechet_distance
from helpers import motion_of

FPS = 50.0
JOINTS = ("hip", "knee", "ankle")
KEYS = ("pelvis", "left_foot", "right_foot")


def straight_walk(speed: float, n: int, phase: float) -> Motion:
    """A walk along +x at a constant ``speed`` with swinging joints."""
    t = np.arange(n) / FPS
    pos = np.stack((speed * t, np.zeros(n), np.full(n, 0.75)), axis=1)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    joints = np.stack([0.3 * np.sin(6 * t + phase + k) + k for k in range(3)], axis=1)
    feet = np.array([[0.0, 0.1, -0.7], [0.0, -0.1, -0.7]])
    keys = np.concatenate([pos[:, None], pos[:, None] + feet[None]], axis=1)
    return motion_of(FPS, JOINTS, KEYS, pos, quat, joints, keys)


def test_real_at_speed_scores_every_frame_at_that_speed_edges_included() -> None:
    fast, slow = straight_walk(1.0, 120, 0.0), straight_walk(0.5, 150, 1.0)
    out = real_at_speed([fast, slow], window_s=1.0)
    every = np.concatenate([fast.joint_pos, slow.joint_pos])
    # all of the 1.0 m/s clip's frames, the first and last half second too (a zero-padded
    # moving average would read them as slower and drop them)
    assert out["1"] is not None and np.isclose(out["1"], frechet_distance(fast.joint_pos, every))
    assert out["0.5"] is not None
    assert np.isclose(out["0.5"], frechet_distance(slow.joint_pos, every))
    assert out["1.5"] is None  # no frame within 0.2 m/s of 1.5
