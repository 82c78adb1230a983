"""The kinematic environment of the command encoder: the frozen prior's decoder itself.

State: the current normalised feature frame ``m_t`` of each rollout, its command, and a
running (exponential) average of the generated base velocity. Action: the latent ``z``.
Step: ``m_{t+1} = f_phi(z, m_t)``. Everything is batched torch; there is no Python loop
over rollouts. The class implements rsl-rl's :class:`rsl_rl.env.VecEnv` (observations
are a TensorDict with the groups ``policy`` (command, ``m_t``) and ``critic`` (the same
plus the averaged velocity)).

Reward, per step (:class:`RewardConfig`):

* ``lin``: ``w_lin * exp(-|v_avg_xy - c_xy|^2 / sigma_lin)``, the averaged heading-frame
  base velocity against the commanded one (the per-frame pelvis velocity swings within
  each stride, so the stride-level average is what a command can ask for);
* ``yaw``: ``w_yaw * exp(-(w_avg_z - c_yaw)^2 / sigma_yaw)``;
* ``latent``: ``-w_latent * mean(z^2)``: keeps ``z`` where the prior ``N(0, I)`` puts its
  mass, so the decoder stays on the motion it was trained on;
* ``out_of_range``: ``-w_out`` once, when the generated frame leaves the training data's
  range (base height, roll, pitch beyond ``range_margin`` training standard deviations),
  which also ends the rollout (terminated, not timed out).

Commands are redrawn at random times within the episode (:mod:`gmpctl.core.commands`),
so rollouts start, stop, speed up and turn.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from pydantic import BaseModel, ConfigDict, Field
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from gmpctl.core.commands import CommandConfig, sample_commands, sample_intervals
from gmpctl.core.features import FeatureLayout
from gmpctl.prior import MotionCVAE


class RewardConfig(BaseModel):
    """Weights and kernel widths of the encoder's reward (recorded)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    w_lin: float = Field(default=1.0, ge=0, description="Linear-velocity tracking weight.")
    sigma_lin: float = Field(default=0.1, gt=0, description="Kernel width, (m/s)^2.")
    w_yaw: float = Field(default=0.5, ge=0, description="Yaw-rate tracking weight.")
    sigma_yaw: float = Field(default=0.05, gt=0, description="Kernel width, (rad/s)^2.")
    w_latent: float = Field(default=0.05, ge=0, description="Weight of the mean(z^2) penalty.")
    w_out: float = Field(default=2.0, ge=0, description="Penalty when leaving the data range.")
    average_s: float = Field(
        default=0.5, gt=0, description="Time constant of the base-velocity average, s."
    )
    range_margin: float = Field(
        default=4.0, gt=0, description="Training stds beyond the data range that end a rollout."
    )
    action_clip: float = Field(default=4.0, gt=0, description="Latent components clipped to +-.")


@dataclass(frozen=True)
class VelocityIndex:
    """Feature indices of the heading-frame base velocity ``(vx, vy, yaw rate)``."""

    vx: int
    vy: int
    yaw: int
    guarded: slice

    @classmethod
    def of(cls, layout: FeatureLayout) -> VelocityIndex:
        """Indices in ``layout``; the guarded block is height, roll and pitch."""
        s = layout.slices
        vx, vy, yaw = layout.command_index
        return cls(vx, vy, yaw, slice(s["height"].start, s["roll_pitch"].stop))

    def velocity(self, raw: torch.Tensor) -> torch.Tensor:
        """``(..., 3)`` (vx, vy, yaw rate) of raw frames ``(..., D)``."""
        return raw[..., [self.vx, self.vy, self.yaw]]


