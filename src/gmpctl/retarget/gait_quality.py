"""Gait figures of a retargeted clip against its human source: when the heels lift, how
high the toes swing, how far and how smoothly the pelvis travels.

Both sides are read the same way, from positions the human's already scaled to the
robot's size (:attr:`HumanMotion.positions`):

* ``heel_lift_off_delay``: per foot, a *heel lift-off* is the frame where the ankle rises
  :data:`HEEL_RISE` above its stance height (its median over the foot's contact frames);
  each human lift-off is paired with the robot's nearest one within
  :data:`MATCH_WINDOW` frames, and the figure is the median of robot minus human, in
  frames (positive: the robot's heel lifts later). ``heel_lift_offs``: how many pairs.
* ``toe_swing_ratio``: per foot, the 95th percentile of the toe's height above its
  stance height, the robot's over the human's (1.0: as high).
* ``base_path_ratio``: the robot base's path length over the human pelvis's.
* ``base_accel_ratio``: the RMS of the robot base's acceleration (second differences)
  over the human pelvis's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.retarget.human import FEET, HumanMotion
from gmpctl.retarget.solver import RobotTrajectory

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Ankle rise above its stance height (m) that marks a heel lift-off: a quarter of the
#: G1's 8 cm heel-to-toe distance pitched by ~15 degrees; well above the 1-3 mm an
#: ankle moves in flat-foot stance.
HEEL_RISE = 0.02
#: Frames either side of a human lift-off searched for the robot's (0.3 s at 50 fps).
MATCH_WINDOW = 15
#: Percentile of the toe's height that stands for its swing height.
SWING_PERCENTILE = 95.0


def rise_above_stance(z: FloatArray, contact: BoolArray) -> FloatArray:
    """(T,) height above the point's median height over the ``contact`` frames."""
    if not contact.any():
        return np.full(z.shape, np.nan)
    rise: FloatArray = z - float(np.median(z[contact]))
    return rise


def upward_crossings(rise: FloatArray, level: float) -> npt.NDArray[np.int64]:
    """Frames ``t`` where ``rise[t - 1] < level <= rise[t]``."""
    if rise.size < 2 or not np.isfinite(rise).any():
        return np.zeros(0, dtype=np.int64)
    up = (rise[:-1] < level) & (rise[1:] >= level)
    return (np.flatnonzero(up) + 1).astype(np.int64)


def paired_delays(
    human: npt.NDArray[np.int64], robot: npt.NDArray[np.int64], window: int
) -> list[int]:
    """For each human event, the robot's nearest event minus it, if within ``window``."""
    out: list[int] = []
    for t in human:
        if robot.size == 0:
            break
        d = robot - t
        best = int(d[np.argmin(np.abs(d))])
        if abs(best) <= window:
            out.append(best)
    return out


def _joint_z(human: HumanMotion, name: str) -> FloatArray:
    return human.positions[:, human.joints.index(name), 2]


def _feet(human: HumanMotion, trajectory: RobotTrajectory) -> tuple[list[int], list[float], int]:
    """Heel lift-off delays (frames, both feet), toe swing ratios per foot, pairs."""
    kp = trajectory.keypoint_names
    contacts = np.asarray(human.contacts, dtype=np.bool_)
    delays: list[int] = []
    ratios: list[float] = []
    for f, side in enumerate(FEET):
        c = contacts[:, f]
        heel_h = rise_above_stance(_joint_z(human, f"{side}_ankle"), c)
        heel_r = rise_above_stance(trajectory.keypoint_pos[:, kp.index(f"{side}_ankle"), 2], c)
        delays += paired_delays(
            upward_crossings(heel_h, HEEL_RISE), upward_crossings(heel_r, HEEL_RISE), MATCH_WINDOW
        )
        toe_h = rise_above_stance(_joint_z(human, f"{side}_toe"), c)
        toe_r = rise_above_stance(trajectory.keypoint_pos[:, kp.index(f"{side}_toe"), 2], c)
        if np.isfinite(toe_h).any() and np.nanpercentile(toe_h, SWING_PERCENTILE) > 1e-3:
            ratios.append(
                float(
                    np.nanpercentile(toe_r, SWING_PERCENTILE)
                    / np.nanpercentile(toe_h, SWING_PERCENTILE)
                )
            )
    return delays, ratios, len(delays)


def path_length(points: FloatArray) -> float:
    """Length in m of the (T, 3) path."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=-1).sum())


def accel_rms(points: FloatArray, fps: float) -> float:
    """RMS in m/s^2 of the (T, 3) points' acceleration (second differences)."""
    if points.shape[0] < 3:
        return 0.0
    acc = (points[2:] - 2.0 * points[1:-1] + points[:-2]) * fps * fps
    return float(np.sqrt(np.mean(np.sum(acc * acc, axis=-1))))


def _ratio(a: float, b: float) -> float:
    return a / b if b > 1e-9 else float("nan")


def gait_figures(human: HumanMotion, trajectory: RobotTrajectory) -> dict[str, Any]:
    """The figures of the module docstring for one clip (NaN where undefined)."""
    needed = [f"{s}_{j}" for s in FEET for j in ("ankle", "toe")] + ["pelvis"]
    kp = trajectory.keypoint_names
    if any(n not in human.joints or n not in kp for n in needed):
        return {}
    delays, ratios, pairs = _feet(human, trajectory)
    pelvis = human.positions[:, human.joints.index("pelvis")]
    base = trajectory.keypoint_pos[:, kp.index("pelvis")]
    return {
        "heel_lift_off_delay": float(np.median(delays)) if delays else float("nan"),
        "heel_lift_offs": pairs,
        "toe_swing_ratio": float(min(ratios)) if ratios else float("nan"),
        "base_path_ratio": _ratio(path_length(base), path_length(pelvis)),
        "base_accel_ratio": _ratio(accel_rms(base, trajectory.fps), accel_rms(pelvis, human.fps)),
    }
