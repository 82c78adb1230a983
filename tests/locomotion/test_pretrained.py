"""The shipped pretrained bundle: it imports into a fresh store and its policy walks."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gmpctl.core.bundle import import_bundle
from gmpctl.core.features import FeatureLayout, motion_to_features
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import roll_out

BUNDLE = Path(__file__).resolve().parents[2] / "pretrained" / "g1-gmp-walk.tar.xz"


def test_the_pretrained_policy_imports_and_walks_forward(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path / "store")
    imported = import_bundle(store, BUNDLE)
    kinds = sorted(a.manifest.kind for a, new in imported if new)
    assert kinds == ["command", "policy", "prior"]
    policy = store.resolve("policy:g1-gmp-walk")
    fps, seconds = 50, 4.0
    commands = np.zeros((1, int(seconds * fps), 3))
    commands[0, fps:, 0] = 0.5  # stand 1 s, then 0.5 m/s
    (rec,) = roll_out(store, policy, commands)
    assert not rec.fell
    layout = FeatureLayout.of(rec.motion)
    vx = motion_to_features(rec.motion)[:, layout.slices["v_base"].start]
    assert vx[-fps:].mean() > 0.25  # it moves forward at the command
    travel = rec.motion.base_pos[-1, :2] - rec.motion.base_pos[fps, :2]
    assert np.linalg.norm(travel) > 0.5
