"""Quality figures of a retargeted clip (what the retargeting targets are checked on).

All figures are plain floats / ints (JSON-ready). Per-foot figures are dicts with
``left``, ``right`` and ``max`` (the worse foot); a foot never in contact gives NaN
for its entry (and is ignored by ``max``).

* ``foot_skate``: median horizontal speed (m/s, between consecutive frames both in
  contact) of each robot foot's contact keypoint over the frames the source marks as
  flat-foot contact (in
  contact, neither heel nor toe raised: ``flat``; all contact frames without it);
* ``toe_skate``: the same of the toe keypoint over the heel-off frames (``heel_up``),
  where the rolling foot pivots on its toe;
* ``source_foot_skate``: the same for the human foot (mean of its contact joints);
* ``penetration``: depth in m of the deepest foot collision point below the floor
  over all frames (>= 0);
* ``float``: median height in m of each foot's lowest collision point over its
  contact frames;
* ``joint_limit_violations``: number of (frame, joint) values outside the limits;
* ``bone_cosine``: mean over frames and retarget segments of the cosine between the
  human and robot segment directions (``bone_cosine_min``: the worst segment's mean);
* ``smoothness``: RMS joint acceleration in rad/s^2 (second differences * fps^2);
* ``side_share_legs`` / ``side_share_arms``, ``proportions``, ``proportion_error``: the
  skeleton-mapping checks of :mod:`gmpctl.retarget.gates`;
* ``heel_lift_off_delay``, ``heel_lift_offs``, ``toe_swing_ratio``, ``base_path_ratio``,
  ``base_accel_ratio``: the gait figures of :mod:`gmpctl.retarget.gait_quality`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.robot_model import joint_limits
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.retarget.gait_quality import gait_figures
from gmpctl.retarget.gates import mapping_figures
from gmpctl.retarget.human import FEET, HumanMotion
from gmpctl.retarget.solver import RobotTrajectory

FloatArray = npt.NDArray[np.float64]


def horizontal_speed(points: FloatArray, fps: float) -> FloatArray:
    """(T,) horizontal speed in m/s of (T, 3) points (central differences)."""
    if points.shape[0] < 2:
        return np.zeros(points.shape[0])
    speed: FloatArray = np.linalg.norm(np.gradient(points[:, :2], axis=0), axis=-1) * fps
    return speed


def _median_in_contact(values: FloatArray, contact: npt.NDArray[np.bool_]) -> float:
    return float(np.median(values[contact])) if contact.any() else float("nan")


def _per_foot(values: list[float]) -> dict[str, float]:
    finite = [v for v in values if np.isfinite(v)]
    out = dict(zip(FEET, values, strict=True))
    out["max"] = max(finite) if finite else float("nan")
    return out


def foot_skate(points: FloatArray, contacts: npt.NDArray[np.bool_], fps: float) -> dict[str, float]:
    """Per foot median horizontal speed between consecutive frames that are both in
    contact (the pairs the solver's foot velocity term pins); ``points`` (T, 2, 3)."""
    step = np.linalg.norm(np.diff(points[..., :2], axis=0), axis=-1) * fps
    pairs = contacts[1:] & contacts[:-1]
    return _per_foot([_median_in_contact(step[:, f], pairs[:, f]) for f in range(len(FEET))])


def _human_feet(human: HumanMotion, profile: RobotProfile) -> FloatArray:
    feet = []
    for side in FEET:
        names = [n for n in getattr(profile.retarget.foot_contact, side).human if n in human.joints]
        feet.append(human.positions[:, [human.joints.index(n) for n in names]].mean(axis=1))
    return np.stack(feet, axis=1)


def bone_cosines(
    human: HumanMotion, trajectory: RobotTrajectory, profile: RobotProfile
) -> FloatArray:
    """(T, S) cosines between human and robot directions of the usable segments."""
    kp = trajectory.keypoint_names
    cos = []
    for seg in profile.retarget.segments:
        if seg.human[0] not in human.joints or seg.human[1] not in human.joints:
            continue
        h = human.joint(seg.human[1]) - human.joint(seg.human[0])
        r = (
            trajectory.keypoint_pos[:, kp.index(seg.robot[1])]
            - trajectory.keypoint_pos[:, kp.index(seg.robot[0])]
        )
        denom = np.linalg.norm(h, axis=-1) * np.linalg.norm(r, axis=-1)
        cos.append(np.sum(h * r, axis=-1) / np.maximum(denom, 1e-12))
    return np.stack(cos, axis=1)


def quality_figures(
    human: HumanMotion,
    trajectory: RobotTrajectory,
    profile: RobotProfile,
    rolling: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]] | None = None,
) -> dict[str, Any]:
    """The figures of the module docstring for one retargeted clip; ``rolling``: the
    heel-up and toe-up frames (T, 2) of the solver's rolling feet."""
    fps = trajectory.fps
    contacts = np.asarray(human.contacts, dtype=np.bool_)
    heel_up, toe_up = rolling if rolling is not None else (contacts & False, contacts & False)
    flat = contacts & ~heel_up & ~toe_up
    kp = trajectory.keypoint_names
    toes = (
        trajectory.keypoint_pos[:, [kp.index(f"{side}_toe") for side in FEET]]
        if all(f"{side}_toe" in kp for side in FEET)
        else None
    )
    mapping = profile.retarget.foot_contact
    feet_idx = [kp.index(getattr(mapping, side).robot) for side in FEET]
    robot_feet = trajectory.keypoint_pos[:, feet_idx]
    clearance = trajectory.foot_clearance
    lower, upper = joint_limits(profile)
    q = trajectory.joint_pos
    acc = (q[2:] - 2.0 * q[1:-1] + q[:-2]) * fps * fps
    cos = bone_cosines(human, trajectory, profile)
    return {
        "frames": int(trajectory.n_frames),
        "foot_skate": foot_skate(robot_feet, flat, fps),
        "toe_skate": foot_skate(toes, heel_up, fps)
        if toes is not None
        else _per_foot([float("nan")] * len(FEET)),
        "source_foot_skate": foot_skate(_human_feet(human, profile), contacts, human.fps),
        "penetration": float(max(0.0, -float(clearance.min()))),
        "float": _per_foot(
            [_median_in_contact(clearance[:, f], contacts[:, f]) for f in range(len(FEET))]
        ),
        "joint_limit_violations": int(np.sum((q < lower) | (q > upper))),
        "bone_cosine": float(cos.mean()),
        "bone_cosine_min": float(cos.mean(axis=0).min()),
        "smoothness": float(np.sqrt(np.mean(acc * acc))) if acc.size else 0.0,
        **mapping_figures(human.positions, human.joints),
        **gait_figures(human, trajectory),
    }
