"""Stage 4, `gmpctl train`: the MuJoCo locomotion task, its rewards, PPO training and
rollouts.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``Randomization``, ``TaskConfig``, ``read_extras``,
``record_rollout``, ``reference_markers``, ``roll_out``, ``eval_env``, ``load_policy``,
``TrainStageConfig``, ``run_train``, ``PPOSettings``, ``settings_of``, ``profile_of``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "Randomization": "config",
    "TaskConfig": "config",
    "read_extras": "rollout",
    "record_rollout": "rollout",
    "reference_markers": "rollout",
    "roll_out": "rollout",
    "eval_env": "rollout",
    "load_policy": "stage",
    "TrainStageConfig": "stage",
    "run_train": "stage",
    "PPOSettings": "train",
    "settings_of": "stage",
    "profile_of": "policy_profile",
}
__all__ = [
    "PPOSettings",
    "Randomization",
    "TaskConfig",
    "TrainStageConfig",
    "eval_env",
    "load_policy",
    "profile_of",
    "read_extras",
    "record_rollout",
    "reference_markers",
    "roll_out",
    "run_train",
    "settings_of",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.locomotion.config import Randomization, TaskConfig
    from gmpctl.locomotion.policy_profile import profile_of
    from gmpctl.locomotion.rollout import (
        eval_env,
        read_extras,
        record_rollout,
        reference_markers,
        roll_out,
    )
    from gmpctl.locomotion.stage import TrainStageConfig, load_policy, run_train, settings_of
    from gmpctl.locomotion.train import PPOSettings
