"""Human motion preprocessing: from a BVH file to the :class:`HumanMotion` the solver reads.

Steps (:func:`preprocess_clip`), all vectorised over frames:

1. parse the BVH, pick the skeleton profile (given or detected) and compute world
   positions of the semantic joints (z up, x forward, y left, metres); a leading
   reference frame (the T-pose the CMU Daz conversion puts first) is dropped;
2. resample to the target rate on the grid ``t = k / fps`` inside the clip's
   duration by linear interpolation of joint *positions* (only positions are kept,
   so no rotation interpolation is needed; a bone's chord shortens between source
   frames by under 1 mm on the sample clips at 60 and 120 fps);
3. turn the clip about z so that the pelvis initially faces +x (facing = left-right
   axis of hips and shoulders x up, averaged over the first ``heading_window_s``) and
   shift it so that the initial pelvis is at x = y = 0;
4. scale about the world origin by the robot/human leg-length ratio; once the floor
   is subtracted this is the same as scaling about the floor point below the initial
   pelvis, so the feet stay on the floor;
5. estimate the floor height per frame (a robust local-linear fit through the feet's
   sole heights during contact, so that slow drift is followed) and subtract it;
6. detect foot contacts from sole height and foot speed with hysteresis and minimum
   run lengths; 5 and 6 alternate ``floor.iterations`` times.

Heights, speeds and thresholds of steps 5-6 are in the scaled (robot-size) frame.
A foot's *sole height* is min over its contact joints (the robot profile's
``retarget.foot_contact.<side>.human``, e.g. toe and ankle) of the joint's height minus
its height above the sole when the foot is flat: ``floor.clearance`` for the lowest
joint plus the joint's median height above the lowest one during contact. Its *speed*
is that of its slowest contact joint, taking the smaller of the backward and forward
differences so that contact edges are not blurred. Contact starts where the sole is
below ``height_on`` and the foot slower than ``speed_on`` and lasts while they stay
below ``height_off`` / ``speed_off``; interior gaps shorter than ``min_flight_frames``
are filled, then contacts shorter than ``min_contact_frames`` are dropped.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import RobotProfile, load_robot_profile
from gmpctl.core.skeleton_profile import (
    SEMANTIC_JOINTS,
    SkeletonProfile,
    detect_skeleton,
    load_skeleton_profile,
)
from gmpctl.retarget.bvh import MIN_FRAMES, parse_bvh, world_positions
from gmpctl.retarget.human import FEET, BoolArray, FloatArray, HumanMotion

IntArray = NDArray[np.int64]

#: Suffix of the name of a mirrored clip.
MIRROR_SUFFIX = "-mirror"
_LEFT, _RIGHT = "left_", "right_"
_LEG = ("hip", "knee", "ankle")
_ROBUST_ITERATIONS = 2
_BISQUARE_C = 6.0
_MIN_RESIDUAL = 1e-6  # m: below this the fit is exact and needs no robustness


# --------------------------------------------------------------------------- config


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ContactConfig(_Model):
    """Foot contact detection (heights above the floor and speeds of the scaled human)."""

    height_on: float = Field(
        default=0.015,
        ge=0,
        description="Sole height in m above the floor below which contact starts.",
    )
    height_off: float = Field(
        default=0.03, ge=0, description="Sole height in m above which contact ends (>= height_on)."
    )
    speed_on: float = Field(
        default=0.7, gt=0, description="Foot speed in m/s below which contact may start."
    )
    speed_off: float = Field(
        default=1.0, gt=0, description="Foot speed in m/s above which contact ends (>= speed_on)."
    )
    min_contact_frames: int = Field(
        default=4, ge=1, description="Contact runs shorter than this many frames are dropped."
    )
    min_flight_frames: int = Field(
        default=3,
        ge=1,
        description="Gaps between contacts shorter than this many frames are filled.",
    )

    @model_validator(mode="after")
    def _hysteresis_order(self) -> ContactConfig:
        if self.height_off < self.height_on:
            raise ValueError(f"height_off {self.height_off} must be >= height_on {self.height_on}")
        if self.speed_off < self.speed_on:
            raise ValueError(f"speed_off {self.speed_off} must be >= speed_on {self.speed_on}")
        return self


class FloorConfig(_Model):
    """Floor height estimation from the feet during contact."""

    model: Literal["lowess", "constant"] = Field(
        default="lowess",
        description="'lowess': robust local-linear fit over time (follows slow drift); "
        "'constant': one height for the whole clip.",
    )
    bandwidth_s: float = Field(
        default=1.5, gt=0, description="Half-width in s of the tricube kernel of the 'lowess' fit."
    )
    clearance: float = Field(
        default=0.02,
        ge=0,
        description="Height in m of the foot's lowest contact joint above the floor when the "
        "foot is flat (joint centres sit above the sole).",
    )
    iterations: int = Field(
        default=3, ge=1, description="Alternations of floor fit and contact detection."
    )


#: Highest output rate in Hz: the BVH frame times reach 10 kHz, the robot's control runs at
#: 50 Hz; a rate of 1e9 asked for billions of frames (25 GiB before anything failed).
MAX_FPS = 1000.0


class PreprocessConfig(_Model):
    """How a BVH clip becomes a :class:`HumanMotion`."""

    fps: Annotated[float, Field(gt=0, le=MAX_FPS)] | None = Field(
        default=None, description="Output rate in Hz; None uses the robot profile's motion_fps."
    )
    scale: Literal["leg"] | PositiveFloat = Field(
        default="leg",
        description="'leg': robot leg length (hip-knee-ankle at the default pose) / human leg "
        "length (median of hip-knee + knee-ankle); or a fixed factor.",
    )
    heading_window_s: float = Field(
        default=0.5, gt=0, description="Initial span in s over which the facing is averaged."
    )
    reference_frame_speed: PositiveFloat | None = Field(
        default=15.0,
        description="Drop leading frames from which a joint (relative to the pelvis) moves to "
        "the next frame faster than this many m/s (a T-pose put before the motion); None keeps "
        "every frame.",
    )
    contact: ContactConfig = Field(
        default_factory=ContactConfig, description="Foot contact detection."
    )
    floor: FloorConfig = Field(default_factory=FloorConfig, description="Floor estimation.")
    mirror: bool = Field(
        default=False,
        description="Also produce the left-right mirrored copy (load_human_motions).",
    )


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class Preprocessed:
    """A preprocessed clip and what was removed from it on the way."""

    human: HumanMotion
    floor: FloatArray
    """(T,) floor height in m (scaled frame) subtracted at each frame."""
    dropped_frames: int
    """Leading source frames dropped as reference (T-pose) frames."""

    @property
    def floor_drift(self) -> float:
        """Floor height change in m from the first to the last frame."""
        return float(self.floor[-1] - self.floor[0])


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


# --------------------------------------------------------------------------- runs


def _runs(mask: BoolArray) -> tuple[IntArray, IntArray, BoolArray]:
    """Start, length and value of each run of equal values of a 1-D mask."""
    if mask.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0, dtype=np.bool_)
    starts = np.concatenate([[0], np.flatnonzero(mask[1:] != mask[:-1]) + 1]).astype(np.int64)
    lengths = np.diff(np.concatenate([starts, [mask.size]])).astype(np.int64)
    return starts, lengths, mask[starts]


def _set_runs(mask: BoolArray, pick: BoolArray, starts: IntArray, lengths: IntArray) -> BoolArray:
    """``mask`` with the picked runs inverted."""
    out = mask.copy()
    change = np.zeros(mask.size + 1, dtype=np.int64)
    np.add.at(change, starts[pick], 1)
    np.add.at(change, starts[pick] + lengths[pick], -1)
    flip = np.cumsum(change[:-1]) > 0
    out[flip] = ~out[flip]
    return out


def clean_runs(mask: BoolArray, min_on: int, min_off: int) -> BoolArray:
    """Fill interior False gaps shorter than ``min_off``, then drop True runs shorter than
    ``min_on`` (1-D)."""
    starts, lengths, values = _runs(mask)
    interior = (starts > 0) & (starts + lengths < mask.size)
    mask = _set_runs(mask, ~values & interior & (lengths < min_off), starts, lengths)
    starts, lengths, values = _runs(mask)
    return _set_runs(mask, values & (lengths < min_on), starts, lengths)


def hysteresis(strict: BoolArray, loose: BoolArray) -> BoolArray:
    """(T, ...) True from a frame where ``strict`` holds while ``loose`` keeps holding."""
    state = np.where(strict, 1, np.where(loose, -1, 0))
    index = np.arange(state.shape[0]).reshape((-1,) + (1,) * (state.ndim - 1))
    last = np.maximum.accumulate(np.where(state >= 0, index, 0), axis=0)
    settled = np.take_along_axis(state, last, axis=0)
    return np.asarray(settled == 1, dtype=np.bool_)


# --------------------------------------------------------------------------- contacts


def detect_contacts(heights: FloatArray, speeds: FloatArray, config: ContactConfig) -> BoolArray:
    """(T, F) contacts from sole heights above the floor (m) and foot speeds (m/s)."""
    strict = (heights < config.height_on) & (speeds < config.speed_on)
    loose = (heights < config.height_off) & (speeds < config.speed_off)
    held = hysteresis(strict, loose)
    cleaned = [
        clean_runs(held[:, f], config.min_contact_frames, config.min_flight_frames)
        for f in range(held.shape[1])
    ]
    return np.stack(cleaned, axis=1)


def _speeds(points: FloatArray, fps: float) -> FloatArray:
    """(T, ...) speeds in m/s of (T, ..., D) points (central differences)."""
    if points.shape[0] < 2:
        return np.zeros(points.shape[:-1])
    speed: FloatArray = np.linalg.norm(np.gradient(points, axis=0), axis=-1) * fps
    return speed


def rest_speeds(points: FloatArray, fps: float) -> FloatArray:
    """(T, ...) the smaller of the backward and forward speeds in m/s of (T, ..., 3) points.

    A point that stops at frame t (or starts moving after it) has rest speed 0 there, so
    contact edges are not blurred by a frame as with central differences.
    """
    if points.shape[0] < 2:
        return np.zeros(points.shape[:-1])
    step = np.linalg.norm(np.diff(points, axis=0), axis=-1) * fps
    backward = np.concatenate([step[:1], step])
    forward = np.concatenate([step, step[-1:]])
    result: FloatArray = np.minimum(backward, forward)
    return result


# --------------------------------------------------------------------------- floor


def _tricube(half_width: float) -> tuple[FloatArray, FloatArray]:
    reach = max(int(np.ceil(half_width)), 1)
    u = np.arange(-reach, reach + 1, dtype=np.float64)
    weights = np.clip(1.0 - np.abs(u / max(half_width, 1.0)) ** 3, 0.0, None) ** 3
    return u, weights


def _local_linear(weights: FloatArray, values: FloatArray, half_width: float) -> FloatArray:
    """(T,) local-linear fit at every frame of (T, F) samples with (T, F) weights."""
    u, kernel = _tricube(half_width)
    reach = (u.size - 1) // 2
    w = np.pad(weights.sum(axis=1), reach)
    wy = np.pad((weights * values).sum(axis=1), reach)
    win_w = sliding_window_view(w, u.size)
    win_wy = sliding_window_view(wy, u.size)
    s0, s1, s2 = win_w @ kernel, win_w @ (u * kernel), win_w @ (u * u * kernel)
    sy, suy = win_wy @ kernel, win_wy @ (u * kernel)
    det = s0 * s2 - s1 * s1
    good = det > 1e-9 * np.maximum(s0 * s2, 1e-300)
    local = np.where(s0 > 0, sy / np.where(s0 > 0, s0, 1.0), np.nan)
    fit = np.where(good, (s2 * sy - s1 * suy) / np.where(good, det, 1.0), local)
    return _fill_gaps(fit)


def _fill_gaps(values: FloatArray) -> FloatArray:
    """NaNs replaced by linear interpolation (constant beyond the ends)."""
    ok = np.isfinite(values)
    if ok.all() or not ok.any():
        return values
    t = np.arange(values.size)
    filled: FloatArray = np.interp(t, t[ok], values[ok])
    return filled


def _bisquare(residuals: FloatArray, weights: FloatArray) -> FloatArray:
    """Robustness weights of LOWESS from the residuals of the weighted samples."""
    scale = np.median(np.abs(residuals[weights > 0])) if (weights > 0).any() else 0.0
    if scale <= _MIN_RESIDUAL:
        return weights
    r = residuals / (_BISQUARE_C * scale)
    robust: FloatArray = weights * np.clip(1.0 - r * r, 0.0, None) ** 2
    return robust


def fit_floor(
    soles: FloatArray, contacts: BoolArray, fps: float, config: FloorConfig
) -> FloatArray:
    """(T,) floor height through (T, F) sole heights at contact frames."""
    if not contacts.any():
        return np.full(soles.shape[0], float(np.percentile(soles, 5)))
    if config.model == "constant":
        return np.full(soles.shape[0], float(np.median(soles[contacts])))
    weights = contacts.astype(np.float64)
    floor = _local_linear(weights, soles, config.bandwidth_s * fps)
    for _ in range(_ROBUST_ITERATIONS):
        robust = _bisquare(soles - floor[:, None], weights)
        floor = _local_linear(robust, soles, config.bandwidth_s * fps)
    return floor


def _joint_offsets(heights: FloatArray, contacts: BoolArray, clearance: float) -> FloatArray:
    """(F, J) height of each foot joint above the sole when flat (from contact frames)."""
    above = heights - heights.min(axis=2, keepdims=True)
    offsets = np.empty(heights.shape[1:])
    for f in range(heights.shape[1]):
        rows = above[contacts[:, f], f] if contacts[:, f].any() else above[:, f]
        offsets[f] = np.median(rows, axis=0)
    return offsets + clearance


def floor_and_contacts(
    feet: FloatArray, fps: float, config: PreprocessConfig
) -> tuple[FloatArray, BoolArray, FloatArray]:
    """Floor (T,), contacts (T, F) and sole heights above the floor (T, F).

    ``feet`` (T, F, J, 3): for each foot, the positions of its contact joints.
    The sole height of a foot is min over its joints of (joint height - the joint's
    height above the sole when flat); contact needs a low sole and a slow foot
    (the slowest of its joints).
    """
    heights = feet[..., 2]
    speeds = rest_speeds(feet, fps).min(axis=2)
    contacts = speeds < config.contact.speed_on
    for _ in range(config.floor.iterations):
        soles = (heights - _joint_offsets(heights, contacts, config.floor.clearance)).min(axis=2)
        floor = fit_floor(soles, contacts, fps, config.floor)
        above = soles - floor[:, None]
        contacts = detect_contacts(above, speeds, config.contact)
    return floor, contacts, above


# --------------------------------------------------------------------------- pipeline


def _skeleton(
    skeleton: SkeletonProfile | str | Path | None, names: Sequence[str], source: str
) -> SkeletonProfile:
    if skeleton is None:
        return detect_skeleton(names, source=source)
    if isinstance(skeleton, SkeletonProfile):
        return skeleton
    return load_skeleton_profile(skeleton)


def _foot_joints(profile: RobotProfile, joints: Sequence[str], source: str) -> list[list[int]]:
    """Per foot (FEET order), the columns of its contact joints (all feet alike)."""
    mapping = profile.retarget.foot_contact
    columns = []
    for side in FEET:
        names = [n for n in getattr(mapping, side).human if n in joints]
        if not names:
            raise InputError(
                f"{source}: none of retarget.foot_contact.{side}.human "
                f"{getattr(mapping, side).human} of robot profile '{profile.name}' is mapped by "
                "the skeleton profile"
            )
        columns.append([joints.index(n) for n in names])
    if len({len(c) for c in columns}) != 1:
        raise InputError(
            f"{source}: the feet have different numbers of contact joints mapped "
            f"({[len(c) for c in columns]}); expected the same joints on both sides"
        )
    return columns


def _semantic_positions(
    path: Path, skeleton: SkeletonProfile | str | Path | None
) -> tuple[FloatArray, tuple[str, ...], SkeletonProfile, float]:
    clip = parse_bvh(path)
    profile = _skeleton(skeleton, clip.joint_names, str(path))
    if clip.n_frames < MIN_FRAMES:
        raise InputError(
            f"{path}: {clip.n_frames} frame(s); retargeting needs at least {MIN_FRAMES} "
            "(velocities and foot contacts are differences between frames)"
        )
    index = profile.resolve(clip.joint_names, str(path))
    joints = tuple(n for n in SEMANTIC_JOINTS if n in index)
    world = world_positions(clip, profile)[:, [index[n] for n in joints]]
    return world, joints, profile, clip.fps


def _scale_factor(
    positions: FloatArray, joints: Sequence[str], robot: RobotProfile, config: PreprocessConfig
) -> float:
    if config.scale == "leg":
        human = leg_length(positions, joints)
        if not np.isfinite(human) or human < 1e-6:
            raise InputError(
                f"the human legs (hip-knee-ankle) have zero length ({human:.3g} m): the BVH's "
                "leg OFFSETs are zero; expected a skeleton with bone lengths"
            )
        return robot_leg_length(robot) / human
    return float(config.scale)


def preprocess_clip(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> Preprocessed:
    """Preprocess one BVH clip (steps in the module docstring), keeping the floor it removed."""
    path = Path(path)
    config = PreprocessConfig() if config is None else config
    robot = load_robot_profile(robot_profile) if isinstance(robot_profile, str) else robot_profile
    fps = robot.physics.motion_fps if config.fps is None else config.fps
    world, joints, profile, source_fps = _semantic_positions(path, skeleton)
    dropped = _reference_frames(
        world, joints.index("pelvis"), source_fps, config.reference_frame_speed
    )
    positions = resample(world[dropped:], source_fps, fps)
    yaw = initial_yaw(positions, joints, round(config.heading_window_s * fps))
    positions = rotate_z(positions, -yaw)
    positions[..., :2] -= positions[0, joints.index("pelvis"), :2]
    try:
        scale = _scale_factor(positions, joints, robot, config)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    positions = positions * scale
    feet = _foot_joints(robot, joints, str(path))
    floor, contacts, _ = floor_and_contacts(positions[:, feet], fps, config)
    positions[..., 2] -= floor[:, None]
    human = HumanMotion(
        name=path.stem,
        source=str(path),
        skeleton=profile.name,
        mirrored=False,
        fps=float(fps),
        joints=joints,
        positions=positions,
        contacts=contacts,
        scale=scale,
        source_fps=float(source_fps),
    )
    return Preprocessed(human=human, floor=floor, dropped_frames=dropped)


def load_human_motion(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> HumanMotion:
    """The preprocessed clip (never mirrored; see :func:`load_human_motions`)."""
    return preprocess_clip(path, robot_profile, skeleton, config).human


def load_human_motions(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> tuple[HumanMotion, ...]:
    """The clip, followed by its mirror when ``config.mirror`` is set."""
    config = PreprocessConfig() if config is None else config
    human = load_human_motion(path, robot_profile, skeleton, config)
    return (human, mirror(human)) if config.mirror else (human,)


# --------------------------------------------------------------------------- mirror


def _swap_side(name: str) -> str:
    if name.startswith(_LEFT):
        return _RIGHT + name[len(_LEFT) :]
    if name.startswith(_RIGHT):
        return _LEFT + name[len(_RIGHT) :]
    return name


def mirror(human: HumanMotion) -> HumanMotion:
    """Left-right mirror: y negated, left_/right_ joints and contact columns swapped.

    Exact and an involution: ``mirror(mirror(h))`` equals ``h`` bit for bit.
    """
    try:
        order = [human.joints.index(_swap_side(n)) for n in human.joints]
    except ValueError:
        raise InputError(
            f"{human.source}: cannot mirror: every left_/right_ joint needs its counterpart "
            f"(joints: {', '.join(human.joints)})"
        ) from None
    positions = human.positions[:, order].copy()
    positions[..., 1] = -positions[..., 1]
    name = human.name
    name = name[: -len(MIRROR_SUFFIX)] if human.mirrored else name + MIRROR_SUFFIX
    return replace(
        human,
        name=name,
        mirrored=not human.mirrored,
        positions=positions,
        contacts=human.contacts[:, ::-1].copy(),
    )


# --------------------------------------------------------------------------- metrics


def source_foot_skate(
    human: HumanMotion, foot_joints: Mapping[str, Sequence[str]] | None = None
) -> FloatArray:
    """(2,) per foot (FEET order) median horizontal speed in m/s while in contact; NaN if never.

    The foot point is the mean of ``foot_joints[side]`` (default: its ankle and toe, those
    present), in the scaled frame, so it compares with the robot's foot skate.
    """
    result = np.full(len(FEET), np.nan)
    for f, side in enumerate(FEET):
        names = foot_joints[side] if foot_joints else (f"{side}_ankle", f"{side}_toe")
        cols = [human.joints.index(n) for n in names if n in human.joints]
        in_contact = human.contacts[:, f]
        if not cols or not in_contact.any():
            continue
        point = human.positions[:, cols, :2].mean(axis=1)
        result[f] = float(np.median(_speeds(point, human.fps)[in_contact]))
    return result


__all__ = [
    "MIRROR_SUFFIX",
    "ContactConfig",
    "FloorConfig",
    "PreprocessConfig",
    "Preprocessed",
    "clean_runs",
    "detect_contacts",
    "fit_floor",
    "floor_and_contacts",
    "hysteresis",
    "initial_yaw",
    "leg_length",
    "load_human_motion",
    "load_human_motions",
    "mirror",
    "preprocess_clip",
    "resample",
    "rest_speeds",
    "robot_leg_length",
    "rotate_z",
    "source_foot_skate",
]
