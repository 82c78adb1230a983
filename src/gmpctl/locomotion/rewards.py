"""The task's reward terms (profile ``rewards``), each ``(B,)`` and weighted: tracking,
regularisation (scaled by the penalty curriculum), gait and guidance."""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from gmpctl.locomotion import gait
from gmpctl.locomotion.curriculum import gate_share
from gmpctl.locomotion.frames import into_heading, yaw

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv

#: The penalties the penalty curriculum scales: the regularisation terms and the gait's
#: timing penalty (unscaled, at -10 per out-of-phase event, it was 11% of a from-scratch
#: run's positive reward and clipped 9% of its steps to zero at 2.5 M steps: README).
PENALTIES = (
    "lin_vel_z",
    "ang_vel_xy",
    "orientation",
    "torques",
    "dof_vel",
    "dof_acc",
    "action_rate",
    "action_smoothness",
    "dof_deviation",
    "self_collision",
    "feet_force",
    "flight",
    "feet_bounce",
    "feet_slip",
    "gait_timing",
)

#: The imitation terms the task's ``imitation_gate`` scales by the tracking kernel.
IMITATION = ("joint_pos", "keypoint_pos", "gait_contact", "gait_foot_height")
#: The gait terms among them, left out of the gate by ``imitation_gate_gait = false``.
GAIT_TERMS = ("gait_contact", "gait_foot_height")


def reward_terms(env: LocomotionEnv) -> dict[str, torch.Tensor]:
    """Every reward term ``(B,)``, weighted (profile ``rewards``)."""
    heading = yaw(env.base_quat)
    contact = env.contact | env.last_contact  # legged_gym's contact filter
    terms = _task_terms(env, heading) | _regularization_terms(env, contact)
    ref = env.reference.raw() if env.reference is not None else None
    if env.gait_source is not None:
        g = env.profile.rewards.gait
        ref_contact, ref_height = env.gait_targets(ref)
        terms["gait_contact"] = g.contact_match.weight * gait.contact_match(contact, ref_contact)
        terms["gait_foot_height"] = g.foot_height.weight * gait.foot_height_kernel(
            env.foot_heights(), ref_height, float(g.foot_height.sigma or 1.0)
        )
        if g.timing.weight != 0.0:
            terms["gait_timing"] = g.timing.weight * gait.timing_mismatch(
                contact, env.last_filtered_contact, ref_contact, env.seen_contact
            )
    scale = env.penalty_scale()
    if scale != 1.0:
        for key in PENALTIES:
            if key in terms:  # the raw-contact terms are left out at weight 0
                terms[key] = terms[key] * scale
    if env.reference is not None and ref is not None:
        terms |= _guidance_terms(env, ref, heading)
    if env.config.imitation_gate is not None:
        lin_error, yaw_error = env._lin_error, env._yaw_error
        if env.config.imitation_gate_tau is not None:  # errors of the averaged velocity
            diff = env.gate_velocity - env.command
            lin_error, yaw_error = (diff[:, :2] ** 2).sum(dim=1), diff[:, 2] ** 2
        gate = torch.exp(-lin_error / env.config.imitation_gate)
        if env.config.imitation_gate_yaw is not None:
            gate = gate * torch.exp(-yaw_error / env.config.imitation_gate_yaw)
        share = gate_share(env)
        if share < 1.0:
            gate = 1.0 - share + share * gate
        env._gate = gate
        gated = (
            IMITATION
            if env.config.imitation_gate_gait
            else tuple(k for k in IMITATION if k not in GAIT_TERMS)
        )
        for key in gated:
            if key in terms:
                terms[key] = terms[key] * gate
    return terms


def heading_velocity(env: LocomotionEnv) -> torch.Tensor:
    """``(B, 3)`` the base's (vx, vy) in the heading frame and its yaw rate: the command's
    components."""
    v_h = into_heading(env.lin_vel_w, yaw(env.base_quat))
    return torch.cat((v_h[:, :2], env.ang_vel_w[:, 2:3]), dim=1)


def tracking_log(env: LocomotionEnv) -> dict[str, torch.Tensor]:
    """The step's tracking figures for the training log: the mean linear-velocity error
    (m/s, heading-frame xy) and yaw-rate error (rad/s, absolute) against the command,
    and, with ``imitation_gate``, the mean share of the imitation terms the gate paid."""
    diff = heading_velocity(env) - env.command
    log = {
        "/tracking/lin_vel_error": diff[:, :2].norm(dim=1).mean(),
        "/tracking/yaw_rate_error": diff[:, 2].abs().mean(),
    }
    gate = getattr(env, "_gate", None)
    if gate is not None:
        log["/tracking/imitation_gate"] = gate.mean()
    return log


