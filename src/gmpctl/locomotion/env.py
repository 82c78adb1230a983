"""The locomotion task: the profile's robot in MuJoCo, many environments stepped together,
rewarded for following velocity commands and, with GMP guidance, the reference motion
the frozen prior generates online.

Control: the policy acts at ``1 / (timestep * decimation)`` Hz (G1: 0.005 s x 4 = 50 Hz,
the rate of the motion data and of the prior, so one policy step is one reference frame).
Actions are PD targets ``q_default + action_scale * a`` of the active joints (with
``action_base = "reference"``: ``q_ref + action_scale * a``, ``q_ref`` the joints of the
observed reference frame m_{t+1}, a residual on the prior's motion); MuJoCo's
position servos (``actuators="pd"``) apply ``kp (q* - q) - kd qdot``, clipped to the
torque limit, at every physics substep; locked joints are welded.

Observation groups (rsl-rl TensorDict): ``policy`` = base angular velocity (body frame,
x0.25), projected gravity, command (divided by its range half-width), joint positions
minus default, joint velocities (x0.05), last action, and with ``gmp`` guidance the
next reference frame m_{t+1} (normalised as the prior's); ``critic`` = the same without
noise plus base linear velocity (body frame, x2), base height, foot contacts, floor
friction and added base mass (privileged); with ``amp`` guidance an ``amp`` group (the
discriminator's state, :func:`~gmpctl.locomotion.amp.amp_observation`). The layout is
:attr:`LocomotionEnv.obs_layout`.

Rewards (profile ``rewards``; every term logged per step as ``/reward/<term>``):
task ``lin_vel_tracking`` exp(-|v_xy - c_xy|^2 / sigma) (heading frame) and
``ang_vel_tracking``; guidance ``joint_pos`` exp(-||q - q_ref|| / sigma) and
``keypoint_pos`` (keypoints minus base, heading frame); regularisation as the profile
lists it. The summed reward of a step is clipped at zero before the termination penalty
is added (``only_positive_rewards``, legged_gym's default). Terminations: base below
``min_base_height``, tilted beyond ``max_tilt_cos``,
or a ``contacts.terminate`` body touching the floor; time-outs are reported as such.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from gmpctl.core.commands import sample_commands, sample_intervals
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.locomotion import gait
from gmpctl.locomotion.actions import pd_targets
from gmpctl.locomotion.backend import MujocoBatchBackend, PhysicsBackend
from gmpctl.locomotion.config import TaskConfig
from gmpctl.locomotion.curriculum import (
    commands_now,
    curriculum_state,
    load_curriculum_state,
    penalty_scale,
    update_curriculum,
)
from gmpctl.locomotion.frames import body_points, quat_rotate, quat_rotate_inverse, robot_features
from gmpctl.locomotion.observations import ObsLayout, obs_layout, observe
from gmpctl.locomotion.randomization import init_randomization, push_intervals, randomize
from gmpctl.locomotion.reference import (
    ReferenceGenerator,
    advance_reference,
    check_reference,
    stand_frame,
)
from gmpctl.locomotion.reset import reset
from gmpctl.locomotion.rewards import (
    average_velocity,
    reward_terms,
    tracking_log,
    update_contacts,
)
from gmpctl.locomotion.scene import Scene, build_scene
from gmpctl.locomotion.start import StartStates


class LocomotionEnv(VecEnv):
    """Batched MuJoCo locomotion environments (an rsl-rl ``VecEnv``)."""

    def __init__(
        self,
        profile: RobotProfile,
        config: TaskConfig,
        *,
        num_envs: int,
        seed: int,
        reference: ReferenceGenerator | None = None,
        backend: PhysicsBackend | None = None,
        scene: Scene | None = None,
        nthread: int | None = None,
        device: str = "cpu",
        starts: StartStates | None = None,
    ) -> None:
        if config.guidance == "gmp" and reference is None:
            raise ValueError("gmp guidance needs a reference generator")
        if config.action_base == "reference" and config.guidance != "gmp":
            raise ValueError("action_base 'reference' needs gmp guidance (a reference)")
        self.profile, self.config, self.device = profile, config, device
        self.scene = scene or build_scene(profile)
        self.backend = backend or MujocoBatchBackend(self.scene.model, num_envs, nthread)
        self.reference = reference if config.guidance == "gmp" else None
        if self.reference is not None:
            check_reference(self.reference.layout, profile)
        self.starts = starts if config.start_from_motion > 0 else None
        sources = {"gmp": "reference", "clock": "clock"}
        self.gait_source: str | None = sources.get(config.guidance) if config.gait else None
        if config.gait_preview and self.reference is not None:
            self.reference.set_horizon(max(config.gait_preview))
        idx = self.scene.index
        self.idx = idx
        self.num_envs = num_envs
        self.num_actions = len(idx.joint_names)
        self.decimation = profile.physics.decimation
        self.dt = profile.physics.timestep * self.decimation
        self.max_episode_length = round(config.episode_s / self.dt)
        self.gait_phase = gait.gait_phase_of(config, num_envs, self.dt)
        self.cfg: dict[str, Any] = {"task": config.model_dump(mode="json")}
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self._init_robot(profile)
        self.stand_frame = (
            stand_frame(self) if self.reference is not None and config.stand_reference else None
        )
        cc = config.commands
        self.vx_max = (
            min(config.curriculum_vx_start, cc.vx[1]) if config.command_curriculum else cc.vx[1]
        )
        self._curriculum = (0.0, 0)
        self.env_steps = 0.0
        self.lin_kernel_sum = torch.zeros(num_envs)
        self._init_randomization()
        self._init_buffers(num_envs)
        self.log_sums: dict[str, tuple[float, int]] = {}
        self.physics_seconds = 0.0
        """Wall time spent inside ``backend.step`` (the throughput benchmark reads it)."""
        self._read()
        self.reset_envs(torch.arange(num_envs))
        self.obs_layout = self._obs_layout()

    def _init_robot(self, profile: RobotProfile) -> None:
        """The robot's constants (gains, default pose, keypoint and foot indices) as tensors."""
        idx = self.idx
        self.action_scale = profile.control.action_scale
        f = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)  # noqa: E731
        self.q_default = f(idx.default_joints)
        self.kp0 = f([profile.gains(n).kp for n in idx.joint_names])
        self.guidance_scale = f(profile.guidance_joint_scale())  # joint order, once
        self.key_bodies = idx.keypoint_body_ids
        self.key_local = f(idx.keypoint_local_pos)
        self.base_body = idx.base_body_id
        self.q_adr, self.v_adr = idx.qpos_adr, idx.dof_adr
        self.bq, self.bv = idx.base_qpos_adr, idx.base_dof_adr
        self.init_qpos = np.asarray(self.scene.model.key_qpos[0], dtype=np.float64)
        self.cmd_scale = self.config.commands.scale
        feet = (profile.feet.left, profile.feet.right)
        self.foot_key = (
            idx.keypoint_names.index(feet[0].keypoint),
            idx.keypoint_names.index(feet[1].keypoint),
        )
        self.sole = torch.tensor([f.sole_height for f in feet])
        self.toe_key = gait.toe_keys(idx.keypoint_names, profile.feet)

    def _init_buffers(self, num_envs: int) -> None:
        """The per-environment state buffers, zeroed."""
        n, j = num_envs, self.num_actions
        z = lambda *s: torch.zeros(*s)  # noqa: E731
        self.actions, self.last_actions, self.last_last_actions = z(n, j), z(n, j), z(n, j)
        self.filtered_actions = z(n, j)  # the action filter's state (actions.pd_targets)
        self.gate_velocity = z(n, 3)  # the gate's averaged velocity (rewards.average_velocity)
        self.last_dof_vel = z(n, j)
        self.air_time, self.raw_air_time = z(n, 2), z(n, 2)
        self.contact_time = z(n, 2)
        self.last_contact = torch.zeros(n, 2, dtype=torch.bool)
        self.seen_contact = torch.zeros(n, 2, dtype=torch.bool)
        self.last_filtered_contact, self.touchdown = z(n, 2).bool(), z(n, 2).bool()
        self.warp_held = torch.zeros(n, dtype=torch.long)  # frames held (reference_warp)
        self.command = z(n, 3)
        self.to_resample = torch.zeros(n, dtype=torch.long)
        self.to_push = torch.zeros(n, dtype=torch.long)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        self.prev_keypoints = z(n, len(self.idx.keypoint_names), 3)
        self.ref_next = z(n, self.reference.layout.dim) if self.reference else z(n, 0)

    # ------------------------------------------------------------------ state

    def _read(self) -> None:
        """Pull the backend's state into torch tensors (float32)."""
        b = self.backend
        qpos = torch.from_numpy(b.qpos()).float()
        qvel = torch.from_numpy(b.qvel()).float()
        self.base_pos = qpos[:, self.bq : self.bq + 3]
        self.base_quat = qpos[:, self.bq + 3 : self.bq + 7]
        self.lin_vel_w = qvel[:, self.bv : self.bv + 3]
        self.ang_vel_b = qvel[:, self.bv + 3 : self.bv + 6]
        self.ang_vel_w = quat_rotate(self.base_quat, self.ang_vel_b)
        self.dof_pos = qpos[:, self.q_adr]
        self.dof_vel = qvel[:, self.v_adr]
        xpos = torch.from_numpy(b.xpos()[:, self.key_bodies]).float()
        xmat = torch.from_numpy(b.xmat()[:, self.key_bodies]).float().view(self.num_envs, -1, 3, 3)
        self.keypoints = body_points(xpos, xmat, self.key_local)
        self.torques = torch.from_numpy(np.array(b.actuator_force(), dtype=np.float32))
        sensors = torch.from_numpy(np.array(b.sensordata(), dtype=np.float32))
        s = self.scene.sensors
        self.contact = sensors[:, list(s.foot_found)] > 0
        self.foot_force = torch.stack(
            [sensors[:, s.foot_force[0]], sensors[:, s.foot_force[1]]], dim=1
        )
        self.self_contacts = sensors[:, s.self_found]
        self.fell_on_body = (
            (sensors[:, list(s.fall_found)] > 0).any(dim=1)
            if s.fall_found
            else torch.zeros(self.num_envs, dtype=torch.bool)
        )
        self.gravity_b = quat_rotate_inverse(
            self.base_quat, torch.tensor([0.0, 0.0, -1.0]).expand(self.num_envs, 3)
        )

    def features(self, keypoint_vel: torch.Tensor | None = None) -> torch.Tensor:
        """``(B, D)`` raw feature frames of the robots' current state."""
        kv = torch.zeros_like(self.keypoints) if keypoint_vel is None else keypoint_vel
        assert self.reference is not None
        return robot_features(
            self.reference.layout,
            self.base_pos,
            self.base_quat,
            self.lin_vel_w,
            self.ang_vel_w,
            self.dof_pos,
            self.keypoints,
            kv,
        )

    # ---------------------------------------------------------- randomisation

    def _init_randomization(self) -> None:
        return init_randomization(self)

    def _randomize(self, ids: np.ndarray) -> None:
        return randomize(self, ids)

    # ------------------------------------------------------------------ reset

    def reset_envs(self, ids: torch.Tensor) -> None:
        """Restart environments ``ids``: default pose (joint noise, random heading),
        fresh commands and randomisation, reference anchored to the new state."""
        reset(self, ids)

    def commands_now(self) -> Any:
        """The command ranges drawn from now (the forward range narrowed by the curriculum)."""
        return commands_now(self)

    def curriculum_state(self) -> dict[str, float]:
        """What a resumed run needs to continue the curriculum."""
        return curriculum_state(self)

    def load_curriculum_state(self, state: dict[str, float] | None) -> None:
        return load_curriculum_state(self, state)

    def penalty_scale(self) -> float:
        """The penalty curriculum's share of the regularisation weights now."""
        return penalty_scale(self)

    def _update_curriculum(self, done_ids: torch.Tensor) -> None:
        """Accumulate finished episodes' mean tracking kernel; widen the range when good."""
        return update_curriculum(self, done_ids)

    # ------------------------------------------------------------------ gait

    def foot_heights(self) -> torch.Tensor:
        """``(B, 2)`` sole heights of the robot's feet above the floor."""
        return self.keypoints[:, list(self.foot_key), 2] - self.sole

    def gait_targets(
        self, raw_reference: torch.Tensor | None, ahead: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The gait source's contacts and sole heights, ``ahead`` frames after this step."""
        if self.gait_source == "reference":
            assert self.reference is not None and raw_reference is not None
            return gait.reference_gait(
                self.reference.layout, raw_reference, self.foot_key, self.sole, self.toe_key
            )
        t = (self.episode_length_buf + 1 + ahead).float() * self.dt
        return gait.clock_gait(t, self._moving())

    def _moving(self) -> torch.Tensor:
        return (self.command[:, :2].norm(dim=1) > 0.1) | (self.command[:, 2].abs() > 0.1)

    def _push_intervals(self, n: int) -> torch.Tensor:
        return push_intervals(self, n)

    # ------------------------------------------------------------ observations

    def _obs_layout(self) -> ObsLayout:
        return obs_layout(self)

    def observations(self) -> TensorDict:
        """The ``policy`` and ``critic`` groups of the current state."""
        return observe(self)

    def get_observations(self) -> TensorDict:
        return self.observations()

    # ------------------------------------------------------------------ step

    def rewards(self) -> dict[str, torch.Tensor]:
        """Every reward term ``(B,)``, weighted (profile ``rewards``)."""
        return reward_terms(self)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """rsl-rl's :meth:`VecEnv.step`: PD targets for ``decimation`` substeps, then
        rewards, terminations, resets, command changes, pushes and the next reference.

        The per-step tensors are small, so torch runs them on one thread: its worker
        threads would otherwise spin against MuJoCo's (measured: 3.5x slower steps)."""
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            return self._step(actions)
        finally:
            torch.set_num_threads(threads)

    def _step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        clip = self.config.action_clip
        self.last_last_actions, self.last_actions = self.last_actions, self.actions
        self.actions = actions.detach().float().clamp(-clip, clip)
        self.last_dof_vel = self.dof_vel
        target = pd_targets(self)
        self.backend.set_ctrl(target.double().numpy())
        began = time.perf_counter()
        self.backend.step(self.decimation)
        self.physics_seconds += time.perf_counter() - began
        self._read()
        self.env_steps += self.num_envs
        self.air_time += self.dt * self.seen_contact
        average_velocity(self)
        terms = self.rewards()
        self.lin_kernel_sum += self._lin_kernel
        update_contacts(self)
        up_z = -self.gravity_b[:, 2]
        fell = (
            (self.base_pos[:, 2] < self.config.min_base_height)
            | (up_z < self.config.max_tilt_cos)
            | self.fell_on_body
        )
        self.episode_length_buf += 1
        timed_out = (self.episode_length_buf >= self.max_episode_length) & ~fell
        reward = torch.stack(list(terms.values())).sum(dim=0)
        if self.config.only_positive_rewards:
            log_clipped = (reward < 0).float().mean()
            reward = reward.clamp(min=0.0)
        term = self.profile.rewards.regularization.termination.weight
        reward = reward + term * fell.float()
        terms["termination"] = term * fell.float()
        reward = reward * self.dt  # legged_gym: reward rates times the policy step
        dones = fell | timed_out
        kv = (self.keypoints - self.prev_keypoints) / self.dt
        self.prev_keypoints = self.keypoints.clone()
        log = {f"/reward/{k}": (v * self.dt).mean() for k, v in terms.items()}
        log["/episode/fall_rate"] = fell.float().mean()
        if self.config.only_positive_rewards:
            log["/reward/clipped_fraction"] = log_clipped
        log |= tracking_log(self)
        done_ids = dones.nonzero().flatten()
        if done_ids.numel():
            log["/episode/length_s"] = self.episode_length_buf[done_ids].float().mean() * self.dt
        self._update_curriculum(done_ids)
        self.reset_envs(done_ids)
        self._resample_and_push()
        if self.reference is not None:
            advance_reference(self, dones, kv, log)
        log["/curriculum/vx_max"] = torch.tensor(self.vx_max)
        log["/curriculum/penalty_scale"] = torch.tensor(self.penalty_scale())
        for key, value in log.items():
            total, count = self.log_sums.get(key, (0.0, 0))
            self.log_sums[key] = (total + float(value), count + 1)
        extras = {"time_outs": timed_out, "log": log}
        return self.observations(), reward, dones, extras

    def pop_log(self) -> dict[str, float]:
        """Mean of every logged value since the last call (then cleared)."""
        out = {k: total / max(count, 1) for k, (total, count) in self.log_sums.items()}
        self.log_sums = {}
        return out

    def _resample_and_push(self) -> None:
        self.to_resample -= 1
        due = (self.to_resample <= 0).nonzero().flatten()
        if due.numel():
            cc = self.commands_now()
            self.command[due] = sample_commands(cc, int(due.numel()), self.generator)
            self.to_resample[due] = sample_intervals(
                cc, int(due.numel()), 1 / self.dt, self.generator
            )
        self.to_push -= 1
        push = (self.to_push <= 0).nonzero().flatten()
        v = self.config.randomization.push_velocity
        if push.numel():
            if v > 0:
                qvel = self.backend.qvel()
                kick = self.rng.uniform(-v, v, (int(push.numel()), 2))
                qvel[push.numpy(), self.bv : self.bv + 2] += kick
            self.to_push[push] = self._push_intervals(int(push.numel()))
