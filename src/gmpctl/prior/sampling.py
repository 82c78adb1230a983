"""Auto-regressive generation from a trained prior, batched over rollouts.

Each step samples ``z ~ N(0, temperature^2 I)``, decodes ``m_hat_{t+1} = f_phi(z, m_t)``
and feeds it back. Features are raw (physical units) outside and normalised inside.
"""

from __future__ import annotations

import torch

from gmpctl.core.errors import InputError
from gmpctl.prior.model import MotionCVAE


@torch.no_grad()
def generate(
    model: MotionCVAE,
    mean: torch.Tensor,
    std: torch.Tensor,
    start: torch.Tensor,
    n_frames: int,
    *,
    temperature: float = 1.0,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """``(B, n_frames, D)`` raw features whose frame 0 is ``start (B, D)`` (raw).

    ``generator`` (a CPU generator) draws the latent noise; rollouts are independent.
    """
    if start.ndim != 2 or start.shape[1] != model.feature_dim:
        raise InputError(
            f"generate: start frames {tuple(start.shape)}; expected (B, {model.feature_dim})"
        )
    if n_frames < 1 or temperature < 0:
        raise InputError(
            f"generate: n_frames {n_frames}, temperature {temperature}; expected >= 1 and >= 0"
        )
    model.eval()
    device = mean.device
    cur = ((start.to(device) - mean) / std).float()
    out = torch.empty(start.shape[0], n_frames, model.feature_dim, device=device)
    out[:, 0] = cur
    for t in range(1, n_frames):
        noise = torch.randn(start.shape[0], model.latent_dim, generator=generator)
        cur = model.decode(noise.to(device) * temperature, cur)
        out[:, t] = cur
    return out * std.float() + mean.float()
