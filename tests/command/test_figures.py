"""gmpctl.command.figures: the real-motion reference figures of the naturalness table."""

from __future__ import annotations

import numpy as np
import pytest

from gmpctl.command import load_command
from gmpctl.command.figures import (
    NATURALNESS_SPEEDS,
    TrackingConfig,
    commanded_rollouts,
    naturalness,
    real_at_speed,
)
from gmpctl.command.stage import training_motions
from gmpctl.core.motion import Motion
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.metrics.fid import frechet_distance
from gmpctl.prior import jfid, to_motions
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


def test_naturalness_scores_the_frames_after_the_settling_time(
    command_store: tuple[ArtifactStore, Artifact],
) -> None:
    store, art = command_store
    model = load_command(store, art)
    prior_art = store.by_id(art.manifest.inputs[0].id)
    assert prior_art is not None
    train = training_motions(store, prior_art)
    config = TrackingConfig(rollouts=2, seconds=1.0, settle_s=0.5, naturalness_rollouts=3)
    out = naturalness(model.prior, model.encoder, train, config, seed=3)
    fps = model.prior.layout.fps
    settle, frames = round(0.5 * fps), round(1.5 * fps)
    commands = [(v, 0.0, 0.0) for v in NATURALNESS_SPEEDS]
    groups = commanded_rollouts(model.prior, model.encoder, commands, 3, frames, 3, config.noise)
    for speed, feats in zip(NATURALNESS_SPEEDS, groups, strict=True):
        key = f"{speed:g}"
        scored = jfid(to_motions(feats[:, settle:], model.prior.layout), train)
        whole = jfid(to_motions(feats, model.prior.layout), train)
        assert out["JFID_command_per_speed"][key] == pytest.approx(scored, rel=1e-6)
        assert out["JFID_command_per_speed_with_settle"][key] == pytest.approx(whole, rel=1e-6)
        assert scored != pytest.approx(whole, rel=1e-6)  # the settling frames are left out
    assert out["seconds"] == 1.0 and out["settle_s"] == 0.5 and out["rollouts"] == 3
