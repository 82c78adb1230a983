"""The task's observations: the ``policy`` group (noisy, as a robot measures) and the
``critic`` group (clean, with privileged state), and their layout (:class:`ObsLayout`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import torch
from tensordict import TensorDict

from gmpctl.locomotion import gait
from gmpctl.locomotion.amp import amp_observation
from gmpctl.locomotion.frames import quat_rotate_inverse
from gmpctl.locomotion.reference import left_preview

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv

#: Observation scales (legged_gym's) and noise amplitudes (uniform, before scaling).
ANG_VEL_SCALE, DOF_VEL_SCALE, LIN_VEL_SCALE = 0.25, 0.05, 2.0
NOISE = {"ang_vel": 0.2, "gravity": 0.05, "dof_pos": 0.01, "dof_vel": 1.5}


@dataclass(frozen=True)
class ObsLayout:
    """Names and sizes of the observation blocks, in order, per group."""

    policy: tuple[tuple[str, int], ...]
    critic: tuple[tuple[str, int], ...]

    def to_dict(self) -> dict[str, list[list[Any]]]:
        return {"policy": [list(b) for b in self.policy], "critic": [list(b) for b in self.critic]}


def obs_layout(env: LocomotionEnv) -> ObsLayout:

    j = env.num_actions
    policy: list[tuple[str, int]] = [
        ("base_ang_vel", 3),
        ("projected_gravity", 3),
        ("command", 3),
        ("dof_pos", j),
        ("dof_vel", j),
        ("last_action", j),
    ]
    if env.reference is not None:
        policy.append(("reference_next", env.reference.layout.dim))
    if env.gait_source is not None:
        policy.append(("gait", 4))
    if env.gait_source == "clock" or env.gait_phase is not None:
        policy.append(("clock_phase", 2))
    if env.config.gait_preview:
        policy.append(("gait_preview", 4 * len(env.config.gait_preview)))
    critic = [
        *policy,
        ("base_lin_vel", 3),
        ("base_height", 1),
        ("foot_contact", 2),
        ("friction", 1),
        ("added_mass", 1),
    ]
    return ObsLayout(tuple(policy), tuple(critic))


def gait_preview(env: LocomotionEnv) -> torch.Tensor:
    """``(B, 4 K)`` the gait source's contacts and sole heights (scaled) at each of the
    task's ``gait_preview`` frames ahead of the current target, left then right."""
    out = []
    for k in env.config.gait_preview:
        raw = env.reference.preview_raw(k) if env.reference is not None else None
        contact, height = env.gait_targets(raw, ahead=k)
        out += [contact.float(), height / gait.CLOCK_SWING_HEIGHT]
    return torch.cat(out, dim=1)


def reference_phase(env: LocomotionEnv) -> torch.Tensor:
    """``(B,)`` the GMP reference's gait phase (:class:`~gmpctl.locomotion.gait.GaitPhase`),
    bounded by the left foot's contacts in the gait preview when there is one."""
    assert env.gait_phase is not None and env.reference is not None
    if env.gait_phase.smooth:  # integrated once per step (reference.advance_reference)
        return env.gait_phase.phase()
    return env.gait_phase.phase(left_preview(env), env.config.gait_preview)


def _gait_block(env: LocomotionEnv) -> torch.Tensor:
    """The gait source's next contacts and sole heights (scaled), then its phase (sin,
    cos) where the policy observes one: the clock's, or the reference's (gait_phase)."""
    raw = env.reference.raw() if env.reference is not None else None
    contact, height = env.gait_targets(raw)
    block = [contact.float(), height / gait.CLOCK_SWING_HEIGHT]
    phase = None
    if env.gait_source == "clock":
        phase = gait.clock_phase((env.episode_length_buf + 1).float() * env.dt)
    elif env.gait_phase is not None:
        phase = reference_phase(env)
    if phase is not None:
        angle = 2 * math.pi * phase
        block.append(torch.stack((torch.sin(angle), torch.cos(angle)), dim=1))
    return torch.cat(block, dim=1)


def observe(env: LocomotionEnv) -> TensorDict:
    """The ``policy`` and ``critic`` groups of the current state."""
    clean = [
        env.ang_vel_b * ANG_VEL_SCALE,
        env.gravity_b,
        env.command / env.cmd_scale,
        env.dof_pos - env.q_default,
        env.dof_vel * DOF_VEL_SCALE,
        env.actions,
    ]
    noisy = list(clean)
    k = env.config.randomization.obs_noise
    if k > 0:
        scales = (
            NOISE["ang_vel"] * ANG_VEL_SCALE,
            NOISE["gravity"],
            0.0,
            NOISE["dof_pos"],
            NOISE["dof_vel"] * DOF_VEL_SCALE,
            0.0,
        )
        for i, s in enumerate(scales):
            if s:
                u = torch.rand(clean[i].shape, generator=env.generator) * 2 - 1
                noisy[i] = clean[i] + k * s * u
    if env.reference is not None:
        clean.append(env.ref_next)
        noisy.append(env.ref_next)
    if env.gait_source is not None:
        clean.append(_gait_block(env))
        noisy.append(clean[-1])
    if env.config.gait_preview:
        clean.append(gait_preview(env))
        noisy.append(clean[-1])
    lin_vel_b = quat_rotate_inverse(env.base_quat, env.lin_vel_w)
    privileged = [
        lin_vel_b * LIN_VEL_SCALE,
        env.base_pos[:, 2:3],
        env.contact.float(),
        env.friction[:, None],
        env.added_mass[:, None],
    ]
    groups = {
        "policy": torch.cat(noisy, dim=-1),
        "critic": torch.cat(clean + privileged, dim=-1),
    }
    if env.config.guidance == "amp":
        groups["amp"] = amp_observation(env.dof_pos, env.dof_vel, lin_vel_b, env.ang_vel_b)
    return TensorDict(groups, batch_size=[env.num_envs])