def average_velocity(env: LocomotionEnv) -> None:
    """Advance ``env.gate_velocity``, the moving average of :func:`heading_velocity` that
    ``imitation_gate_tau`` sets (once per policy step, before the rewards)."""
    tau = env.config.imitation_gate_tau
    if tau is not None:
        rate = min(env.dt / tau, 1.0)
        env.gate_velocity += rate * (heading_velocity(env) - env.gate_velocity)


def _task_terms(env: LocomotionEnv, heading: torch.Tensor) -> dict[str, torch.Tensor]:
    """Velocity tracking (the yaw rate's averaged with ``yaw_tracking_averaged``); also
    leaves the linear kernel on ``env._lin_kernel`` (the command curriculum reads it) and
    the instantaneous squared errors on ``env._lin_error`` and ``env._yaw_error`` (the
    imitation gate reads them)."""
    task = env.profile.rewards.task
    v_h = into_heading(env.lin_vel_w, heading)
    err_lin = ((v_h[:, :2] - env.command[:, :2]) ** 2).sum(dim=1)
    err_yaw = (env.ang_vel_w[:, 2] - env.command[:, 2]) ** 2
    env._lin_kernel = torch.exp(-err_lin / float(task.lin_vel_tracking.sigma or 1.0))
    env._lin_error, env._yaw_error = err_lin, err_yaw
    if env.config.yaw_tracking_averaged:  # the stride's mean turn, not its swing
        err_yaw = (env.gate_velocity[:, 2] - env.command[:, 2]) ** 2
    return {
        "lin_vel_tracking": task.lin_vel_tracking.weight * env._lin_kernel,
        "ang_vel_tracking": task.ang_vel_tracking.weight
        * torch.exp(-err_yaw / float(task.ang_vel_tracking.sigma or 1.0)),
    }


def _regularization_terms(env: LocomotionEnv, contact: torch.Tensor) -> dict[str, torch.Tensor]:
    """The paper's regularisation terms, air time and support (``contact``: filtered)."""
    rw = env.profile.rewards
    reg = rw.regularization
    # a touchdown: on the floor now (filtered), not at the last step, after a real contact
    # since the reset. (``air_time > 0`` alone also held for every stance step, whose air
    # time is this step's dt: harmless while the term had no negative part.)
    if rw.feet_air_time_unfiltered:  # every break counts, a one-step bounce too
        first_contact = env.contact & ~env.last_contact
    else:
        first_contact = contact & ~env.last_filtered_contact
    first_contact = first_contact & env.seen_contact & (env.air_time > 0)
    moving = env._moving()
    air_time = env.air_time
    if rw.feet_air_time_cap is not None:
        air_time = air_time.clamp(max=rw.feet_air_time_cap)
    gain = air_time - rw.feet_air_time_target
    if not rw.feet_air_time_negative:
        gain = gain.clamp(min=0.0)
    air = (gain * first_contact).sum(dim=1) * moving
    on_floor = contact.sum(dim=1)
    support = torch.where(moving, on_floor == 1, on_floor == 2).float()
    terms = {
        "lin_vel_z": reg.lin_vel_z.weight * env.lin_vel_w[:, 2] ** 2,
        "ang_vel_xy": reg.ang_vel_xy.weight * (env.ang_vel_b[:, :2] ** 2).sum(dim=1),
        "orientation": reg.orientation.weight * (env.gravity_b[:, :2] ** 2).sum(dim=1),
        "torques": reg.torques.weight * (env.torques**2).sum(dim=1),
        "dof_vel": reg.dof_vel.weight * (env.dof_vel**2).sum(dim=1),
        "dof_acc": reg.dof_acc.weight
        * (((env.dof_vel - env.last_dof_vel) / env.dt) ** 2).sum(dim=1),
        "action_rate": reg.action_rate.weight * ((env.actions - env.last_actions) ** 2).sum(dim=1),
        "action_smoothness": reg.action_smoothness.weight
        * ((env.actions - 2 * env.last_actions + env.last_last_actions) ** 2).sum(dim=1),
        "dof_deviation": reg.dof_deviation.weight * ((env.dof_pos - env.q_default) ** 2).sum(dim=1),
        "feet_air_time": reg.feet_air_time.weight * air,
        "no_fly": reg.no_fly.weight * support,
        "self_collision": reg.self_collision.weight * env.self_contacts,
        "feet_force": reg.feet_force.weight * _excess_force(env)
        if reg.feet_force.weight  # off in the shipped profile: no work per step
        else torch.zeros(env.num_envs),
    } | _bounce_terms(env)
    if reg.single_stance.weight:  # off in the shipped profile
        terms["single_stance"] = reg.single_stance.weight * _single_stance(env, contact, moving)
    return terms


