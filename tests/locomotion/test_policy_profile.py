"""A policy carries the robot profile it was trained under: rollouts rebuild it from the
artifact, not from whatever profiles folder is set where they run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.paths import PROFILES_ENV, profiles_dir
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.config import Randomization, TaskConfig
from gmpctl.locomotion.policy_profile import PROFILE_FILE, profile_of, profile_sha256
from gmpctl.locomotion.rollout import eval_env
from gmpctl.locomotion.stage import TrainStageConfig, run_train
from gmpctl.locomotion.train import PPOSettings

DEFAULT_LINE = "ang_vel_tracking = { weight = 2.5, sigma = 0.25 }"


def _variant(tmp_path: Path) -> Path:
    """A profiles folder whose G1 yaw-tracking term weighs 3.5 and has sigma 0.1."""
    out = tmp_path / "profiles"
    shutil.copytree(profiles_dir(), out)
    toml = out / "robots" / "unitree_g1.toml"
    text = toml.read_text(encoding="utf-8")
    assert text.count(DEFAULT_LINE) == 1
    toml.write_text(
        text.replace(DEFAULT_LINE, "ang_vel_tracking = { weight = 3.5, sigma = 0.1 }"),
        encoding="utf-8",
    )
    return out


@pytest.fixture(scope="module")
def variant_policy(
    command_store: tuple[ArtifactStore, Artifact], tmp_path_factory: pytest.TempPathFactory
) -> Artifact:
    store, command = command_store
    ppo = PPOSettings(num_envs=4, steps_per_env=4, max_iterations=1, hidden=(16,))
    task = TaskConfig(randomization=Randomization.off(), start_from_motion=0.0)
    config = TrainStageConfig(task=task, ppo=ppo, threads=1)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(PROFILES_ENV, str(_variant(tmp_path_factory.mktemp("variant"))))
        art, _ = run_train(command.ref, config, store, opts=RunOptions(name="variant"))
    return art


def test_a_policy_rolls_out_under_the_profile_it_was_trained_with(
    variant_policy: Artifact, command_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, _ = command_store
    assert (variant_policy.path / PROFILE_FILE).is_file()
    profile = profile_of(variant_policy)  # the shipped profiles folder is set here
    term = profile.rewards.task.ang_vel_tracking
    assert (term.weight, term.sigma) == (3.5, 0.1)
    assert profile_sha256(profile) == variant_policy.manifest.config["profile_sha256"]
    env = eval_env(store, variant_policy, 1)
    assert env.profile.rewards.task.ang_vel_tracking.weight == 3.5


def test_an_edited_profile_copy_is_refused_and_an_older_policy_warns(
    variant_policy: Artifact, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy = tmp_path / "policy"
    shutil.copytree(variant_policy.path, copy)
    art = Artifact(path=copy, manifest=variant_policy.manifest)
    body = json.loads((copy / PROFILE_FILE).read_text(encoding="utf-8"))
    body["rewards"]["task"]["ang_vel_tracking"]["weight"] = 9.0
    (copy / PROFILE_FILE).write_text(json.dumps(body), encoding="utf-8")
    with pytest.raises(InputError, match=PROFILE_FILE):
        profile_of(art)
    # past the store's file check (gmpctl --no-verify), the recorded hash still refuses it
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("gmpctl.core.store.verification_enabled", lambda: False)
        with pytest.raises(InputError, match=f"{PROFILE_FILE}: its contents hash"):
            profile_of(art)
    # a policy written before the copy existed: the profile here, with a warning
    files = [f for f in art.manifest.files if f.path != PROFILE_FILE]
    older = Artifact(path=copy, manifest=art.manifest.model_copy(update={"files": files}))
    assert profile_of(older).rewards.task.ang_vel_tracking.weight == 2.5
    assert "trained under other settings of robot profile" in capsys.readouterr().err
