"""Time and space: resampling to the robot's rate, the initial heading, the human-to-robot
scale."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.retarget.human import FloatArray
from gmpctl.retarget.preprocess.config import _LEG

# --------------------------------------------------------------------------- frames


def resample(positions: FloatArray, source_fps: float, fps: float) -> FloatArray:
    """(T', ...) samples at ``t = k / fps`` within the clip, linearly interpolated.

    ``positions`` (T, ...) are samples at ``t = i / source_fps``; the output covers
    ``0 <= t <= (T - 1) / source_fps``.
    """
    n_src = positions.shape[0]
    n_out = int(np.floor((n_src - 1) * fps / source_fps + 1e-9)) + 1
    x = np.arange(n_out) * (source_fps / fps)
    lo = np.minimum(np.floor(x).astype(np.int64), n_src - 1)
    hi = np.minimum(lo + 1, n_src - 1)
    frac = (x - lo).reshape((-1,) + (1,) * (positions.ndim - 1))
    result: FloatArray = positions[lo] * (1.0 - frac) + positions[hi] * frac
    return result


def _reference_frames(positions: FloatArray, pelvis: int, fps: float, speed: float | None) -> int:
    """Number of leading frames whose pose jumps to the next frame faster than ``speed``.

    The jump of a frame is the largest speed of a joint relative to the pelvis towards
    the next frame; at least two frames are always kept.
    """
    if speed is None or positions.shape[0] < 3:
        return 0
    relative = positions - positions[:, pelvis : pelvis + 1]
    jumps = np.linalg.norm(np.diff(relative, axis=0), axis=-1).max(axis=1) * fps
    leading = int(np.argmin(jumps > speed)) if (jumps <= speed).any() else jumps.size
    return min(leading, positions.shape[0] - 2)


# --------------------------------------------------------------------------- heading


def _unit_xy(vectors: FloatArray) -> FloatArray:
    flat = vectors[..., :2]
    norm = np.linalg.norm(flat, axis=-1, keepdims=True)
    result: FloatArray = flat / np.maximum(norm, 1e-9)
    return result


def initial_yaw(human_positions: FloatArray, joints: Sequence[str], frames: int) -> float:
    """Yaw in rad of the facing (left-right axis of hips and shoulders x up) over ``frames``."""
    col = {name: i for i, name in enumerate(joints)}
    span = human_positions[: max(frames, 1)]
    lateral = _unit_xy(span[:, col["left_hip"]] - span[:, col["right_hip"]])
    lateral = lateral + _unit_xy(span[:, col["left_shoulder"]] - span[:, col["right_shoulder"]])
    lx, ly = lateral.mean(axis=0)
    return float(np.arctan2(-lx, ly))


def rotate_z(positions: FloatArray, yaw: float) -> FloatArray:
    """(..., 3) positions rotated by ``yaw`` rad about the world z axis."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = positions[..., 0], positions[..., 1]
    return np.stack((c * x - s * y, s * x + c * y, positions[..., 2]), axis=-1)


# --------------------------------------------------------------------------- scale


def leg_length(positions: FloatArray, joints: Sequence[str]) -> float:
    """Median over frames of hip-knee + knee-ankle, averaged over both legs (m)."""
    col = {name: i for i, name in enumerate(joints)}
    total = []
    for side in ("left", "right"):
        hip, knee, ankle = (positions[..., col[f"{side}_{j}"], :] for j in _LEG)
        total.append(np.linalg.norm(hip - knee, axis=-1) + np.linalg.norm(knee - ankle, axis=-1))
    return float(np.median(np.mean(total, axis=0)))


_ROBOT_LEG_CACHE: dict[str, float] = {}


def _robot_leg_keypoints(profile: RobotProfile, side: str) -> tuple[str, str, str]:
    """Robot keypoints of hip, knee and ankle from the profile's retarget segments."""
    pairs = {seg.human: seg.robot for seg in profile.retarget.segments}
    hip, knee, ankle = (f"{side}_{j}" for j in _LEG)
    thigh, shank = pairs.get((hip, knee)), pairs.get((knee, ankle))
    if thigh is None or shank is None or thigh[1] != shank[0]:
        raise InputError(
            f"robot profile '{profile.name}': retarget.segments: need segments {hip}->{knee} and "
            f"{knee}->{ankle} sharing the knee keypoint to measure the leg length"
        )
    return thigh[0], thigh[1], shank[1]


def robot_leg_length(profile: RobotProfile) -> float:
    """Robot leg length (hip-knee + knee-ankle keypoints at the default pose, mean of legs)."""
    key = json.dumps([str(profile.source), profile.canonical_dict()], sort_keys=True)
    if key not in _ROBOT_LEG_CACHE:
        from gmpctl.core.robot_model import load_pinocchio_model

        robot = load_pinocchio_model(profile)
        points = dict(zip(robot.keypoint_names, robot.keypoints(robot.q()), strict=True))
        lengths = []
        for side in ("left", "right"):
            hip, knee, ankle = (points[k] for k in _robot_leg_keypoints(profile, side))
            lengths.append(np.linalg.norm(hip - knee) + np.linalg.norm(knee - ankle))
        _ROBOT_LEG_CACHE[key] = float(np.mean(lengths))
    return _ROBOT_LEG_CACHE[key]
