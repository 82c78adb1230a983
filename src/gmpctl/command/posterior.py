"""The posterior latents of real motion: what the encoder's latent should be where the
data already does what a command asks.

For every pair of consecutive training frames ``(m_t, m_{t+1})`` the prior's own encoder
gives the posterior mean ``mu(m_{t+1}, m_t)``: the latent that makes the decoder move as
the data did. The clip's stride-level velocity at ``t`` is the command that motion
follows. Pulling the command encoder's ``f_psi(c, m_t)`` towards ``mu`` on these pairs
(:attr:`~gmpctl.command.backprop.BackpropConfig.posterior_weight`) makes it reach a
command the way real motion at that speed does, not by any latent the decoder happens to
turn into the right velocity (a latent with more room, e.g. more free bits, has many).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from gmpctl.core.commands import CommandConfig
from gmpctl.core.features import FeatureLayout, motion_to_features, stride_velocity
from gmpctl.core.motion import Motion
from gmpctl.prior import Prior

#: Half-width (s) of the window of the stride-level velocity (as the episode starts use).
COMMAND_HALF_WINDOW_S = 0.5


@dataclass(frozen=True)
class PosteriorTargets:
    """Per real frame pair: the normalised current frame ``(N, D)``, the stride-level
    command ``(N, 3)`` (clipped to the command ranges) and the posterior mean ``(N, Z)``."""

    current: torch.Tensor
    command: torch.Tensor
    mu: torch.Tensor

    def __len__(self) -> int:
        return int(self.current.shape[0])


@torch.no_grad()
def posterior_targets(
    prior: Prior, motions: Sequence[Motion], commands: CommandConfig
) -> PosteriorTargets:
    """The targets of every consecutive frame pair of ``motions``."""
    cur, cmd, nxt = [], [], []
    low, high = commands.low.numpy(), commands.high.numpy()
    for m in motions:
        if m.n_frames < 2:
            continue
        feats = motion_to_features(m)
        vel = stride_velocity(feats, FeatureLayout.of(m), COMMAND_HALF_WINDOW_S)
        cur.append(feats[:-1])
        nxt.append(feats[1:])
        cmd.append(np.clip(vel[:-1], low, high))
    if not cur:
        raise ValueError("posterior targets: no clip has two frames")
    mean, std = prior.mean.float().cpu(), prior.std.float().cpu()
    norm = lambda a: (torch.from_numpy(np.concatenate(a)).float() - mean) / std  # noqa: E731
    current, following = norm(cur), norm(nxt)
    model = prior.model.cpu().eval()
    mu = torch.cat(
        [
            model.encode(following[i : i + 4096], current[i : i + 4096])[0]
            for i in range(0, len(current), 4096)
        ]
    )
    return PosteriorTargets(current, torch.from_numpy(np.concatenate(cmd)).float(), mu)
