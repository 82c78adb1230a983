"""Training the command encoder by back-propagating through short decoder rollouts.

The differentiable alternative to PPO (``--method backprop``): the decoder is frozen but
differentiable, so the tracking error of the generated velocity can be minimised
directly. A persistent batch of rollouts (the same :class:`~gmpctl.command.env.LatentEnv`
as PPO uses, so the commands, resampling and resets are identical) advances ``horizon``
frames per optimiser step with ``z = f_psi(c, m) + noise``; the loss is the negative of
the environment's reward terms, with the tracking kernels replaced by their quadratic
errors (``err / sigma``) so that gradients do not vanish far from the target, plus a
quadratic penalty for leaving the training range. Between steps the states are detached
(truncated back-propagation through time) and finished rollouts reset.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.command.encoder import CommandEncoder
from gmpctl.command.env import LatentEnv
from gmpctl.command.posterior import PosteriorBalance, PosteriorRange, PosteriorTargets
from gmpctl.core.checkpoint import load_checkpoint

CHECKPOINT = "checkpoint.pt"

IterationCallback = Callable[[int, dict[str, float]], None]


class BackpropConfig(BaseModel):
    """Settings of the differentiable method (recorded); defaults are ``quick``'s."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    num_envs: int = Field(default=256, ge=1, description="Parallel decoder rollouts.")
    horizon: int = Field(default=50, ge=1, description="Frames back-propagated per step.")
    iterations: int = Field(default=600, ge=1, description="Optimiser steps.")
    hidden: tuple[int, ...] = Field(
        default=(256, 256, 256), min_length=1, description="Encoder hidden sizes (ELU)."
    )
    learning_rate: float = Field(default=5e-4, gt=0, description="Adam learning rate.")
    noise: float = Field(default=0.2, ge=0, description="Std of latent noise added in training.")
    grad_clip: float = Field(default=1.0, gt=0, description="Gradient norm clip.")
    range_weight: float = Field(default=10.0, ge=0, description="Weight of the range penalty.")
    checkpoint_every: int = Field(default=100, ge=1, description="Checkpoint every N steps.")
    posterior_weight: float = Field(
        default=0.0,
        ge=0,
        description="Weight of the posterior term (gmpctl.command.posterior): on a batch of "
        "real frame pairs per step, mean((f_psi(c, m_t) - mu(m_{t+1}, m_t))^2), c the clip's "
        "stride-level velocity, mu the prior's posterior mean: the command is reached the way "
        "real motion at that speed moves (0: off).",
    )
    posterior_batch: int = Field(default=256, ge=1, description="Real pairs per step.")
    posterior_range: PosteriorRange = Field(
        default="clip",
        description="Real pairs whose stride-level velocity lies outside the command ranges: "
        "'clip' labels them with the nearest command (a 2.4 m/s run becomes a 1.5 m/s "
        "command), 'drop' leaves out those more than POSTERIOR_RANGE_MARGIN outside and clips "
        "the rest (gmpctl.command.posterior).",
    )
    posterior_balance: PosteriorBalance = Field(
        default="none",
        description="How the posterior term draws its real pairs: 'none' uniformly over "
        "the pairs (the data's own mix of speeds: on all the data 3% of the pairs lie near "
        "1.5 m/s), 'vx' evenly over forward-command bins of POSTERIOR_BALANCE_BIN m/s, each "
        "bin's pairs uniformly (gmpctl.command.posterior).",
    )


