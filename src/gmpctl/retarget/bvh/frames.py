"""From a BVH's axes and units to gmpctl's world frame (z up, x forward, metres)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gmpctl.core.errors import InputError

if TYPE_CHECKING:
    from gmpctl.core.skeleton_profile import SkeletonProfile
from gmpctl.retarget.bvh.clip import _AXIS_INDEX, BvhClip, FloatArray
from gmpctl.retarget.bvh.fk import forward_kinematics

# --------------------------------------------------------------------------- world frame


def _axis_vector(axis: str, what: str) -> FloatArray:
    """Unit vector of a signed axis name such as '+z', '-x' or 'y'."""
    text = axis.strip().lower()
    sign = -1.0 if text.startswith("-") else 1.0
    letter = text.lstrip("+-")
    if letter not in ("x", "y", "z") or len(text) - len(letter) > 1:
        raise InputError(f"{what} {axis!r}: expected an axis such as 'y', '+z' or '-x'")
    vec = np.zeros(3)
    vec[_AXIS_INDEX[letter.upper()]] = sign
    return vec


def world_axes(up_axis: str, forward_axis: str | None = None) -> FloatArray:
    """(3, 3) rotation whose rows are the BVH-frame directions of world x (forward),
    y (left) and z (up). ``forward_axis`` defaults to '+z' for Y-up and '+x' for Z-up."""
    up = _axis_vector(up_axis, "up_axis")
    if forward_axis is None:
        forward_axis = "+z" if abs(up[1]) > 0 else "+x"
    forward = _axis_vector(forward_axis, "forward_axis")
    if abs(float(up @ forward)) > 0:
        raise InputError(
            f"forward_axis {forward_axis!r} is parallel to up_axis {up_axis!r}; "
            "expected an axis perpendicular to up"
        )
    left = np.cross(up, forward)
    return np.stack([forward, left, up])


def to_world(
    positions: FloatArray,
    up_axis: str,
    forward_axis: str | None = None,
    unit_scale: float = 1.0,
) -> FloatArray:
    """Positions (..., 3) from a BVH frame to gmpctl's world frame, in metres.

    ``unit_scale`` is metres per BVH unit; the result is right-handed with the
    BVH's ``forward_axis`` as world +x, ``up_axis`` as +z and up x forward as +y (left).
    """
    if not (np.isfinite(unit_scale) and unit_scale > 0.0):
        raise InputError(f"unit_scale {unit_scale!r}: expected a positive number of metres")
    axes = world_axes(up_axis, forward_axis)
    return np.asarray(positions, dtype=np.float64) @ (axes.T * unit_scale)


def rotations_to_world(
    rotations: FloatArray, up_axis: str, forward_axis: str | None = None
) -> FloatArray:
    """World rotations (..., 3, 3) re-expressed in gmpctl's axes: A @ R @ A.T.

    Both the reference frame and each joint's local axes are relabelled, so the
    BVH rest pose (identity) stays the identity.
    """
    axes = world_axes(up_axis, forward_axis)
    return axes @ np.asarray(rotations, dtype=np.float64) @ axes.T


def world_positions(clip: BvhClip, profile: SkeletonProfile) -> FloatArray:
    """(T, J, 3) joint positions in gmpctl's world frame, using a skeleton profile's
    up axis, forward axis and unit scale."""
    positions, _ = forward_kinematics(clip)
    return to_world(positions, profile.up_axis, profile.forward_axis, profile.unit_scale)
