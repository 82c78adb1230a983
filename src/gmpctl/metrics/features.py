"""Per-frame features that the naturalness metrics (FID, DTW) compare.

* **J** (:func:`joint_features`): the joint angles of the motion's joints, in
  ``Motion.joint_names`` order, shape ``(T, J)``, rad.
* **K** (:func:`keypoint_features`): every keypoint's position relative to the base
  position, expressed in that frame's heading frame (:mod:`gmpctl.core.heading`), in
  ``Motion.keypoint_names`` order, flattened keypoint-major to ``(T, 3K)``
  (``k0.x, k0.y, k0.z, k1.x, ...``), m. Invariant to a global yaw rotation about z
  plus a translation of the whole motion.

Features of two motions are only comparable when both describe the same robot:
:func:`check_comparable` and :func:`check_same_profile` enforce identical joint and
keypoint names (and an equal ``metadata["profile"]`` when both motions have one).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.heading import rotate_into_heading
from gmpctl.core.motion import META_PROFILE, Motion

FloatArray = npt.NDArray[np.float64]


def joint_features(motion: Motion) -> FloatArray:
    """J features of ``motion``: joint angles ``(T, J)`` in rad (a float64 copy)."""
    return np.array(motion.joint_pos, dtype=np.float64)


def keypoint_features(motion: Motion) -> FloatArray:
    """K features of ``motion``: base-relative heading-frame keypoints ``(T, 3K)`` in m."""
    relative = motion.keypoint_pos - motion.base_pos[:, None, :]
    local = rotate_into_heading(relative, motion.base_quat)
    return np.ascontiguousarray(local.reshape(motion.n_frames, -1))


def _profile_mismatch(a: Motion, b: Motion) -> str | None:
    """What differs between the robot descriptions of ``a`` and ``b`` (None: nothing)."""
    if a.joint_names != b.joint_names:
        return f"joint_names {list(a.joint_names)} vs {list(b.joint_names)}"
    if a.keypoint_names != b.keypoint_names:
        return f"keypoint_names {list(a.keypoint_names)} vs {list(b.keypoint_names)}"
    pa, pb = a.metadata.get(META_PROFILE), b.metadata.get(META_PROFILE)
    if pa is not None and pb is not None and pa != pb:
        return f"metadata['profile'] {pa!r} vs {pb!r}"
    return None


def check_comparable(a: Motion, b: Motion, label: str) -> None:
    """Raise ``InputError`` unless ``a`` and ``b`` describe the same robot."""
    problem = _profile_mismatch(a, b)
    if problem is not None:
        raise InputError(
            f"{label}: mismatched robot profiles: {problem}; "
            "expected identical joint/keypoint names and profile"
        )


def check_same_profile(motions: Sequence[Motion], label: str = "motions") -> None:
    """Raise ``InputError`` unless every motion has the first one's robot description."""
    if not motions:
        raise InputError(f"{label}: no motions given; expected at least one")
    for index, other in enumerate(motions[1:], start=1):
        check_comparable(motions[0], other, f"{label} motion 0 vs motion {index}")


def stacked_features(motions: Sequence[Motion]) -> tuple[FloatArray, FloatArray]:
    """J and K features of all ``motions`` concatenated along frames."""
    joints = np.concatenate([joint_features(m) for m in motions], axis=0)
    keypoints = np.concatenate([keypoint_features(m) for m in motions], axis=0)
    return joints, keypoints
