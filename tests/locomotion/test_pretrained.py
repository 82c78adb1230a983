"""The shipped pretrained bundle: it imports into a fresh store, with the prior and the
command encoder it was trained with, and its policy rolls out without falling.

The bundle holds the walking run as far as it has got (README, "The walking run"): it
stands and balances under pushes but does not walk yet, so forward progress is not
asserted here; it is what a later session resumes from (``gmpctl train ... --resume``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gmpctl.core.bundle import import_bundle
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import roll_out

BUNDLE = Path(__file__).resolve().parents[2] / "pretrained" / "g1-gmp-walk.tar.xz"


def test_the_pretrained_policy_imports_and_rolls_out(tmp_path: Path) -> None:
    store = ArtifactStore(tmp_path / "store")
    imported = import_bundle(store, BUNDLE)
    assert sorted(a.manifest.kind for a, new in imported if new) == ["command", "policy", "prior"]
    policy = store.resolve("policy:g1-gmp-walk")
    command = store.by_id(policy.manifest.inputs[0].id)
    assert command is not None and command.manifest.kind == "command"
    assert policy.manifest.metrics["run"]  # --resume finds the run it belongs to
    fps = 50
    commands = np.zeros((2, 4 * fps, 3))
    commands[1, fps:, 0] = 0.5  # stand 1 s, then 0.5 m/s
    recordings = roll_out(store, policy, commands)
    assert len(recordings) == 2 and not any(r.fell for r in recordings)
    base = recordings[0].motion.base_pos
    assert base[:, 2].min() > 0.6  # upright: the pelvis stays near its standing height
