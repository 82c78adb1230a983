"""The command encoder ``f_psi(c_t, m_t) -> z_{t+1}`` and command-following generation.

The encoder is an ELU MLP (the paper's hidden sizes [256, 256, 256]) on the command
divided by :attr:`CommandConfig.scale` and the normalised feature frame; its output is the
latent fed to the frozen decoder. Its layers are laid out as rsl-rl's actor MLP, so the
trained actor's weights load into it unchanged.
"""

from __future__ import annotations

import torch
from torch import nn

from gmpctl.core.errors import InputError
from gmpctl.core.nn import mlp
from gmpctl.prior import MotionCVAE


class CommandEncoder(nn.Module):
    """``z = clip(f_psi(c / scale, m_norm))``, clipped as the environment clips actions."""

    def __init__(
        self,
        feature_dim: int,
        latent_dim: int,
        hidden: tuple[int, ...],
        command_scale: torch.Tensor,
        action_clip: float,
    ) -> None:
        super().__init__()
        self.feature_dim = feature_dim
        self.latent_dim = latent_dim
        self.net = mlp(3 + feature_dim, tuple(hidden), latent_dim)
        self.action_clip = float(action_clip)
        self.register_buffer("command_scale", command_scale.float().clone())

    def forward(self, command: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """Latent ``(B, latent)`` for commands ``(B, 3)`` (m/s, rad/s) and normalised
        frames ``(B, D)``."""
        scale = self.get_buffer("command_scale")
        out: torch.Tensor = self.net(torch.cat((command / scale, state), dim=-1))
        return out.clamp(-self.action_clip, self.action_clip)


@torch.no_grad()
def follow(
    decoder: MotionCVAE,
    encoder: CommandEncoder,
    mean: torch.Tensor,
    std: torch.Tensor,
    start: torch.Tensor,
    commands: torch.Tensor,
    *,
    noise: float = 0.0,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """``(B, T, D)`` raw features from raw start frames ``(B, D)`` following commands
    ``(B, T, 3)`` or ``(T, 3)``: frame ``t + 1`` is decoded from frame ``t`` with the
    latent ``f_psi(c_t, m_t) + noise * eps`` (``eps ~ N(0, I)`` drawn from ``generator``,
    a CPU generator; ``noise = 0`` is deterministic)."""
    if start.ndim != 2 or start.shape[1] != decoder.feature_dim:
        raise InputError(
            f"follow: start frames {tuple(start.shape)}; expected (B, {decoder.feature_dim})"
        )
    if commands.ndim == 2:
        commands = commands.expand(start.shape[0], *commands.shape)
    if commands.ndim != 3 or commands.shape[0] != start.shape[0] or commands.shape[2] != 3:
        raise InputError(f"follow: commands {tuple(commands.shape)}; expected (B, T, 3)")
    device = mean.device
    decoder.eval()
    encoder.eval()
    cur = ((start.to(device) - mean) / std).float()
    commands = commands.to(device).float()
    frames = commands.shape[1]
    out = torch.empty(start.shape[0], frames, decoder.feature_dim, device=device)
    out[:, 0] = cur
    for t in range(1, frames):
        z = encoder(commands[:, t - 1], cur)
        if noise > 0:
            eps = torch.randn(z.shape, generator=generator).to(device)
            z = (z + noise * eps).clamp(-encoder.action_clip, encoder.action_clip)
        cur = decoder.decode(z, cur)
        out[:, t] = cur
    return out * std.float() + mean.float()
