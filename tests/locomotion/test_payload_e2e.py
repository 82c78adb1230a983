"""End to end through the CLI: a policy artifact whose checkpoint carries a pickled payload
(and a manifest rewritten to match, as anyone who can write to the store could do) is
refused by `play` with exit 2 and one line, and nothing runs; a payload in a deployment
export (policy.pt2, policy.pt) runs nothing either, since gmpctl never loads those."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import torch

from gmpctl.core.hashing import sha256_file
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.stage import TrainStageConfig, run_train
from gmpctl.locomotion.train import PPOSettings
from helpers import Payload, gmpctl, one_json


def _rehash(art_path: Path, rel: str) -> None:
    """Rewrite the manifest's entry for ``rel`` so that verification passes."""
    manifest = art_path / "manifest.json"
    raw = json.loads(manifest.read_text())
    for entry in raw["files"]:
        if entry["path"] == rel:
            entry["sha256"] = sha256_file(art_path / rel)
            entry["size"] = (art_path / rel).stat().st_size
    manifest.write_text(json.dumps(raw))


def test_play_refuses_a_planted_checkpoint_and_ignores_planted_exports(
    tmp_path: Path, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    shared, command = command_store
    root = tmp_path / "store"
    shutil.copytree(shared.root, root, ignore=shutil.ignore_patterns("policy", "runs", "rollout"))
    store = ArtifactStore(root)
    ppo = PPOSettings(num_envs=2, steps_per_env=4, max_iterations=1, hidden=(16,))
    task = TaskConfig(randomization=Randomization.off(), start_from_motion=0.0)
    config = TrainStageConfig(task=task, ppo=ppo, threads=1)
    policy, _ = run_train(command.ref, config, store, opts=RunOptions(name="planted"))
    marker = tmp_path / "ran.txt"
    args = ("play", policy.ref, "--seconds", "0.2", "--mcap", str(tmp_path / "p.mcap"), "--json")

    for export in ("policy.pt2", "policy.pt"):  # never what gmpctl runs
        (policy.path / export).write_bytes(b"")
        torch.save({"weights": Payload(marker)}, policy.path / export)
        _rehash(policy.path, export)
    res = gmpctl(*args, store=root)
    assert res.returncode == 0, res.stderr
    assert one_json(res.stdout)["ok"] is True and not marker.exists()

    state = torch.load(policy.path / "model.pt", weights_only=True)
    state["infos"] = Payload(marker)
    torch.save(state, policy.path / "model.pt")
    _rehash(policy.path, "model.pt")
    res = gmpctl(*args, store=root)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "model.pt" in lines[0] and "tensor-only" in lines[0], lines
    assert one_json(res.stdout)["exit_code"] == 2
    assert not marker.exists()