def _loss(env: LatentEnv, z: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    rc = env.reward_config
    err_xy = ((env.velocity[:, :2] - env.command[:, :2]) ** 2).sum(dim=-1)
    err_yaw = (env.velocity[:, 2] - env.command[:, 2]) ** 2
    g = env.state[:, env.index.guarded]
    beyond = torch.relu(env.guard_lo - g) + torch.relu(g - env.guard_hi)
    terms = {
        "lin": rc.w_lin * err_xy / rc.sigma_lin,
        "yaw": rc.w_yaw * err_yaw / rc.sigma_yaw,
        "latent": rc.w_latent * (z**2).mean(dim=-1),
        "range": (beyond**2).sum(dim=-1),
    }
    return terms["lin"] + terms["yaw"] + terms["latent"], terms


def train_backprop(
    env: LatentEnv,
    config: BackpropConfig,
    *,
    seed: int,
    run_dir: Path,
    resume: bool,
    on_iteration: IterationCallback | None = None,
    targets: PosteriorTargets | None = None,
) -> tuple[CommandEncoder, list[dict[str, float]], int]:
    """Train; returns the encoder, one record per checkpoint, and the step resumed from
    (``targets``: the real pairs of the posterior term, needed when its weight is set)."""
    if config.posterior_weight > 0 and targets is None:
        raise ValueError("posterior_weight > 0 needs the posterior targets")
    torch.manual_seed(seed)
    encoder = CommandEncoder(
        env.model.feature_dim,
        env.num_actions,
        config.hidden,
        env.vel_scale.cpu(),
        env.reward_config.action_clip,
    ).to(env.device)
    optimiser = torch.optim.Adam(encoder.parameters(), lr=config.learning_rate)
    noise_gen = torch.Generator().manual_seed(seed + 101)
    done, history = 0, []
    path = run_dir / CHECKPOINT
    if resume and path.is_file():
        saved = load_checkpoint(path, str(env.device))
        encoder.load_state_dict(saved["encoder"])
        optimiser.load_state_dict(saved["optimiser"])
        env.load_state_dict(saved["env"])
        noise_gen.set_state(saved["noise"])
        done, history = int(saved["iterations"]), list(saved["history"])
    resumed_from = done
    sums: dict[str, float] = {}
    began = time.perf_counter()
    encoder.train()
    while done < config.iterations:
        _step(env, encoder, optimiser, config, noise_gen, sums, targets)
        done += 1
        if done % config.checkpoint_every == 0 or done == config.iterations:
            steps = config.checkpoint_every * config.horizon
            record = {
                "iteration": float(done),
                **{f"loss_{k}": v / steps for k, v in sums.items()},
                "steps_per_s": steps * env.num_envs / (time.perf_counter() - began),
            }
            history.append(record)
            sums, began = {}, time.perf_counter()
            _save(path, encoder, optimiser, env, noise_gen, done, history)
            if on_iteration is not None:
                on_iteration(done, record)
    return encoder.eval(), history, resumed_from


def _step(
    env: LatentEnv,
    encoder: CommandEncoder,
    optimiser: torch.optim.Optimizer,
    config: BackpropConfig,
    noise_gen: torch.Generator,
    sums: dict[str, float],
    targets: PosteriorTargets | None,
) -> None:
    """One optimiser step: unroll ``horizon`` frames (plus the posterior term), update,
    reset the finished rollouts."""
    env.state, env.velocity = env.state.detach(), env.velocity.detach()
    total = _unroll(env, encoder, config, noise_gen, sums)
    if targets is not None and config.posterior_weight > 0:
        total = total + config.horizon * _posterior_loss(encoder, targets, config, noise_gen, sums)
    optimiser.zero_grad()
    (total / config.horizon).backward()
    torch.nn.utils.clip_grad_norm_(encoder.parameters(), config.grad_clip)
    optimiser.step()
    with torch.no_grad():
        finished = (env.episode_length_buf >= env.max_episode_length) | env.out_of_range()
        env.state = torch.nan_to_num(env.state.detach())
        env.reset_envs(finished.nonzero().flatten())


def _unroll(
    env: LatentEnv,
    encoder: CommandEncoder,
    config: BackpropConfig,
    noise_gen: torch.Generator,
    sums: dict[str, float],
) -> torch.Tensor:
    """Roll the prior ``config.horizon`` steps under the encoder's noisy latents; the summed
    loss (differentiable through the frozen prior); ``sums`` gathers each term's mean."""
    total = torch.zeros((), device=env.device)
    for _ in range(config.horizon):
        eps = torch.randn(env.num_envs, env.num_actions, generator=noise_gen)
        z = encoder(env.command, env.state) + config.noise * eps.to(env.device)
        env.advance(z)
        loss, terms = _loss(env, z)
        total = total + loss.mean() + config.range_weight * terms["range"].mean()
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + float(v.detach().mean())
        env._resample()
        env.episode_length_buf += 1
    return total


def _posterior_loss(
    encoder: CommandEncoder,
    targets: PosteriorTargets,
    config: BackpropConfig,
    gen: torch.Generator,
    sums: dict[str, float],
) -> torch.Tensor:
    """The weighted posterior term on a random batch of real pairs (``sums["posterior"]``
    gathers its unweighted mean once per frame of the step, as the rollout terms do)."""
    pick = targets.draw(config.posterior_batch, config.posterior_balance, gen)
    device = next(encoder.parameters()).device
    z = encoder(targets.command[pick].to(device), targets.current[pick].to(device))
    gap = ((z - targets.mu[pick].to(device)) ** 2).mean()
    sums["posterior"] = sums.get("posterior", 0.0) + float(gap.detach()) * config.horizon
    return config.posterior_weight * gap


def _save(
    path: Path,
    encoder: CommandEncoder,
    optimiser: torch.optim.Optimizer,
    env: LatentEnv,
    noise_gen: torch.Generator,
    done: int,
    history: list[dict[str, float]],
) -> None:
    """The resumable checkpoint of a backprop run."""
    torch.save(
        {
            "encoder": encoder.state_dict(),
            "optimiser": optimiser.state_dict(),
            "env": env.state_dict(),
            "noise": noise_gen.get_state(),
            "iterations": done,
            "history": history,
        },
        path,
    )
