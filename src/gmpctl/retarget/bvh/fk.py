"""Forward kinematics of a BVH clip, in its own axes and units."""

from __future__ import annotations

import numpy as np

from gmpctl.retarget.bvh.clip import _AXIS_INDEX, BvhClip, FloatArray

# --------------------------------------------------------------------------- kinematics


def axis_rotation(axis: str, angles_deg: FloatArray) -> FloatArray:
    """(T, 3, 3) right-handed rotations by ``angles_deg`` (T,) about axis 'X', 'Y' or 'Z'."""
    theta = np.radians(angles_deg)
    c, s = np.cos(theta), np.sin(theta)
    i = _AXIS_INDEX[axis]
    j, k = (i + 1) % 3, (i + 2) % 3
    out = np.zeros((*theta.shape, 3, 3))
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_to_matrix(angles_deg: FloatArray, order: str) -> FloatArray:
    """(T, 3, 3) from (T, k) Euler angles in degrees, intrinsic in ``order`` (e.g. 'ZXY')."""
    angles = np.asarray(angles_deg, dtype=np.float64)
    result = np.broadcast_to(np.eye(3), (*angles.shape[:-1], 3, 3)).copy()
    for n, axis in enumerate(order):
        result = result @ axis_rotation(axis, angles[..., n])
    return result


def _local_transform(
    clip: BvhClip, joint: int, scale: float
) -> tuple[FloatArray | None, FloatArray]:
    """Local rotation (T, 3, 3) or None when the joint has no rotation channel, and
    local translation: (T, 3) with position channels, else the (3,) offset."""
    names = clip.channels[joint]
    values = clip.joint_channels(joint)
    rot_cols = [n for n, c in enumerate(names) if c.endswith("rotation")]
    rotation = None
    if rot_cols:
        order = "".join(names[n][0] for n in rot_cols)
        rotation = euler_to_matrix(values[:, rot_cols], order)
    offset = clip.offsets[joint] * scale
    pos_cols = [n for n, c in enumerate(names) if c.endswith("position")]
    if not pos_cols:
        return rotation, offset
    translation = np.repeat(offset[None, :], clip.n_frames, axis=0)
    for n in pos_cols:
        translation[:, _AXIS_INDEX[names[n][0]]] = values[:, n] * scale
    return rotation, translation


def forward_kinematics(clip: BvhClip, scale: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """World positions (T, J, 3) and rotations (T, J, 3, 3) of every joint and End Site.

    In the BVH's own axes; lengths are multiplied by ``scale``. An End Site has
    the world rotation of its parent.
    """
    t, j_count = clip.n_frames, clip.n_joints
    positions = np.empty((t, j_count, 3))
    rotations = np.empty((t, j_count, 3, 3))
    for j in range(j_count):
        rotation, translation = _local_transform(clip, j, scale)
        parent = int(clip.parents[j])
        if parent < 0:
            rotations[:, j] = np.eye(3) if rotation is None else rotation
            positions[:, j] = translation
            continue
        parent_rot = rotations[:, parent]
        rotations[:, j] = parent_rot if rotation is None else parent_rot @ rotation
        moved = (parent_rot @ translation[..., None])[..., 0]
        positions[:, j] = positions[:, parent] + moved
    return positions, rotations
