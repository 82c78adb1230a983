"""Training the command encoder with PPO (rsl-rl-lib's ``OnPolicyRunner``) on the
kinematic :class:`~gmpctl.command.env.LatentEnv`.

The actor is the encoder (an MLP on the ``policy`` observation group, Gaussian output
with a learned state-independent std for exploration); the critic sees the ``critic``
group. Training runs in chunks of ``checkpoint_every`` iterations; after each chunk a
checkpoint holds the runner's models and optimiser plus the environment's state and the
global torch RNG state, so ``--resume`` continues exactly where an interrupted run was.
rsl-rl prints its per-iteration report; it goes to ``rsl_rl.log`` in the run folder.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from pydantic import Field

from gmpctl.command.encoder import CommandEncoder
from gmpctl.command.env import LatentEnv
from gmpctl.core.checkpoint import resume_runner
from gmpctl.core.ppo import PPOBase, episode_buffers, rsl_rl_config
from gmpctl.core.runs import TENSORBOARD_DIR

CHECKPOINT = "checkpoint.pt"
LOG_FILE = "rsl_rl.log"

IterationCallback = Callable[[int, dict[str, float]], None]


class PPOConfig(PPOBase):
    """PPO settings of the encoder (recorded); the defaults are the ``quick`` preset's."""

    num_envs: int = Field(default=1024, ge=1, description="Parallel decoder rollouts.")
    iterations: int = Field(default=350, ge=1, description="PPO iterations.")
    hidden: tuple[int, ...] = Field(
        default=(256, 256, 256), min_length=1, description="Actor and critic hidden sizes (ELU)."
    )
    init_std: float = Field(default=1.0, gt=0, description="Initial exploration std of z.")
    epochs: int = Field(default=4, ge=1, description="Learning epochs per iteration.")
    mini_batches: int = Field(default=2, ge=1, description="Mini-batches per epoch.")
    entropy_coef: float = Field(default=0.0, ge=0, description="Entropy bonus.")
    checkpoint_every: int = Field(default=50, ge=1, description="Checkpoint every N iterations.")


def runner_config(config: PPOConfig) -> dict[str, Any]:
    """rsl-rl's train config (no observation normalisation: the features come normalised)."""
    return rsl_rl_config(config, obs_normalization=False)


def encoder_from_runner(runner: Any, env: LatentEnv, hidden: tuple[int, ...]) -> CommandEncoder:
    """The deterministic encoder (the actor's mean) as a :class:`CommandEncoder`."""
    encoder = CommandEncoder(
        env.model.feature_dim,
        env.num_actions,
        hidden,
        env.vel_scale.cpu(),
        env.reward_config.action_clip,
    )
    encoder.net.load_state_dict(runner.alg.get_policy().mlp.state_dict())
    return encoder.eval()


def train_ppo(
    env: LatentEnv,
    config: PPOConfig,
    *,
    seed: int,
    run_dir: Path,
    resume: bool,
    device: str = "cpu",
    on_iteration: IterationCallback | None = None,
) -> tuple[CommandEncoder, list[dict[str, float]], int]:
    """Train; returns the encoder, one record per chunk, and the iteration resumed from."""
    from rsl_rl.runners import OnPolicyRunner

    torch.manual_seed(seed)
    log = (run_dir / LOG_FILE).open("a", encoding="utf-8")
    with contextlib.redirect_stdout(log):
        runner = OnPolicyRunner(
            env, runner_config(config), log_dir=str(run_dir / TENSORBOARD_DIR), device=device
        )
        done, history = 0, []
        path = run_dir / CHECKPOINT
        if resume and path.is_file():
            infos = resume_runner(runner, path, device)
            env.load_state_dict(infos["env"])
            torch.set_rng_state(infos["rng"])
            done, history = int(infos["iterations"]), list(infos["history"])
        resumed_from = done
        while done < config.iterations:
            n = min(config.checkpoint_every, config.iterations - done)
            began = time.perf_counter()
            runner.current_learning_iteration = done
            runner.learn(n)
            done += n
            record = _record(runner, done, time.perf_counter() - began, n)
            history.append(record)
            runner.save(
                str(path),
                infos={
                    "env": env.state_dict(),
                    "rng": torch.get_rng_state(),
                    "iterations": done,
                    "history": history,
                },
            )
            if on_iteration is not None:
                on_iteration(done, record)
    log.close()
    return encoder_from_runner(runner, env, config.hidden), history, resumed_from


def _record(runner: Any, done: int, seconds: float, n: int) -> dict[str, float]:
    """Mean episode reward/length over rsl-rl's window and the step rate of the chunk."""
    length, rew = episode_buffers(runner.logger)
    steps = n * runner.env.num_envs * runner.cfg["num_steps_per_env"]
    return {
        "iteration": float(done),
        "episode_reward": float(sum(rew) / len(rew)) if rew else float("nan"),
        "episode_frames": float(sum(length) / len(length)) if length else float("nan"),
        "action_std": float(runner.alg.get_policy().output_std.detach().mean()),
        "steps_per_s": steps / seconds,
    }
