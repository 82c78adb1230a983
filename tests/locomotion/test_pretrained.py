"""The shipped pretrained bundle: it imports into a fresh store, with the prior and the
command encoder it was trained with, and its policy rolls out without falling.

The bundle holds the walking run as far as it has got (docs/walking.md, "The walking run", 40.0 M
steps, the issue's budget): it balances under pushes and moves forward under a forward
command (0.19 m/s at 0.5 m/s, 1.04 m/s at 1.0 m/s; MELV 2.36) with a shuffle, not yet
the issue's walk; a later session continues from it
(``gmpctl train ... --init-from policy:g1-gmp-walk``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.bundle import import_bundle
from gmpctl.core.heading import yaw_from_quat
from gmpctl.core.motion import Motion
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.rollout import roll_out

BUNDLE = Path(__file__).resolve().parents[2] / "pretrained" / "g1-gmp-walk.tar.xz"


def forward_progress(motion: Motion, frame: int) -> float:
    """Metres the base travelled from ``frame`` to the end, along its heading at ``frame``."""
    yaw = float(yaw_from_quat(motion.base_quat[frame]))
    travel = motion.base_pos[-1, :2] - motion.base_pos[frame, :2]
    return float(np.dot(travel, [np.cos(yaw), np.sin(yaw)]))


def speed_at_half_a_metre(store: ArtifactStore, policy: Artifact, seconds: int) -> float:
    """The forward speed (m/s) from 2 s to the end of a ``seconds`` rollout that stands
    1 s, then walks under 0.5 m/s; asserts that it does not fall."""
    fps = 50
    commands = np.zeros((1, seconds * fps, 3))
    commands[0, fps:, 0] = 0.5
    (rec,) = roll_out(store, policy, commands)
    assert not rec.fell
    return forward_progress(rec.motion, 2 * fps) / (seconds - 2)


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
    assert np.linalg.norm(base[-1, :2] - base[0, :2]) < 0.15  # standing stays in place
    forward = forward_progress(recordings[1].motion, fps)
    assert forward > 0.2  # 3 s at a 0.5 m/s command: forward progress (0.19 m/s measured)


def test_the_residual_run_imports_as_a_resumable_residual_policy(tmp_path: Path) -> None:
    # pretrained/g1-walk-residual.tar.xz holds only the policy: its command and prior come
    # from the walking bundle (the same command artifact), as the README says
    from gmpctl.locomotion.stage import settings_of

    store = ArtifactStore(tmp_path / "store")
    import_bundle(store, BUNDLE)
    imported = import_bundle(store, BUNDLE.with_name("g1-walk-residual.tar.xz"))
    assert [a.manifest.kind for a, new in imported if new] == ["policy"]
    policy = store.resolve("policy:g1-walk-residual")
    assert store.by_id(policy.manifest.inputs[0].id) is not None  # its command is there
    assert settings_of(policy).task.action_base == "reference"
    assert policy.manifest.metrics["env_steps"] > 18e6 and policy.manifest.metrics["run"]


def test_the_clock_baseline_imports_and_walks_at_half_a_metre_a_second(tmp_path: Path) -> None:
    # pretrained/g1-clock.tar.xz: the comparison table's clock row (20.3 M steps), the
    # policy only; its command artifact comes from the walking bundle
    store = ArtifactStore(tmp_path / "store")
    import_bundle(store, BUNDLE)
    imported = import_bundle(store, BUNDLE.with_name("g1-clock.tar.xz"))
    assert [a.manifest.kind for a, new in imported if new] == ["policy"]
    policy = store.resolve("policy:g1-clock")
    assert policy.manifest.metrics["guidance"] == "clock"
    fps = 50
    commands = np.zeros((1, 5 * fps, 3))
    commands[0, :, 0] = 0.5
    (rec,) = roll_out(store, policy, commands)
    assert not rec.fell
    forward = forward_progress(rec.motion, 2 * fps)
    assert forward / 3.0 > 0.35  # m/s over the last 3 s (0.54 measured in walk_check)


#: Bundles kept to continue a run: the policy with its command (its prior, prior:fb075, does
#: not travel with it), and the settings each was trained with. g1-walk-gated: the first
#: policy at the naturalness bar (JFID 1.20, MELV 2.59; docs/walking.md "Why GMP-guided policies
#: stood at 0.5 m/s"); g1-walk-gated-filter: the most natural tracker so far (JFID 1.15,
#: MELV 2.74, no fall in 32 pushed episodes; docs/walking.md "The chatter"); g1-walk-gated-stance:
#: the first at the bar's speeds and yaw rate (0.50 / 1.04 m/s, 0.33 rad/s; JFID 1.46, MELV
#: 2.64), trained under the single-stance term (docs/walking.md "Friction reaches the feet");
#: g1-walk-scratch-vx06s: the from-scratch run with those settings, at the 40 M budget
#: (docs/walking.md "A from-scratch run to the 40 M budget").
KEPT = {
    "g1-walk-gated": {"imitation_gate": 0.1, "action_filter": None, "yaw": (-0.3, 0.3)},
    "g1-walk-gated-filter": {"imitation_gate": 0.05, "action_filter": 0.6, "yaw": (-0.5, 0.5)},
    "g1-walk-gated-stance": {"imitation_gate": 0.05, "action_filter": 0.6, "yaw": (-0.5, 0.5)},
    "g1-walk-scratch-vx06s": {"imitation_gate": 0.05, "action_filter": 0.6, "yaw": (-0.5, 0.5)},
}


@pytest.mark.parametrize("name", sorted(KEPT))
def test_a_kept_run_imports_with_its_command_and_settings(tmp_path: Path, name: str) -> None:
    from gmpctl.locomotion.stage import settings_of

    store = ArtifactStore(tmp_path / "store")
    imported = import_bundle(store, BUNDLE.with_name(f"{name}.tar.xz"))
    assert sorted(a.manifest.kind for a, new in imported if new) == ["command", "policy"]
    policy = store.resolve(f"policy:{name}")
    task, want = settings_of(policy).task, KEPT[name]
    assert task.guidance == "gmp" and task.imitation_gate == want["imitation_gate"]
    assert task.action_filter == want["action_filter"] and task.commands.yaw == want["yaw"]
    assert policy.manifest.metrics["env_steps"] > 6e6 and policy.manifest.metrics["run"]
    assert store.by_id(policy.manifest.inputs[0].id) is not None  # its command is there


def test_the_shipped_prior_is_the_one_the_kept_runs_commands_name(tmp_path: Path) -> None:
    # pretrained/prior-fb075.tar.xz: prior:fb075 as the from-scratch run was trained with
    # (rebuilt on 2026-12-22; a rebuild on another machine gives other weights under the
    # same id, README "Fit to fit"), so a kept GMP policy plays on a fresh clone
    store = ArtifactStore(tmp_path / "store")
    imported = import_bundle(store, BUNDLE.with_name("prior-fb075.tar.xz"))
    assert [a.manifest.kind for a, new in imported if new] == ["prior"]
    prior = store.resolve("prior:fb075")
    assert prior.manifest.metrics["free_bits"] == 0.75
    import_bundle(store, BUNDLE.with_name("g1-walk-scratch-vx06s.tar.xz"))
    policy = store.resolve("policy:g1-walk-scratch-vx06s")
    command = store.by_id(policy.manifest.inputs[0].id)
    assert command is not None and command.manifest.inputs[0].id == prior.manifest.id
    assert speed_at_half_a_metre(store, policy, seconds=4) > 0.25  # m/s (0.51 in walk_check)


#: The stepping GMP chain, in import order: the prior, the command (with the from-scratch
#: run), then each policy after the one it was warm-started from.
STEPPING_CHAIN = (
    "prior-fb075",
    "g1-walk-scratch-vx06s",
    "g1-clock-gait",
    "g1-walk-warp-from-clock",
    "g1-walk-warp-fast-lowstd-g5",
    "g1-walk-warp-yawavg",
    "g1-walk-warp-yawtight-lin",
)


def test_the_stepping_policy_plays_as_trained_without_its_profile_variant(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # pretrained/g1-walk-warp-yawtight-lin.tar.xz (38.66 M steps, docs/walking.md "A tighter
    # yaw kernel, ..."): trained under a profile variant, it carries that profile, so it
    # rolls out as trained under the shipped profiles folder, without a warning
    from gmpctl.locomotion.policy_profile import PROFILE_FILE, profile_of, profile_sha256

    store = ArtifactStore(tmp_path / "store")
    for name in STEPPING_CHAIN:
        import_bundle(store, BUNDLE.with_name(f"{name}.tar.xz"))
    policy = store.resolve("policy:g1-walk-warp-yawtight-lin")
    assert PROFILE_FILE in {f.path for f in policy.manifest.files}
    profile = profile_of(policy)
    assert profile.feet.left.toe == "left_toe"  # the variant's, not the shipped profile's
    assert profile.rewards.task.ang_vel_tracking.sigma == 0.1
    assert profile_sha256(profile) == policy.manifest.config["profile_sha256"]
    assert policy.manifest.metrics["total_env_steps"] <= 40e6  # the budget
    assert speed_at_half_a_metre(store, policy, seconds=5) > 0.35  # m/s (0.59 in walk_check)
    assert "warning" not in capsys.readouterr().err
