"""The online reference motion: the frozen prior and command encoder stepping in lockstep
with the environments (batched torch, no loop over environments).

Every policy step the generator advances each environment's reference by one frame,
``m_{t+1} = f_phi(f_psi(c_t, m_t), m_t)`` (normalised features). How ``m_t`` is chosen
(:class:`~gmpctl.locomotion.config.TaskConfig.anchor`):

* ``reset``: the reference rolls out from its own previous output, and at a reset is
  re-anchored to the robot's measured state (its feature frame). The reference then stays
  a natural motion of its own (the prior only ever sees its own kind of frames), at the
  cost of drifting away from a robot that lags behind it;
* ``continuous`` (the default): re-anchored to the robot's measured state every step: the
  reference is always one natural step ahead of where the robot is, but the prior is fed
  simulated frames, outside the data it was trained on.

The choice matters: in 30-minute G1 runs (README) ``continuous`` reached 15 s episodes
after about 2.2 M steps, ``reset`` 10.7 s after 3.8 M, so ``continuous`` is the default.
"""

from __future__ import annotations

from typing import Any

import torch

from gmpctl.command import CommandEncoder
from gmpctl.core.features import MIN_STD
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.prior import Prior


class ReferenceGenerator:
    """Per-environment reference frames of a prior + encoder."""

    def __init__(self, prior: Prior, encoder: CommandEncoder, num_envs: int, device: str) -> None:
        self.model = prior.model.to(device).eval()
        self.encoder = encoder.to(device).eval()
        self.mean, self.std = prior.mean.float().to(device), prior.std.float().to(device)
        self.layout = prior.layout
        self.state = torch.zeros(num_envs, prior.layout.dim, device=device)
        self.constant = self.std <= MIN_STD * (1 + 1e-6)
        """Features constant in the training motion (the base keypoint's own position and
        velocity relative to the base): their std is floored at ``MIN_STD``, so a robot's
        measured value a few mm/s off the constant would be tens of stds out of the data."""

    def normalise(self, raw: torch.Tensor) -> torch.Tensor:
        """Raw features -> the prior's normalised features; features constant in the
        training motion are set to their constant (a measured robot frame is slightly off
        it: the base keypoint's velocity a few mm/s off zero was tens of stds, and the prior's
        next frame from it was 3.2 rad away from the robot's joints)."""
        z = (raw - self.mean) / self.std
        return torch.where(self.constant, torch.zeros_like(z), z)

    def raw(self) -> torch.Tensor:
        """``(B, D)`` raw features of the current reference frames."""
        return self.state * self.std + self.mean

    def anchor(self, ids: torch.Tensor, raw: torch.Tensor) -> None:
        """Set the reference of environments ``ids`` to the raw frames ``raw``."""
        if ids.numel():
            self.state[ids] = self.normalise(raw.float())

    @torch.no_grad()
    def advance_some(self, ids: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """Step only the references ``ids`` under ``command (n, 3)``; their new frames."""
        cur = self.state[ids]
        nxt = self.model.decode(self.encoder(command, cur), cur)
        self.state[ids] = nxt
        return nxt

    @torch.no_grad()
    def advance(self, command: torch.Tensor) -> torch.Tensor:
        """Step every reference one frame under ``command (B, 3)``; the new normalised frames."""
        z = self.encoder(command, self.state)
        self.state = self.model.decode(z, self.state)
        return self.state


def reference_from_artifact(
    store: object, art: object, num_envs: int, device: str = "cpu"
) -> ReferenceGenerator:
    """The generator of a ``command`` artifact (its prior and encoder)."""
    from gmpctl.command import load_command

    model = load_command(store, art, device)  # type: ignore[arg-type]
    return ReferenceGenerator(model.prior, model.encoder, num_envs, device)


def check_reference(layout: Any, profile: RobotProfile) -> None:
    """The reference must describe this robot at this control rate."""
    from gmpctl.core.errors import InputError

    rate = 1.0 / (profile.physics.timestep * profile.physics.decimation)
    if tuple(layout.joint_names) != tuple(profile.joints.active):
        raise InputError(
            f"the reference motion's joints ({len(layout.joint_names)}, profile "
            f"{layout.profile or '?'!r}) are not robot {profile.name!r}'s active joints "
            f"({len(profile.joints.active)}) in its order"
        )
    if abs(float(layout.fps) - rate) > 1e-6:
        raise InputError(
            f"the reference motion runs at {layout.fps:g} fps; robot {profile.name!r} is "
            f"controlled at {rate:g} Hz (physics.timestep x decimation)"
        )
