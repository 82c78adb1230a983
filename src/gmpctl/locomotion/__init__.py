"""Stage 4, `gmpctl train`: the MuJoCo locomotion task, its rewards, PPO training and
rollouts.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``Randomization``, ``TaskConfig``, ``read_extras``,
``record_rollout``, ``reference_markers``, ``roll_out``, ``TrainStageConfig``,
``run_train``, ``PPOSettings``, ``plot_tracking``, ``check_display``, ``run_viewer``.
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
    "TrainStageConfig": "stage",
    "run_train": "stage",
    "PPOSettings": "train",
    "plot_tracking": "tracking_plot",
    "check_display": "viewer",
    "run_viewer": "viewer",
}
__all__ = [
    "PPOSettings",
    "Randomization",
    "TaskConfig",
    "TrainStageConfig",
    "check_display",
    "plot_tracking",
    "read_extras",
    "record_rollout",
    "reference_markers",
    "roll_out",
    "run_train",
    "run_viewer",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.locomotion.config import Randomization, TaskConfig
    from gmpctl.locomotion.rollout import read_extras, record_rollout, reference_markers, roll_out
    from gmpctl.locomotion.stage import TrainStageConfig, run_train
    from gmpctl.locomotion.tracking_plot import plot_tracking
    from gmpctl.locomotion.train import PPOSettings
    from gmpctl.locomotion.viewer import check_display, run_viewer
