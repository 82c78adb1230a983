"""The PPO settings every rsl-rl-trained part of gmpctl shares (the command encoder's
``--method ppo`` and the locomotion policy), and the one builder of rsl-rl's train config
from them. Each user subclasses :class:`PPOBase` with its own defaults."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class PPOBase(BaseModel):
    """PPO and network settings (recorded in the artifact)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    num_envs: int = Field(default=256, ge=1, description="Parallel environments (per rank).")
    steps_per_env: int = Field(default=24, ge=1, description="Steps per env per iteration.")
    hidden: tuple[int, ...] = Field(
        default=(512, 256, 128), min_length=1, description="Actor and critic hidden sizes (ELU)."
    )
    init_std: float = Field(default=1.0, gt=0, description="Initial action std.")
    learning_rate: float = Field(default=1e-3, gt=0, description="Adam learning rate (adaptive).")
    desired_kl: float = Field(default=0.01, gt=0, description="Target KL of the adaptive LR.")
    entropy_coef: float = Field(default=0.01, ge=0, description="Entropy bonus.")
    gamma: float = Field(default=0.99, gt=0, le=1, description="Discount.")
    lam: float = Field(default=0.95, gt=0, le=1, description="GAE lambda.")
    epochs: int = Field(default=5, ge=1, description="Learning epochs per iteration.")
    mini_batches: int = Field(default=4, ge=1, description="Mini-batches per epoch.")
    checkpoint_every: int = Field(default=25, ge=1, description="Checkpoint every N iterations.")


def rsl_rl_config(config: PPOBase, *, obs_normalization: bool) -> dict[str, Any]:
    """rsl-rl's train config for ``OnPolicyRunner``: actor on the ``policy`` observation
    group, critic on ``critic``; checkpoints are gmpctl's (rsl-rl's own saving is off)."""
    hidden = list(config.hidden)
    network = {"class_name": "MLPModel", "hidden_dims": hidden, "activation": "elu"}
    return {
        "num_steps_per_env": config.steps_per_env,
        "save_interval": 10**9,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "logger": "tensorboard",
        "algorithm": {
            "class_name": "PPO",
            "learning_rate": config.learning_rate,
            "schedule": "adaptive",
            "desired_kl": config.desired_kl,
            "num_learning_epochs": config.epochs,
            "num_mini_batches": config.mini_batches,
            "clip_param": 0.2,
            "gamma": config.gamma,
            "lam": config.lam,
            "entropy_coef": config.entropy_coef,
            "value_loss_coef": 1.0,
            "max_grad_norm": 1.0,
        },
        "actor": {
            **network,
            "obs_normalization": obs_normalization,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": config.init_std},
        },
        "critic": {**network, "obs_normalization": obs_normalization},
    }


def episode_buffers(logger: Any) -> tuple[list[float], list[float]]:
    """The last finished episodes' lengths (steps) and returns from rsl-rl's logger:
    ``lenbuffer``/``rewbuffer`` in rsl-rl-lib 5, ``length_buffer`` and the
    ``Training/mean_reward`` step buffer in 6; none for amp-rsl-rl's runner."""
    if logger is None:
        return [], []
    if hasattr(logger, "lenbuffer"):
        return list(logger.lenbuffer), list(logger.rewbuffer)
    lengths = list(getattr(logger, "length_buffer", []))
    rewards = list(getattr(logger, "step_buffers", {}).get("Training/mean_reward", []))
    return lengths, rewards
