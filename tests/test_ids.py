"""Artifact ids stay put: the same inputs and settings give the same ids, through
today's config models and hashing (a refactor that renamed, moved or re-defaulted a
setting would change them).

* the retarget plan of the shipped clips (default settings) has a pinned id;
* each manifest of the shipped pretrained bundle round-trips through its stage's config
  model to the same recorded form and hashes (with its input ids) to its id (the policy's
  profile hash is that of the profile it was trained with, which a later edit may change);
* which profile edits move which ids: a reward edit keeps the motion's id and changes the
  policy's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from gmpctl.core.bundle import import_bundle
from gmpctl.core.hashing import artifact_key
from gmpctl.core.store import Artifact, ArtifactStore

REPO = Path(__file__).resolve().parents[1]
BUNDLE = REPO / "pretrained" / "g1-gmp-walk.tar.xz"
# Moved on purpose by the base smoothing (solver.smooth_base_position_weight 1 -> 100,
# 2026-12-17; was 1855c44c..., before the rolling feet 2b62e141...).
PINNED_MOTION_ID = "1412bd4bd348152f254d442b033975449d05de60b0f64d6ba02b1df48e7618f9"


@pytest.fixture(scope="module")
def bundle(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Artifact]:
    store = ArtifactStore(tmp_path_factory.mktemp("store"))
    return {a.manifest.kind: a for a, _ in import_bundle(store, BUNDLE)}


def _key(art: Artifact, config: dict[str, Any]) -> str:
    m = art.manifest
    return artifact_key(m.kind, m.name, m.stage, m.stage_version, config, [i.id for i in m.inputs])


def test_the_retarget_plan_of_the_shipped_clips_is_the_priors_input(
    bundle: dict[str, Artifact], tmp_path: Path
) -> None:
    from gmpctl.retarget.stage import (
        STAGE,
        STAGE_VERSION,
        RetargetConfig,
        expand_inputs,
        plan_config,
        precheck,
    )

    paths = expand_inputs([str(REPO / "data" / "mocap" / "*.bvh")])
    config = RetargetConfig()
    resolved = plan_config(config, paths, precheck(paths, config))
    plan = ArtifactStore(tmp_path).plan(
        kind="motion", name="unitree_g1", stage=STAGE, stage_version=STAGE_VERSION, config=resolved
    )
    # the id of today's shipped data and G1 profile (the bundle's prior was fitted on a
    # motion made before task sections left the hash: 5a4cab41bbd8...)
    assert plan.id == PINNED_MOTION_ID


def test_the_prior_config_round_trips(bundle: dict[str, Artifact]) -> None:
    from gmpctl.prior.stage import FitPriorConfig

    art = bundle["prior"]
    recorded = dict(art.manifest.config)
    fields = {k: recorded[k] for k in FitPriorConfig.model_fields if k in recorded}
    again = {**recorded, **FitPriorConfig.model_validate(fields).model_dump(mode="json")}
    assert again == recorded and _key(art, again) == art.manifest.id


def test_the_command_config_round_trips(bundle: dict[str, Artifact]) -> None:
    from gmpctl.command.stage import FitCommandConfig, recorded_config

    art = bundle["command"]
    recorded = dict(art.manifest.config)
    settings = {k: v for k, v in recorded.items() if k != "seed"}
    again = recorded_config(FitCommandConfig.model_validate(settings), 0)
    assert again == recorded and _key(art, again) == art.manifest.id


def test_the_policy_config_round_trips(bundle: dict[str, Artifact]) -> None:
    from gmpctl.locomotion.stage import TrainStageConfig, recorded_config

    art = bundle["policy"]
    recorded = dict(art.manifest.config)
    settings = {k: v for k, v in recorded.items() if k != "seed"}
    settings.pop("profile_sha256", None)  # recorded, not a setting
    again = recorded_config(TrainStageConfig.model_validate(settings), recorded["seed"])
    assert len(again["profile_sha256"]) == 64  # today's profile's; the policy's may be older

    def without_profile(config: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in config.items() if k != "profile_sha256"}

    assert without_profile(again) == without_profile(recorded)
    assert _key(art, recorded) == art.manifest.id


def test_a_reward_edit_keeps_the_motion_id_and_changes_the_policy_id(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gmpctl.core import robot_profile
    from gmpctl.locomotion.stage import TrainStageConfig, recorded_config

    base = robot_profile.load_robot_profile("unitree_g1")
    rewards = base.rewards.model_copy(update={"feet_air_time_target": 0.2})
    edited = base.model_copy(update={"rewards": rewards})
    assert edited.motion_dict() == base.motion_dict()
    assert edited.task_dict() != base.task_dict()
    config = TrainStageConfig(profile="unitree_g1")
    before = recorded_config(config, 0)
    monkeypatch.setattr(robot_profile, "load_robot_profile", lambda name: edited)
    after = recorded_config(config, 0)
    assert before["profile_sha256"] != after["profile_sha256"]


def test_a_later_profile_setting_at_its_default_keeps_the_profile_hash() -> None:
    from gmpctl.core import robot_profile

    base = robot_profile.load_robot_profile("unitree_g1")
    assert "feet_air_time_negative" not in base.task_dict()["rewards"]
    assert "feet_air_time_negative" in base.json_dict()["rewards"]  # `profiles show` has it
    on = base.rewards.model_copy(update={"feet_air_time_negative": True})
    edited = base.model_copy(update={"rewards": on})
    assert edited.task_dict()["rewards"]["feet_air_time_negative"] is True
    assert edited.motion_dict() == base.motion_dict()
    # a nested later setting (rewards.regularization.feet_force) likewise
    assert "feet_force" not in base.task_dict()["rewards"]["regularization"]
    reg = base.rewards.regularization.model_copy(
        update={
            "feet_force": base.rewards.regularization.feet_force.model_copy(
                update={"weight": -0.01}
            )
        }
    )
    forced = base.model_copy(
        update={"rewards": base.rewards.model_copy(update={"regularization": reg})}
    )
    assert forced.task_dict()["rewards"]["regularization"]["feet_force"]["weight"] == -0.01


#: The settings every recorded config and profile hash has held since they were first
#: hashed. A setting added since must be registered as a later setting
#: (``gmpctl.locomotion.config.LATER_SETTINGS``,
#: ``gmpctl.core.robot_profile.profile.LATER_SETTINGS``), left out at its default, or every
#: earlier run's folder and artifact id changes and ``--resume`` starts the run again.
HASHED_TASK = {
    "action_clip", "anchor", "command_curriculum", "commands", "curriculum_threshold",
    "curriculum_vx_start", "episode_s", "gait", "guidance", "max_tilt_cos",
    "min_base_height", "only_positive_rewards", "penalty_ramp_steps", "penalty_start",
    "r_dof", "r_keypos", "randomization", "reanchor_error", "reanchor_every_s",
    "start_from_motion",
}  # fmt: skip
HASHED_PPO = {
    "checkpoint_every", "desired_kl", "entropy_coef", "epochs", "gamma", "hidden",
    "init_std", "lam", "learning_rate", "max_iterations", "mini_batches", "num_envs",
    "steps_per_env",
}  # fmt: skip
HASHED_REGULARIZATION = {
    "action_rate", "action_smoothness", "ang_vel_xy", "dof_acc", "dof_deviation", "dof_vel",
    "feet_air_time", "lin_vel_z", "no_fly", "orientation", "self_collision", "termination",
    "torques",
}  # fmt: skip


def test_settings_added_later_are_registered_and_left_out_at_their_default() -> None:
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.stage import TrainStageConfig, recorded_config

    recorded = recorded_config(TrainStageConfig(profile="unitree_g1"), 0)
    assert set(recorded["task"]) == HASHED_TASK, set(recorded["task"]) ^ HASHED_TASK
    assert set(recorded["ppo"]) == HASHED_PPO, set(recorded["ppo"]) ^ HASHED_PPO
    rewards = load_robot_profile("unitree_g1").task_dict()["rewards"]
    assert set(rewards["regularization"]) == HASHED_REGULARIZATION
    assert set(rewards) == {"feet_air_time_cap", "feet_air_time_target", "gait", "guidance",
                            "regularization", "task"}  # fmt: skip
