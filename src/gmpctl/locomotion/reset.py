"""Restarting environments: the default pose (with joint noise and a random heading) or a
frame of the retargeted motion, fresh commands and randomisation, the reference anchored
to the new state."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import torch

from gmpctl.core.commands import sample_commands, sample_intervals
from gmpctl.locomotion.reference import anchor_standing, track_reference_contacts
from gmpctl.locomotion.rewards import heading_velocity

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


def reset(env: LocomotionEnv, ids: torch.Tensor) -> None:
    """Restart environments ``ids``: default pose (joint noise, random heading),
    fresh commands and randomisation, reference anchored to the new state."""
    n = int(ids.numel())
    if n == 0:
        return
    ids_np = ids.numpy()
    env._randomize(ids_np)
    qpos = np.tile(env.init_qpos, (n, 1))
    qpos[:, env.q_adr] += env.rng.uniform(-0.05, 0.05, (n, len(env.q_adr)))
    heading = env.rng.uniform(-math.pi, math.pi, n)
    qpos[:, env.bq + 3] = np.cos(heading / 2)
    qpos[:, env.bq + 6] = np.sin(heading / 2)
    qvel = np.zeros((n, env.backend.qvel().shape[1]))
    from_motion = np.zeros(n, dtype=bool)
    if env.starts is not None:
        from_motion = env.rng.random(n) < env.config.start_from_motion
    k = int(from_motion.sum())
    start_feats = start_cmd = None
    if k:
        assert env.starts is not None
        h, quat, joints, lin, ang, jvel, start_feats, start_cmd = env.starts.sample(
            env.rng, k, heading[from_motion]
        )
        rows = np.flatnonzero(from_motion)
        qpos[rows, env.bq + 2] = h
        qpos[rows, env.bq + 3 : env.bq + 7] = quat
        qpos[np.ix_(rows, env.q_adr)] = joints
        qvel[rows, env.bv : env.bv + 3] = lin
        qvel[rows, env.bv + 3 : env.bv + 6] = ang
        qvel[np.ix_(rows, env.v_adr)] = jvel
    env.backend.reset(ids_np, qpos, qvel)
    env._read()
    actions = (env.actions, env.last_actions, env.last_last_actions, env.filtered_actions)
    for buf in (*actions, env.last_dof_vel):
        buf[ids] = 0.0
    env.air_time[ids], env.raw_air_time[ids] = 0.0, 0.0
    env.contact_time[ids], env.warp_held[ids] = 0.0, 0
    env.gate_velocity[ids] = heading_velocity(env)[ids]  # the start state's own velocity
    env.last_contact[ids] = env.contact[ids]
    env.last_filtered_contact[ids] = env.contact[ids]
    env.seen_contact[ids] = False
    env.episode_length_buf[ids] = 0
    env.lin_kernel_sum[ids] = 0.0
    env.prev_keypoints[ids] = env.keypoints[ids]
    cc = env.commands_now()
    env.command[ids] = sample_commands(cc, n, env.generator)
    motion_ids = torch.from_numpy(from_motion)
    if start_cmd is not None:
        env.command[ids[motion_ids]] = torch.from_numpy(start_cmd).float()
    env.to_resample[ids] = sample_intervals(cc, n, 1 / env.dt, env.generator)
    env.to_push[ids] = env._push_intervals(n)
    if env.reference is not None:
        _anchor_reference(env, ids, motion_ids, start_feats)


def _anchor_reference(
    env: LocomotionEnv, ids: torch.Tensor, motion_ids: torch.Tensor, start_feats: np.ndarray | None
) -> None:
    """Anchor the reset environments' reference to their new state (the motion frame
    for those started from the motion; the standing frame under stand commands with
    ``stand_reference``) and advance it one frame."""
    assert env.reference is not None
    feats = env.features()[ids]
    if start_feats is not None:
        feats[motion_ids] = torch.from_numpy(start_feats).float()
    env.reference.anchor(ids, feats)
    anchor_standing(env, ids)
    env.ref_next[ids] = env.reference.advance_some(ids, env.command[ids])
    if env.gait_phase is not None:
        env.gait_phase.reset(ids, env.gait_targets(env.reference.raw()[ids])[0][:, 0])
    if env.config.anchor == "touchdown":
        track_reference_contacts(env, ids)
