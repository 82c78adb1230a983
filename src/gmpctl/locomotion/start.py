"""Episode start states drawn from motion (reference state initialisation).

A policy that only ever starts from the default pose has to discover a stride from
standing still; one that also starts mid-stride, from frames of the retargeted motion the
prior was trained on, sees walking states from its first iteration (DeepMimic's reference
state initialisation). :class:`StartStates` holds, for every usable frame of the clips,
the MuJoCo state (base height and orientation, joint angles, base and joint velocities),
the frame's features (to anchor the GMP reference on the very frame the robot starts
from) and the stride-level velocity of the clip there (the first command of the episode).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.features import FeatureLayout, motion_to_features, stride_velocity
from gmpctl.core.heading import quat_conjugate, quat_multiply, quat_rotate, yaw_quat
from gmpctl.core.motion import Motion

FloatArray = npt.NDArray[np.float64]

#: Frames dropped at each end of a clip (finite differences are one-sided there).
EDGE_FRAMES = 2
#: Half-width (s) of the window over which the clip's velocity gives the first command.
COMMAND_WINDOW_S = 0.5


@dataclass(frozen=True)
class StartStates:
    """Per usable motion frame: base height ``(N,)``, base orientation ``(N, 4)`` wxyz,
    joints ``(N, J)``, base linear velocity (world) ``(N, 3)``, base angular velocity
    (base frame, MuJoCo's free-joint convention) ``(N, 3)``, joint velocities ``(N, J)``,
    raw features ``(N, D)`` and command ``(N, 3)``."""

    height: FloatArray
    quat: FloatArray
    joints: FloatArray
    lin_vel: FloatArray
    ang_vel_body: FloatArray
    joint_vel: FloatArray
    features: FloatArray
    command: FloatArray

    def __len__(self) -> int:
        return int(self.height.shape[0])

    def sample(
        self, rng: np.random.Generator, n: int, heading: FloatArray
    ) -> tuple[FloatArray, ...]:
        """``n`` random frames turned to ``heading (n,)``: (height, quat, joints, lin_vel,
        ang_vel_body, joint_vel, features, command)."""
        i = rng.integers(0, len(self), n)
        turn = yaw_quat(heading)
        yaw0 = np.arctan2(
            2 * (self.quat[i, 0] * self.quat[i, 3] + self.quat[i, 1] * self.quat[i, 2]),
            1 - 2 * (self.quat[i, 2] ** 2 + self.quat[i, 3] ** 2),
        )
        turn = quat_multiply(turn, quat_conjugate(yaw_quat(yaw0)))
        quat = quat_multiply(turn, self.quat[i])
        lin = quat_rotate(turn, self.lin_vel[i])
        return (
            self.height[i],
            quat,
            self.joints[i],
            lin,
            self.ang_vel_body[i],
            self.joint_vel[i],
            self.features[i],
            self.command[i],
        )


def start_states(
    motions: Mapping[str, Motion],
    joint_names: tuple[str, ...],
    command_low: FloatArray,
    command_high: FloatArray,
) -> StartStates:
    """The start states of every clip of ``motions`` (joints in ``joint_names`` order);
    commands clipped to ``[command_low, command_high]``."""
    parts: dict[str, list[FloatArray]] = {k: [] for k in StartStates.__dataclass_fields__}
    for name, m in motions.items():
        if tuple(m.joint_names) != tuple(joint_names):
            raise InputError(
                f"clip {name!r}: joints {list(m.joint_names)[:3]}...; expected the robot's "
                f"joint order {list(joint_names)[:3]}..."
            )
        if m.n_frames <= 2 * EDGE_FRAMES + 1:
            continue
        feats = motion_to_features(m)
        smooth = stride_velocity(feats, FeatureLayout.of(m), COMMAND_WINDOW_S)
        keep = slice(EDGE_FRAMES, m.n_frames - EDGE_FRAMES)
        parts["height"].append(m.base_pos[keep, 2])
        parts["quat"].append(m.base_quat[keep])
        parts["joints"].append(m.joint_pos[keep])
        parts["lin_vel"].append(m.base_lin_vel[keep])
        parts["ang_vel_body"].append(
            quat_rotate(quat_conjugate(m.base_quat[keep]), m.base_ang_vel[keep])
        )
        parts["joint_vel"].append(np.gradient(m.joint_pos, axis=0)[keep] * m.fps)
        parts["features"].append(feats[keep])
        parts["command"].append(np.clip(smooth[keep], command_low, command_high))
    if not parts["height"]:
        raise InputError("start states: no clip has enough frames to start an episode from")
    return StartStates(**{k: np.concatenate(v, axis=0) for k, v in parts.items()})
