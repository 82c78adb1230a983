"""The posterior latents of real motion: what the encoder's latent should be where the
data already does what a command asks.

For every pair of consecutive training frames ``(m_t, m_{t+1})`` the prior's own encoder
gives the posterior mean ``mu(m_{t+1}, m_t)``: the latent that makes the decoder move as
the data did. The clip's stride-level velocity at ``t`` is the command that motion
follows. Pulling the command encoder's ``f_psi(c, m_t)`` towards ``mu`` on these pairs
(:attr:`~gmpctl.command.backprop.BackpropConfig.posterior_weight`) makes it reach a
command the way real motion at that speed does, not by any latent the decoder happens to
turn into the right velocity (a latent with more room, e.g. more free bits, has many).

A pair whose stride-level velocity lies outside the command ranges shows a motion no
command asks for (``backprop.posterior_range``). Clipped (``"clip"``, every encoder before
2026-12-23), it becomes a target at the nearest command: on all the data 34% of the pairs
are relabelled so, among them the runs at 1.9-2.5 m/s, which outnumber the walks at
1.3-1.5 m/s nearly three to one as targets of the 1.5 m/s command, and the turns faster
than 0.4 rad/s as targets of +-0.3. ``"drop"`` leaves out the pairs more than
:data:`POSTERIOR_RANGE_MARGIN` outside a range and clips the rest (a standing frame's
-0.03 m/s stays, as 0).

The data's own mix of speeds is uneven (on all the data 3% of the pairs walk near 1.5 m/s,
most stand or walk at 0.6-1.2). ``backprop.posterior_balance = "vx"`` draws the pairs
evenly over forward-command bins of :data:`POSTERIOR_BALANCE_BIN` m/s instead, so every
commanded speed is pulled towards its own real motion as hard as the common ones.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch

from gmpctl.core.commands import CommandConfig
from gmpctl.core.errors import InputError
from gmpctl.core.features import FeatureLayout, motion_to_features, stride_velocity
from gmpctl.core.motion import Motion
from gmpctl.prior import Prior

#: Half-width (s) of the window of the stride-level velocity (as the episode starts use).
COMMAND_HALF_WINDOW_S = 0.5

#: How pairs outside the command ranges are treated (module docstring).
PosteriorRange = Literal["clip", "drop"]

#: How the posterior term draws its pairs: uniformly, or evenly over forward-speed bins.
PosteriorBalance = Literal["none", "vx"]

#: Width (m/s) of the forward-command bins of ``posterior_balance = "vx"``.
POSTERIOR_BALANCE_BIN = 0.1

#: How far (m/s or rad/s, per component) outside a command range a pair's stride-level
#: velocity may lie and still be kept, clipped, under ``"drop"``: a standing clip's stride
#: velocity wanders by a few cm/s either side of 0.
POSTERIOR_RANGE_MARGIN = 0.1


@dataclass(frozen=True)
class PosteriorTargets:
    """Per real frame pair: the normalised current frame ``(N, D)``, the stride-level
    command ``(N, 3)`` (clipped to the command ranges) and the posterior mean ``(N, Z)``."""

    current: torch.Tensor
    command: torch.Tensor
    mu: torch.Tensor

    def __len__(self) -> int:
        return int(self.current.shape[0])

    @functools.cached_property
    def vx_balance_weights(self) -> torch.Tensor:
        """``(N,)`` sampling weights that give every forward-command bin of
        :data:`POSTERIOR_BALANCE_BIN` m/s the same total (each bin's pairs alike); computed
        once, not at every training step."""
        bins = torch.floor(self.command[:, 0] / POSTERIOR_BALANCE_BIN + 1e-6).long()
        _, index, counts = torch.unique(bins, return_inverse=True, return_counts=True)
        return 1.0 / counts[index].double()

    def draw(self, n: int, balance: PosteriorBalance, gen: torch.Generator) -> torch.Tensor:
        """``(n,)`` indices of the pairs of one step of the posterior term."""
        if balance == "vx":
            return torch.multinomial(self.vx_balance_weights, n, replacement=True, generator=gen)
        return torch.randint(0, len(self), (n,), generator=gen)


@torch.no_grad()
def posterior_targets(
    prior: Prior,
    motions: Sequence[Motion],
    commands: CommandConfig,
    out_of_range: PosteriorRange = "clip",
) -> PosteriorTargets:
    """The targets of the consecutive frame pairs of ``motions``: every pair with
    ``out_of_range="clip"``, the pairs within the command ranges (give or take
    :data:`POSTERIOR_RANGE_MARGIN`) with ``out_of_range="drop"``."""
    cur, cmd, nxt = [], [], []
    low, high = commands.low.numpy(), commands.high.numpy()
    for m in motions:
        if m.n_frames < 2:
            continue
        feats = motion_to_features(m)
        vel = stride_velocity(feats, FeatureLayout.of(m), COMMAND_HALF_WINDOW_S)[:-1]
        margin = POSTERIOR_RANGE_MARGIN if out_of_range == "drop" else np.inf
        keep = np.asarray(((vel >= low - margin) & (vel <= high + margin)).all(axis=1))
        cur.append(feats[:-1][keep])
        nxt.append(feats[1:][keep])
        cmd.append(np.clip(vel[keep], low, high))
    if not cur or not sum(len(c) for c in cur):
        raise InputError(
            "posterior targets: no clip has two frames within the command ranges "
            f"vx {commands.vx}, vy {commands.vy}, yaw {commands.yaw}"
        )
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