class LatentEnv(VecEnv):
    """Batched rollouts of the frozen decoder driven by latent actions."""

    def __init__(
        self,
        model: MotionCVAE,
        mean: torch.Tensor,
        std: torch.Tensor,
        start_pool: torch.Tensor,
        layout: FeatureLayout,
        *,
        num_envs: int,
        episode_frames: int,
        commands: CommandConfig,
        reward: RewardConfig,
        seed: int,
        device: str = "cpu",
    ) -> None:
        self.model = model.to(device).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.mean, self.std = mean.float().to(device), std.float().to(device)
        self.pool = ((start_pool.float().to(device) - self.mean) / self.std).contiguous()
        self.layout = layout
        self.index = VelocityIndex.of(layout)
        self.num_envs = num_envs
        self.num_actions = model.latent_dim
        self.max_episode_length = episode_frames
        self.device = device
        self.command_config = commands
        self.reward_config = reward
        self.cfg: dict[str, Any] = {
            "commands": commands.model_dump(mode="json"),
            "reward": reward.model_dump(mode="json"),
            "episode_frames": episode_frames,
        }
        self.fps = layout.fps
        self.alpha = min(1.0, 1.0 / (reward.average_s * layout.fps))
        self.generator = torch.Generator().manual_seed(seed)
        raw = self.pool * self.std + self.mean
        lo, hi = raw.min(dim=0).values, raw.max(dim=0).values
        g = self.index.guarded
        self.guard_lo = ((lo[g] - self.mean[g]) / self.std[g]) - reward.range_margin
        self.guard_hi = ((hi[g] - self.mean[g]) / self.std[g]) + reward.range_margin
        self.vel_scale = commands.scale.to(device)
        self.state = torch.zeros(num_envs, model.feature_dim, device=device)
        self.velocity = torch.zeros(num_envs, 3, device=device)
        self.command = torch.zeros(num_envs, 3, device=device)
        self.to_resample = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.reset_envs(torch.arange(num_envs, device=device))

    # ------------------------------------------------------------------ state

    def raw(self, state: torch.Tensor | None = None) -> torch.Tensor:
        """Raw (physical-unit) features of ``state`` (default: the current frames)."""
        return (self.state if state is None else state) * self.std + self.mean

    def reset_envs(self, ids: torch.Tensor) -> None:
        """Restart rollouts ``ids`` from random training frames with fresh commands."""
        n = int(ids.numel())
        if n == 0:
            return
        pick = torch.randint(0, self.pool.shape[0], (n,), generator=self.generator)
        self.state[ids] = self.pool[pick.to(self.device)]
        self.velocity[ids] = self.index.velocity(self.raw(self.state[ids]))
        self.command[ids] = sample_commands(self.command_config, n, self.generator).to(self.device)
        self.to_resample[ids] = sample_intervals(
            self.command_config, n, self.fps, self.generator
        ).to(self.device)
        self.episode_length_buf[ids] = 0

    def _resample(self) -> None:
        self.to_resample -= 1
        due = (self.to_resample <= 0).nonzero().flatten()
        n = int(due.numel())
        if n:
            self.command[due] = sample_commands(self.command_config, n, self.generator).to(
                self.device
            )
            self.to_resample[due] = sample_intervals(
                self.command_config, n, self.fps, self.generator
            ).to(self.device)

    # ------------------------------------------------------------ observations

    def observations(self) -> TensorDict:
        """Groups ``policy`` (command / scale, m_t) and ``critic`` (+ averaged velocity)."""
        cmd = self.command / self.vel_scale
        vel = self.velocity / self.vel_scale
        return TensorDict(
            {
                "policy": torch.cat((cmd, self.state), dim=-1),
                "critic": torch.cat((cmd, vel, self.state), dim=-1),
            },
            batch_size=[self.num_envs],
            device=self.device,
        )

    def get_observations(self) -> TensorDict:
        """rsl-rl's :meth:`VecEnv.get_observations`."""
        return self.observations()

    # ------------------------------------------------------------------ step

    def advance(self, z: torch.Tensor) -> torch.Tensor:
        """Decode the next frames from latents ``z (B, latent)`` (clipped); update the
        averaged velocity; return the new normalised frames."""
        z = z.clamp(-self.reward_config.action_clip, self.reward_config.action_clip)
        self.state = self.model.decode(z.to(self.device), self.state)
        vel = self.index.velocity(self.raw())
        self.velocity = self.velocity + self.alpha * (vel - self.velocity)
        return self.state

    def rewards(self, z: torch.Tensor) -> dict[str, torch.Tensor]:
        """Reward terms ``(B,)`` of the current state for action ``z``."""
        rc = self.reward_config
        err_xy = ((self.velocity[:, :2] - self.command[:, :2]) ** 2).sum(dim=-1)
        err_yaw = (self.velocity[:, 2] - self.command[:, 2]) ** 2
        return {
            "lin": rc.w_lin * torch.exp(-err_xy / rc.sigma_lin),
            "yaw": rc.w_yaw * torch.exp(-err_yaw / rc.sigma_yaw),
            "latent": -rc.w_latent * (z.clamp(-rc.action_clip, rc.action_clip) ** 2).mean(dim=-1),
        }

    def out_of_range(self) -> torch.Tensor:
        """``(B,)`` rollouts whose frame left the training range (or is not finite)."""
        g = self.state[:, self.index.guarded]
        bad = (g < self.guard_lo) | (g > self.guard_hi)
        return bad.any(dim=-1) | ~torch.isfinite(self.state).all(dim=-1)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """rsl-rl's :meth:`VecEnv.step`: decode, reward, reset finished rollouts."""
        self.advance(actions)
        terms = self.rewards(actions)
        failed = self.out_of_range()
        reward = sum(terms.values(), torch.zeros(self.num_envs, device=self.device))
        reward = torch.where(failed, reward - self.reward_config.w_out, reward)
        self.episode_length_buf += 1
        timed_out = (self.episode_length_buf >= self.max_episode_length) & ~failed
        dones = failed | timed_out
        err = (self.velocity - self.command).abs()
        log = {f"/reward/{k}": v.mean() for k, v in terms.items()}
        log.update(
            {
                "/tracking/vx_abs_err": err[:, 0].mean(),
                "/tracking/vy_abs_err": err[:, 1].mean(),
                "/tracking/yaw_abs_err": err[:, 2].mean(),
                "/episode/out_of_range": failed.float().mean(),
            }
        )
        self.state = torch.where(failed[:, None], torch.nan_to_num(self.state), self.state)
        self.reset_envs(dones.nonzero().flatten())
        self._resample()
        extras = {"time_outs": timed_out, "log": log}
        return self.observations(), reward, dones, extras

    # ------------------------------------------------------------- checkpoints

    def state_dict(self) -> dict[str, Any]:
        """Everything that decides future steps (for an exact resume)."""
        return {
            "state": self.state.clone(),
            "velocity": self.velocity.clone(),
            "command": self.command.clone(),
            "to_resample": self.to_resample.clone(),
            "episode_length_buf": self.episode_length_buf.clone(),
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, saved: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        for key in ("state", "velocity", "command", "to_resample", "episode_length_buf"):
            setattr(self, key, saved[key].to(self.device))
        self.generator.set_state(saved["generator"])