def _bounce_terms(env: LocomotionEnv) -> dict[str, torch.Tensor]:
    """Flight, slips and bounces on the raw contacts (profile weights 0: the terms are left
    out). Flight: neither foot on the floor, both seen on it since the reset. A slip: a
    foot on the floor moving horizontally (its keypoint since the last policy step). A
    bounce: a raw touchdown after at most ``rewards.feet_bounce_air`` s off the floor."""
    rw = env.profile.rewards
    reg = rw.regularization
    terms: dict[str, torch.Tensor] = {}
    if reg.flight.weight:
        flight = (~env.contact & env.seen_contact).all(dim=1)
        terms["flight"] = reg.flight.weight * flight.float()
    if reg.feet_slip.weight:
        feet = list(env.foot_key)
        v = (env.keypoints[:, feet, :2] - env.prev_keypoints[:, feet, :2]) / env.dt
        terms["feet_slip"] = reg.feet_slip.weight * ((v**2).sum(dim=-1) * env.contact).sum(dim=1)
    if reg.feet_bounce.weight:
        off = env.raw_air_time
        bounce = env.contact & ~env.last_contact & (off > 0) & (off <= rw.feet_bounce_air + 1e-6)
        terms["feet_bounce"] = reg.feet_bounce.weight * bounce.sum(dim=1).float()
    return terms


def _single_stance(env: LocomotionEnv, contact: torch.Tensor, moving: torch.Tensor) -> torch.Tensor:
    """``(B,)`` while ``moving`` with exactly one foot on the floor (``contact``: filtered),
    the shorter of the feet's times in their current phase, s, capped at
    ``rewards.feet_air_time_cap``; 0 otherwise."""
    stance = (env.contact_time + env.dt) * contact  # on the floor through this step
    phase = torch.where(contact, stance, env.air_time).min(dim=1).values
    cap = env.profile.rewards.feet_air_time_cap
    if cap is not None:
        phase = phase.clamp(max=cap)
    return phase * ((contact.sum(dim=1) == 1) & moving)


def _excess_force(env: LocomotionEnv) -> torch.Tensor:
    """``(B,)`` sum over the feet of their net contact force above
    ``rewards.feet_force_limit`` body weights of the (nominal) model, N."""
    limit = env.profile.rewards.feet_force_limit * env.scene.body_weight
    return (env.foot_force.norm(dim=-1) - limit).clamp(min=0.0).sum(dim=1)


def _guidance_terms(
    env: LocomotionEnv, ref: torch.Tensor, heading: torch.Tensor
) -> dict[str, torch.Tensor]:
    """GMP's r_dof and r_keypos against the reference frame ``ref`` (raw features)."""
    guid = env.profile.rewards.guidance
    s = env.reference.layout.slices if env.reference is not None else {}
    terms: dict[str, torch.Tensor] = {}
    if env.config.r_dof:
        err = env.dof_pos - ref[:, s["q"]]
        if guid.joint_scale:  # per-joint factors (profile rewards.guidance.joint_scale)
            err = err * env.guidance_scale
        terms["joint_pos"] = guid.joint_pos.weight * torch.exp(
            -err.norm(dim=1) / float(guid.joint_pos.sigma or 1.0)
        )
    if env.config.r_keypos:
        p = into_heading(env.keypoints - env.base_pos[:, None], heading).flatten(1)
        terms["keypoint_pos"] = guid.keypoint_pos.weight * torch.exp(
            -(p - ref[:, s["p_key"]]).norm(dim=1) / float(guid.keypoint_pos.sigma or 1.0)
        )
    return terms


def update_contacts(env: LocomotionEnv) -> None:
    """The feet's contact bookkeeping after a step's rewards: the filtered contact (now or
    at the last step, legged_gym's), the feet seen on the floor since the reset, the air
    time, reset by a contact (a raw one with ``rewards.feet_air_time_unfiltered``), and the
    time each foot has been off the floor on its raw contacts (``raw_air_time``) and on the
    floor on its filtered ones (``contact_time``), and the feet that touched down this step
    after at least ``reanchor_min_air`` s in the air (``touchdown``: filtered contacts)."""
    filtered = env.contact | env.last_contact
    # a touchdown after at least the touchdown anchor's air time (reference.advance_reference)
    landed = filtered & ~env.last_filtered_contact & env.seen_contact
    env.touchdown = landed & (env.air_time >= env.config.reanchor_min_air)
    env.seen_contact |= filtered
    env.air_time *= ~(env.contact if env.profile.rewards.feet_air_time_unfiltered else filtered)
    env.raw_air_time = (env.raw_air_time + env.dt) * ~env.contact  # off since the last contact
    env.contact_time = (env.contact_time + env.dt) * filtered  # on the floor (filtered)
    env.last_contact = env.contact
    env.last_filtered_contact = filtered
