"""The conditional VAE of the generative motion prior.

Encoder ``f_theta(m_{t+1}, m_t) -> (mu, log sigma)`` of a Gaussian latent ``z``; decoder
``f_phi(z, m_t) -> m_hat_{t+1}``. Both are MLPs with ELU activations. Features are
normalised (:class:`gmpctl.core.features.Normalisation`) before they enter the model.
"""

from __future__ import annotations

import torch
from pydantic import BaseModel, ConfigDict, Field
from torch import nn

from gmpctl.core.nn import mlp


class ModelConfig(BaseModel):
    """Sizes of the CVAE (the paper's: latent 32, hidden [256, 256], ELU)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    latent_dim: int = Field(default=32, ge=1, description="Dimension of the latent z.")
    hidden: tuple[int, ...] = Field(
        default=(256, 256), min_length=1, description="Hidden layer sizes of both MLPs (ELU)."
    )


class MotionCVAE(nn.Module):
    """Encoder and decoder over normalised ``D``-dimensional motion features."""

    def __init__(self, feature_dim: int, config: ModelConfig) -> None:
        super().__init__()
        self.feature_dim = feature_dim
        self.latent_dim = config.latent_dim
        self.encoder = mlp(2 * feature_dim, config.hidden, 2 * config.latent_dim)
        self.decoder = mlp(config.latent_dim + feature_dim, config.hidden, feature_dim)

    def encode(self, nxt: torch.Tensor, cur: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mu, log_sigma)``, each ``(B, latent)``, of ``q(z | m_{t+1}, m_t)``."""
        out = self.encoder(torch.cat((nxt, cur), dim=-1))
        mu, log_sigma = out.chunk(2, dim=-1)
        return mu, log_sigma

    def decode(self, z: torch.Tensor, cur: torch.Tensor) -> torch.Tensor:
        """Predicted next frame ``(B, D)`` from latent ``z`` and the current frame."""
        result: torch.Tensor = self.decoder(torch.cat((z, cur), dim=-1))
        return result

    def forward(
        self, nxt: torch.Tensor, cur: torch.Tensor, noise: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Reparameterised pass: ``(prediction, mu, log_sigma)``; ``noise ~ N(0, I)``."""
        mu, log_sigma = self.encode(nxt, cur)
        z = mu + noise * log_sigma.exp()
        return self.decode(z, cur), mu, log_sigma
