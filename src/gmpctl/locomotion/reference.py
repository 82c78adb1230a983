"""The online reference motion: the frozen prior and command encoder stepping in lockstep
with the environments (batched torch, no loop over environments).

Every policy step the generator advances each environment's reference by one frame,
``m_{t+1} = f_phi(f_psi(c_t, m_t), m_t)`` (normalised features). How ``m_t`` is chosen
(:class:`~gmpctl.locomotion.config.TaskConfig.anchor`):

* ``drift`` (the default): the reference rolls out from its own previous output and is
  re-anchored to the robot's measured state (its feature frame) at resets and whenever
  the robot's joints are farther than ``reanchor_error`` from it. The reference stays a
  natural motion of its own (the prior sees its own kind of frames) and the robot has to
  follow it; only a robot that has fallen far behind gets a new start;
* ``interval``: as ``drift``, and also re-anchored every ``reanchor_every_s``;
* ``touchdown``: as ``drift``, and also re-anchored when a robot foot lands (after at
  least ``reanchor_min_air`` s off the floor) while the reference's foot on that side is
  in the air or has been down longer than ``reanchor_phase_tol``: the reference's phase
  follows the robot's steps, not its own clock;
* ``reset``: re-anchored at resets only;
* ``continuous``: re-anchored every step: the reference is always one step ahead of
  wherever the robot is, which pays about as well for standing as for walking.

With a *preview* (:meth:`ReferenceGenerator.set_horizon`, the task's ``gait_preview``)
the generator runs ``horizon`` frames ahead of the frame the robot follows: each step the
frame ``horizon`` steps out is generated under the current command, so the policy can see
the reference's next steps (when a foot will lift) before they come, as a gait clock's
phase shows them. Re-anchored references regenerate their whole preview.

The choice matters (README): under ``continuous`` every G1 variant stood; ``drift`` at
2 rad re-anchored often enough for the reference to inherit the robot's lean and lose its
gait, at 3 rad it keeps walking as in its data.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch

from gmpctl.command import CommandEncoder
from gmpctl.core.features import MIN_STD
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.locomotion.reference_warp import warp_steps
from gmpctl.prior import Prior

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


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
        self.horizon = 0
        self.ahead = torch.zeros(num_envs, 0, prior.layout.dim, device=device)
        """``(B, horizon, D)`` normalised frames 1..horizon steps after ``state``."""
        self.stale = torch.zeros(num_envs, dtype=torch.bool, device=device)
        """Environments whose preview must be regenerated (anchored since)."""
        self.contact_time = torch.zeros(num_envs, 2, device=device)
        """Touchdown anchor: seconds each reference foot has been in contact up to the
        current frame (:func:`track_reference_contacts`)."""
        self._held: tuple[torch.Tensor, torch.Tensor] | None = None
        """:meth:`hold`'s raw frame and its preview ``(horizon, D)``, generated once."""

    def set_horizon(self, frames: int) -> None:
        """Generate ``frames`` frames ahead of the followed one (0: no preview)."""
        self.horizon = int(frames)
        n, d = self.state.shape
        self.ahead = torch.zeros(n, self.horizon, d, device=self.state.device)
        self.stale[:] = True
        self._held = None

    def preview_raw(self, k: int) -> torch.Tensor:
        """``(B, D)`` raw features of the frames ``k`` (1..horizon) steps after the current."""
        if not 1 <= k <= self.horizon:
            raise ValueError(f"preview {k} outside 1..{self.horizon}")
        return self.denormalise(self.ahead[:, k - 1])

    def normalise(self, raw: torch.Tensor) -> torch.Tensor:
        """Raw features -> the prior's normalised features; features constant in the
        training motion are set to their constant (a measured robot frame is slightly off
        it: the base keypoint's velocity a few mm/s off zero was tens of stds, and the prior's
        next frame from it was 3.2 rad away from the robot's joints)."""
        z = (raw - self.mean) / self.std
        return torch.where(self.constant, torch.zeros_like(z), z)

    def raw(self) -> torch.Tensor:
        """``(B, D)`` raw features of the current reference frames."""
        return self.denormalise(self.state)

    def denormalise(self, z: torch.Tensor) -> torch.Tensor:
        """Normalised frames ``z (..., D)`` -> raw features."""
        return z * self.std + self.mean

    def anchor(self, ids: torch.Tensor, raw: torch.Tensor) -> None:
        """Set the reference of environments ``ids`` to the raw frames ``raw``."""
        if ids.numel():
            self.state[ids] = self.normalise(raw.float())
            self.stale[ids] = True

    @torch.no_grad()
    def hold(self, ids: torch.Tensor, raw: torch.Tensor) -> None:
        """Set the reference of environments ``ids`` to the one raw frame ``raw (D,)`` with
        the preview the prior generates from it under a zero command, as :meth:`anchor`
        and the next :meth:`advance_some` under a zero command would, but generated once
        per frame and copied: the standing environments of ``stand_reference`` are held
        at the same frame every step, and regenerating their preview each step cost 4x
        the reference's time per step (``benchmarks/reference_hold.py``)."""
        if not ids.numel():
            return
        z = self.normalise(raw[None].float())
        key = raw.detach().clone()
        if self._held is None or not torch.equal(self._held[0], key):
            ahead, cur, zero = [], z, torch.zeros(1, 3, device=z.device)
            for _ in range(self.horizon):
                cur = self._next(zero, cur)
                ahead.append(cur)
            preview = torch.cat(ahead) if ahead else z.new_zeros(0, z.shape[1])
            self._held = (key, preview)
        self.state[ids] = z
        self.ahead[ids] = self._held[1]
        self.stale[ids] = False

    def _next(self, command: torch.Tensor, cur: torch.Tensor) -> torch.Tensor:
        return self.model.decode(self.encoder(command, cur), cur)

    @torch.no_grad()
    def advance_some(self, ids: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """Step only the references ``ids`` under ``command (n, 3)``; their new frames."""
        if self.horizon == 0:
            nxt = self._next(command, self.state[ids])
            self.state[ids] = nxt
            return nxt
        stale = self.stale[ids]
        if stale.any():
            sid, cur = ids[stale], self.state[ids[stale]]
            for k in range(self.horizon):
                cur = self._next(command[stale], cur)
                self.ahead[sid, k] = cur
            self.stale[sid] = False
        ahead = self.ahead[ids]
        nxt = ahead[:, 0]
        last = self._next(command, ahead[:, -1])
        self.ahead[ids] = torch.cat((ahead[:, 1:], last[:, None]), dim=1)
        self.state[ids] = nxt
        return nxt

    @torch.no_grad()
    def advance_by(self, ids: torch.Tensor, steps: torch.Tensor, command: torch.Tensor) -> None:
        """Move the references ``ids`` (with fresh previews) ``steps (n,)`` frames on
        through their preview under ``command (n, 3)``: 0 holds the current frame, 1 is
        :meth:`advance_some`, ``k <= horizon`` skips to the frame ``k`` ahead; the preview
        is extended by as many frames (``task.reference_warp``)."""
        for k in steps.unique().tolist():
            sel, cmd = ids[steps == k], command[steps == k]
            if k == 0 or not sel.numel():
                continue
            ahead, cur, new = self.ahead[sel], self.ahead[sel, -1], []
            for _ in range(int(k)):
                cur = self._next(cmd, cur)
                new.append(cur)
            ahead = torch.cat((ahead, torch.stack(new, dim=1)), dim=1)
            self.state[sel] = ahead[:, int(k) - 1]
            self.ahead[sel] = ahead[:, int(k) :]

    @torch.no_grad()
    def advance(self, command: torch.Tensor) -> torch.Tensor:
        """Step every reference one frame under ``command (B, 3)``; the new normalised frames."""
        if self.horizon == 0:
            self.state = self._next(command, self.state)
            return self.state
        return self.advance_some(torch.arange(self.state.shape[0]), command)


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


def stand_frame(env: LocomotionEnv) -> torch.Tensor:
    """``(D,)`` raw features of the robot standing at rest in its default pose (the scene's
    keyframe, as resets start it, without their joint noise): the frame
    ``TaskConfig.stand_reference`` anchors standing environments to."""
    import mujoco

    from gmpctl.locomotion.frames import body_points, robot_features

    assert env.reference is not None
    model = env.scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = env.init_qpos
    mujoco.mj_kinematics(model, data)
    xpos = torch.from_numpy(data.xpos[env.key_bodies]).float()
    xmat = torch.from_numpy(data.xmat[env.key_bodies]).float().view(-1, 3, 3)
    keypoints = body_points(xpos, xmat, env.key_local)[None]
    qpos = torch.from_numpy(env.init_qpos).float()
    rest = torch.zeros(1, 3)
    return robot_features(
        env.reference.layout,
        qpos[None, env.bq : env.bq + 3],
        qpos[None, env.bq + 3 : env.bq + 7],
        rest,
        rest,
        qpos[None, env.q_adr],
        keypoints,
        torch.zeros_like(keypoints),
    )[0]


def anchor_standing(env: LocomotionEnv, ids: torch.Tensor) -> None:
    """With ``TaskConfig.stand_reference``: anchor the environments of ``ids`` whose command
    is a stand command to the standing frame (:func:`stand_frame`)."""
    if not env.config.stand_reference or env.reference is None or env.stand_frame is None:
        return
    still = ids[~env._moving()[ids]]
    env.reference.hold(still, env.stand_frame)


def advance_reference(
    env: LocomotionEnv, dones: torch.Tensor, kv: torch.Tensor, log: dict[str, torch.Tensor]
) -> None:
    """Re-anchor the live environments' reference as ``env.config.anchor`` says, then
    advance it one frame (``kv``: the keypoint velocities; environments just reset were
    anchored and advanced by the reset). Logs the drift and interval anchors' rate."""
    reference = env.reference
    assert reference is not None
    live = (~dones).nonzero().flatten()
    anchor = env.config.anchor
    if anchor in ("drift", "interval", "touchdown"):
        raw = reference.raw()[live]
        q_ref = raw[:, reference.layout.slices["q"]]
        far = (env.dof_pos[live] - q_ref).norm(dim=1) > env.config.reanchor_error
        if anchor == "interval":
            every = max(1, round(env.config.reanchor_every_s / env.dt))
            far |= env.episode_length_buf[live] % every == 0
        elif anchor == "touchdown":  # in phase: the reference's foot landed just before
            contact = env.gait_targets(raw)[0]
            held = contact & (reference.contact_time[live] <= env.config.reanchor_phase_tol)
            out_of_phase = (env.touchdown[live] & ~held).any(dim=1)
            log["/reference/touchdown_anchor_rate"] = out_of_phase.float().mean()
            far |= out_of_phase
        log["/reference/reanchor_rate"] = far.float().mean()
        live_far = live[far]
        reference.anchor(live_far, env.features(kv)[live_far])
    elif anchor == "continuous":
        reference.anchor(live, env.features(kv)[live])
    anchor_standing(env, live)
    if env.config.reference_warp:
        steps = warp_steps(env, live, reference.stale[live])
        moved = live[steps != 1]
        reference.advance_by(moved, steps[steps != 1], env.command[moved])
        live_normal = live[steps == 1]
        env.ref_next[live_normal] = reference.advance_some(live_normal, env.command[live_normal])
        env.ref_next[moved] = reference.state[moved]
        log["/reference/warp_hold_rate"] = (steps == 0).float().mean()
        log["/reference/warp_skip_rate"] = (steps > 1).float().mean()
    else:
        env.ref_next[live] = reference.advance_some(live, env.command[live])
    if anchor != "touchdown" and env.gait_phase is None:
        return
    contacts = env.gait_targets(reference.raw()[live])[0]  # of the new current frames
    if anchor == "touchdown":
        track_reference_contacts(env, live, far, contacts)
    if env.gait_phase is not None:
        contact = contacts[:, 0]
        if env.gait_phase.smooth:
            preview = left_preview(env)
            preview = None if preview is None else preview[live]
            env.gait_phase.update(live, contact, preview, env.config.gait_preview)
        else:
            env.gait_phase.update(live, contact)


def track_reference_contacts(
    env: LocomotionEnv,
    ids: torch.Tensor,
    anchored: torch.Tensor | None = None,
    contact: torch.Tensor | None = None,
) -> None:
    """Touchdown anchor: advance the reference's per-foot contact time of environments
    ``ids`` to their new current frame (whose contacts ``contact (n, 2)`` are computed
    where not given), restarted where ``anchored (n,)`` (all, if None: resets) since the
    reference's feet then start from the robot's."""
    reference = env.reference
    assert reference is not None
    if contact is None:
        contact = env.gait_targets(reference.raw()[ids])[0]
    held = reference.contact_time[ids]
    held = held * 0.0 if anchored is None else held * ~anchored[:, None]
    reference.contact_time[ids] = (held + env.dt) * contact


def left_preview(env: LocomotionEnv) -> torch.Tensor | None:
    """``(B, K)`` the reference's left-foot contacts at the gait preview's frames (None
    without a preview): what :class:`~gmpctl.locomotion.gait.GaitPhase` bounds its
    expected phase lengths by."""
    assert env.reference is not None
    frames = env.config.gait_preview
    if not frames:
        return None
    left = [env.gait_targets(env.reference.preview_raw(k), ahead=k)[0][:, 0] for k in frames]
    return torch.stack(left, dim=1)
