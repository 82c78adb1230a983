"""Batched forward kinematics of every frame at once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gmpctl.retarget.kinematics.points import PointSet
from gmpctl.retarget.kinematics.pose import FloatArray, Pose, skew
from gmpctl.retarget.kinematics.tree import KinematicTree

# --------------------------------------------------------------------------- FK


@dataclass(frozen=True, eq=False)
class ForwardKinematics:
    """World placements of every node and the points, for T frames.

    Internals are time-last (frames contiguous), which keeps the level-by-level
    products of the tree plain vector operations.
    """

    rot: FloatArray
    """(3, 3, B + 1, T) world rotation of each node (0: base)."""
    pos: FloatArray
    """(3, B + 1, T) world origin of each node."""
    axis: FloatArray
    """(3, B, T) world rotation axis of each joint."""
    points_t: FloatArray
    """(3, P, T) world positions of the points."""
    points: FloatArray
    """(T, P, 3) world positions of the points."""


def _local_rotations(tree: KinematicTree, angles: FloatArray) -> FloatArray:
    """(3, 3, B, T) placement rotation times joint rotation (Rodrigues), per joint."""
    k = skew(tree.axis)
    a1 = tree.place_rot @ k
    a2 = a1 @ k
    s = np.sin(angles)
    c = 1.0 - np.cos(angles)

    def lay(m: FloatArray) -> FloatArray:
        return np.transpose(m, (1, 2, 0))[:, :, :, None]

    result: FloatArray = lay(tree.place_rot) + s * lay(a1) + c * lay(a2)
    return result


def _tree_angles(tree: KinematicTree, joints: FloatArray) -> FloatArray:
    """(B, T) angle of every tree joint from the (T, J) active joints."""
    angles = np.repeat(tree.fixed_angle[:, None], joints.shape[0], axis=1)
    act = tree.active >= 0
    angles[act] = joints[:, tree.active[act]].T
    return angles


def _rotate(rot: FloatArray, vec: FloatArray) -> FloatArray:
    """(3, N, T) products of (3, 3, N, T) rotations with (N, 3) vectors."""
    result: FloatArray = (
        rot[:, 0] * vec[:, 0, None] + rot[:, 1] * vec[:, 1, None] + rot[:, 2] * vec[:, 2, None]
    )
    return result


def _compose(a: FloatArray, b: FloatArray) -> FloatArray:
    """(3, 3, N, T) products a @ b of (3, 3, N, T) rotations."""
    result: FloatArray = a[:, 0:1] * b[0] + a[:, 1:2] * b[1] + a[:, 2:3] * b[2]
    return result


def forward_kinematics(tree: KinematicTree, pose: Pose, points: PointSet) -> ForwardKinematics:
    """Placements of all nodes and the positions of ``points`` for every frame."""
    n_frames, n_nodes = pose.n_frames, tree.n_joints + 1
    local = _local_rotations(tree, _tree_angles(tree, pose.joints))
    rot = np.empty((3, 3, n_nodes, n_frames))
    pos = np.empty((3, n_nodes, n_frames))
    rot[:, :, 0] = np.transpose(pose.base_rot, (1, 2, 0))
    pos[:, 0] = pose.base_pos.T
    for level in tree.levels:
        par = tree.parent_node[level]
        prot = rot[:, :, par]
        pos[:, level + 1] = pos[:, par] + _rotate(prot, tree.place_pos[level])
        rot[:, :, level + 1] = _compose(prot, local[:, :, level])
    axis = _rotate(rot[:, :, 1:], tree.axis)
    pts = pos[:, points.node] + _rotate(rot[:, :, points.node], points.local)
    return ForwardKinematics(
        rot=rot, pos=pos, axis=axis, points_t=pts, points=np.ascontiguousarray(pts.T)
    )


def point_positions(tree: KinematicTree, pose: Pose, points: PointSet) -> FloatArray:
    """(T, P, 3) world positions of ``points``."""
    return forward_kinematics(tree, pose, points).points
