"""The one owner of the motion feature layout ``m_t`` (the prior's state, and every later
stage's view of a reference frame).

Per frame ``t``, in this order (the heading frame of frame ``t``: origin at the base,
z up, x the base's forward axis projected on the ground, :mod:`gmpctl.core.heading`):

============  =====  ======  ================================================================
block         size   unit    meaning
============  =====  ======  ================================================================
``height``    1      m       base height above the world floor (world z of the base)
``roll_pitch`` 2     rad     base roll and pitch relative to the heading frame (ZYX Euler:
                             ``q = yaw * pitch * roll``), so a full base orientation is
                             rebuilt from them and the integrated yaw
``v_base``    3      m/s     base linear velocity, heading frame
``w_base``    3      rad/s   base angular velocity, heading frame (z is the yaw rate)
``q``         J      rad     active joint angles, ``Motion.joint_names`` order
``p_key``     3K     m       keypoint positions minus the base position, heading frame,
                             keypoint-major (``k0.x, k0.y, k0.z, k1.x, ...``)
``v_key``     3K     m/s     keypoint world velocities minus the base linear velocity,
                             heading frame, keypoint-major (central finite differences of
                             the keypoint positions)
============  =====  ======  ================================================================

Base height, roll and pitch are carried explicitly (not derived from the keypoints).
The features are invariant to a rotation of the whole motion about world z and to a
horizontal translation. :func:`features_to_motion` rebuilds a world-frame
:class:`~gmpctl.core.motion.Motion` by integrating the heading-frame base velocities
(trapezoidal rule) from a start position and yaw; foot contacts, which are not in the
features, are estimated from the foot keypoints (:func:`estimate_contacts`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.heading import (
    quat_conjugate,
    quat_multiply,
    rotate_from_heading,
    rotate_into_heading,
    yaw_from_quat,
    yaw_quat,
)
from gmpctl.core.motion import META_PROFILE, Motion

FloatArray = npt.NDArray[np.float64]

#: Bump when the layout (order, meaning or units of any feature) changes.
LAYOUT_VERSION = 1

#: Foot contact estimate: a foot touches when its keypoint is within this height of its
#: lowest height in the motion and moves slower than :data:`CONTACT_SPEED` horizontally.
CONTACT_HEIGHT = 0.04
CONTACT_SPEED = 0.6

#: Smallest standard deviation used to normalise a feature (constant features).
MIN_STD = 1e-3

_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class FeatureLayout:
    """Names, slices and units of ``m_t`` for one robot description."""

    joint_names: tuple[str, ...]
    keypoint_names: tuple[str, ...]
    foot_names: tuple[str, ...]
    fps: float
    profile: str = ""

    @property
    def blocks(self) -> tuple[tuple[str, int, str], ...]:
        """``(block, size, unit)`` in feature order."""
        j, k = len(self.joint_names), len(self.keypoint_names)
        return (
            ("height", 1, "m"),
            ("roll_pitch", 2, "rad"),
            ("v_base", 3, "m/s"),
            ("w_base", 3, "rad/s"),
            ("q", j, "rad"),
            ("p_key", 3 * k, "m"),
            ("v_key", 3 * k, "m/s"),
        )

    @property
    def slices(self) -> dict[str, slice]:
        """Block name -> slice of the feature vector."""
        out: dict[str, slice] = {}
        start = 0
        for name, size, _ in self.blocks:
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def command_index(self) -> list[int]:
        """Feature indices of the commanded quantities, in command order (vx, vy, yaw rate:
        the base's heading-frame velocity and yaw rate; :mod:`gmpctl.core.commands`)."""
        s = self.slices
        return [s["v_base"].start, s["v_base"].start + 1, s["w_base"].start + 2]

    @property
    def dim(self) -> int:
        """Length ``D`` of a feature vector."""
        return sum(size for _, size, _ in self.blocks)

    @property
    def names(self) -> list[str]:
        """One name per feature, e.g. ``v_base.x``, ``q.left_knee``, ``p_key.head.z``."""
        keys = [f"{k}.{a}" for k in self.keypoint_names for a in _AXES]
        return [
            "height",
            "roll",
            "pitch",
            *(f"v_base.{a}" for a in _AXES),
            *(f"w_base.{a}" for a in _AXES),
            *(f"q.{n}" for n in self.joint_names),
            *(f"p_key.{n}" for n in keys),
            *(f"v_key.{n}" for n in keys),
        ]

    @property
    def units(self) -> list[str]:
        """One unit per feature, aligned with :attr:`names`."""
        return [unit for _, size, unit in self.blocks for _ in range(size)]

    def to_dict(self) -> dict[str, Any]:
        """JSON description (for manifests and artifacts)."""
        return {
            "layout_version": LAYOUT_VERSION,
            "fps": self.fps,
            "profile": self.profile,
            "joint_names": list(self.joint_names),
            "keypoint_names": list(self.keypoint_names),
            "foot_names": list(self.foot_names),
            "dim": self.dim,
            "blocks": [
                {"name": n, "start": self.slices[n].start, "size": s, "unit": u}
                for n, s, u in self.blocks
            ],
            "frame": "heading frame of each frame (yaw-only, origin at the base)",
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FeatureLayout:
        """Inverse of :meth:`to_dict`; refuses other layout versions."""
        if data.get("layout_version") != LAYOUT_VERSION:
            raise InputError(
                f"feature layout version {data.get('layout_version')!r}; "
                f"expected {LAYOUT_VERSION} (re-fit the prior)"
            )
        return cls(
            joint_names=tuple(data["joint_names"]),
            keypoint_names=tuple(data["keypoint_names"]),
            foot_names=tuple(data["foot_names"]),
            fps=float(data["fps"]),
            profile=str(data.get("profile", "")),
        )

    @classmethod
    def of(cls, motion: Motion) -> FeatureLayout:
        """The layout of ``motion``'s robot description."""
        return cls(
            joint_names=motion.joint_names,
            keypoint_names=motion.keypoint_names,
            foot_names=motion.foot_names,
            fps=motion.fps,
            profile=motion.metadata.get(META_PROFILE, ""),
        )

    def check(self, motion: Motion, label: str = "motion") -> None:
        """Raise ``InputError`` unless ``motion`` matches this layout."""
        other = FeatureLayout.of(motion)
        for field in ("joint_names", "keypoint_names", "foot_names", "fps"):
            if getattr(other, field) != getattr(self, field):
                raise InputError(
                    f"{label}: {field} {getattr(other, field)!r} differs from the feature "
                    f"layout's {getattr(self, field)!r}; expected motion of the same robot"
                )


def roll_pitch(base_quat: npt.ArrayLike) -> FloatArray:
    """``(T, 2)`` roll and pitch (rad) of wxyz quaternions relative to their heading."""
    quat = np.asarray(base_quat, dtype=np.float64)
    local = quat_multiply(quat_conjugate(yaw_quat(yaw_from_quat(quat))), quat)
    w, x, y, z = np.moveaxis(local, -1, 0)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    return np.stack((roll, pitch), axis=-1)


def quat_from_yaw_roll_pitch(yaw: FloatArray, roll: FloatArray, pitch: FloatArray) -> FloatArray:
    """wxyz quaternions ``yaw * pitch * roll`` (ZYX Euler), shape ``(..., 4)``."""
    zero = np.zeros_like(roll)
    q_roll = np.stack((np.cos(roll / 2), np.sin(roll / 2), zero, zero), axis=-1)
    q_pitch = np.stack((np.cos(pitch / 2), zero, np.sin(pitch / 2), zero), axis=-1)
    return quat_multiply(yaw_quat(yaw), quat_multiply(q_pitch, q_roll))


def motion_to_features(motion: Motion) -> FloatArray:
    """``(T, D)`` features of ``motion`` in :class:`FeatureLayout` order (float64)."""
    quat = motion.base_quat
    n = motion.n_frames
    rel = motion.keypoint_pos - motion.base_pos[:, None, :]
    if n > 1:
        key_vel = np.gradient(motion.keypoint_pos, 1.0 / motion.fps, axis=0)
    else:
        key_vel = np.zeros_like(motion.keypoint_pos)
    key_vel = key_vel - motion.base_lin_vel[:, None, :]
    return np.concatenate(
        (
            motion.base_pos[:, 2:3],
            roll_pitch(quat),
            rotate_into_heading(motion.base_lin_vel, quat),
            rotate_into_heading(motion.base_ang_vel, quat),
            motion.joint_pos,
            rotate_into_heading(rel, quat).reshape(n, -1),
            rotate_into_heading(key_vel, quat).reshape(n, -1),
        ),
        axis=1,
    )


def _check_features(features: npt.ArrayLike, layout: FeatureLayout) -> FloatArray:
    arr = np.asarray(features, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != layout.dim or arr.shape[0] < 1:
        raise InputError(f"features: shape {arr.shape}; expected (T, {layout.dim}) with T >= 1")
    if not np.isfinite(arr).all():
        raise InputError("features: non-finite values; expected finite features")
    return arr


def integrate_base(
    v_heading: FloatArray,
    yaw_rate: FloatArray,
    fps: float,
    start_xy: Sequence[float] = (0.0, 0.0),
    start_yaw: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Base ``(T, 2)`` xy positions and ``(T,)`` yaws from heading-frame velocities.

    Trapezoidal rule: the yaw integrates ``yaw_rate``; the xy position integrates the
    world-frame horizontal velocity ``R(yaw_t) v_heading[t, :2]``.
    """
    dt = 1.0 / fps
    yaw = start_yaw + np.concatenate(([0.0], np.cumsum((yaw_rate[1:] + yaw_rate[:-1]) * dt / 2)))
    cos, sin = np.cos(yaw), np.sin(yaw)
    vx, vy = v_heading[:, 0], v_heading[:, 1]
    world = np.stack((cos * vx - sin * vy, sin * vx + cos * vy), axis=-1)
    steps = (world[1:] + world[:-1]) * dt / 2
    xy = np.asarray(start_xy, dtype=np.float64) + np.concatenate(
        (np.zeros((1, 2)), np.cumsum(steps, axis=0)), axis=0
    )
    return xy, yaw


def estimate_contacts(
    keypoint_pos: FloatArray, keypoint_names: Sequence[str], foot_names: Sequence[str], fps: float
) -> npt.NDArray[np.bool_]:
    """``(T, F)`` contact estimate: foot keypoint low (within ``CONTACT_HEIGHT`` of its
    minimum over the motion) and slow (horizontal speed below ``CONTACT_SPEED``)."""
    index = [list(keypoint_names).index(f) for f in foot_names]
    feet = keypoint_pos[:, index, :]
    height = feet[..., 2]
    low = height <= height.min(axis=0, keepdims=True) + CONTACT_HEIGHT
    if feet.shape[0] < 2:
        return low
    speed = np.linalg.norm(np.gradient(feet[..., :2], 1.0 / fps, axis=0), axis=-1)
    result: npt.NDArray[np.bool_] = low & (speed < CONTACT_SPEED)
    return result


def features_to_motion(
    features: npt.ArrayLike,
    layout: FeatureLayout,
    *,
    start_xy: Sequence[float] = (0.0, 0.0),
    start_yaw: float = 0.0,
    metadata: dict[str, str] | None = None,
) -> Motion:
    """A world-frame :class:`Motion` from ``(T, D)`` features (see the module docstring)."""
    feat = _check_features(features, layout)
    s = layout.slices
    n = feat.shape[0]
    v_head, w_head = feat[:, s["v_base"]], feat[:, s["w_base"]]
    xy, yaw = integrate_base(v_head, w_head[:, 2], layout.fps, start_xy, start_yaw)
    rp = feat[:, s["roll_pitch"]]
    quat = quat_from_yaw_roll_pitch(yaw, rp[:, 0], rp[:, 1])
    base_pos = np.concatenate((xy, feat[:, s["height"]]), axis=1)
    heading = yaw_quat(yaw)
    k = len(layout.keypoint_names)
    rel = rotate_from_heading(feat[:, s["p_key"]].reshape(n, k, 3), heading)
    keypoints = base_pos[:, None, :] + rel
    meta = {META_PROFILE: layout.profile} if layout.profile else {}
    return Motion(
        fps=layout.fps,
        joint_names=layout.joint_names,
        keypoint_names=layout.keypoint_names,
        foot_names=layout.foot_names,
        base_pos=base_pos,
        base_quat=quat,
        joint_pos=feat[:, s["q"]],
        base_lin_vel=rotate_from_heading(v_head, heading),
        base_ang_vel=rotate_from_heading(w_head, heading),
        keypoint_pos=keypoints,
        foot_contact=estimate_contacts(
            keypoints, layout.keypoint_names, layout.foot_names, layout.fps
        ),
        metadata={**meta, **(metadata or {})},
    )


@dataclass(frozen=True)
class Normalisation:
    """Per-feature mean and standard deviation fitted on training frames."""

    mean: FloatArray
    std: FloatArray

    @classmethod
    def fit(cls, frames: npt.ArrayLike) -> Normalisation:
        """Statistics of ``(N, D)`` frames; std floored at :data:`MIN_STD`."""
        arr = np.asarray(frames, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[0] < 2:
            raise InputError(f"normalisation: frames {arr.shape}; expected (N, D) with N >= 2")
        return cls(arr.mean(axis=0), np.maximum(arr.std(axis=0), MIN_STD))

    def normalise(self, frames: FloatArray) -> FloatArray:
        result: FloatArray = (frames - self.mean) / self.std
        return result

    def denormalise(self, frames: FloatArray) -> FloatArray:
        result: FloatArray = frames * self.std + self.mean
        return result


def stride_velocity(
    features: FloatArray, layout: FeatureLayout, half_window_s: float
) -> FloatArray:
    """``(T, 3)`` stride-level (vx, vy, yaw rate) of a clip's raw ``features (T, D)``: the
    heading-frame base velocity averaged over a centred window of +-``half_window_s``
    (edges padded with the end frames). The pelvis velocity swings within every stride;
    a velocity command is a stride-level quantity."""
    vel = features[:, list(layout.command_index)]
    half = max(1, round(half_window_s * layout.fps))
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    padded = np.pad(vel, ((half, half), (0, 0)), mode="edge")
    return np.stack([np.convolve(padded[:, c], kernel, mode="valid") for c in range(3)], axis=1)
