"""Point sets on the robot (keypoints, foot collision points) and the foot geometry."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model import (
    PinocchioRobot,
    load_mujoco_model,
    mujoco_index,
)
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.retarget.human import FEET
from gmpctl.retarget.kinematics.pose import BoolArray, FloatArray, IntArray

# --------------------------------------------------------------------------- points


@dataclass(frozen=True, eq=False)
class PointSet:
    """Points rigidly attached to tree nodes (0: the base, b + 1: joint b)."""

    names: tuple[str, ...]
    node: IntArray
    """(P,) node each point is attached to."""
    local: FloatArray
    """(P, 3) position in that node's frame, m."""

    @property
    def n_points(self) -> int:
        return len(self.names)

    def concat(self, other: PointSet) -> PointSet:
        return PointSet(
            names=self.names + other.names,
            node=np.concatenate([self.node, other.node]),
            local=np.concatenate([self.local, other.local]),
        )


def _frame_point(
    robot: PinocchioRobot, frame_id: int, offset: FloatArray
) -> tuple[int, FloatArray]:
    frame = robot.model.frames[frame_id]
    placement = frame.placement
    local = np.array(placement.rotation) @ offset + np.array(placement.translation)
    return int(frame.parentJoint) - 1, local


def keypoint_set(robot: PinocchioRobot) -> PointSet:
    """The profile's keypoints, in profile order."""
    nodes, local = [], []
    for fid, offset in zip(robot.keypoint_frame_ids, robot.keypoint_local_pos, strict=True):
        node, pos = _frame_point(robot, fid, offset)
        nodes.append(node)
        local.append(pos)
    return PointSet(
        names=robot.keypoint_names,
        node=np.array(nodes, dtype=np.int64),
        local=np.array(local, dtype=np.float64).reshape(-1, 3),
    )


@dataclass(frozen=True, eq=False)
class FootGeometry:
    """Collision points of the feet: the lowest point of point i is ``z_i - radius_i``."""

    points: PointSet
    radius: FloatArray
    """(P,) radius of each point (0 for corners)."""
    foot: IntArray
    """(P,) foot of each point (0 left, 1 right, ``FEET`` order)."""
    sole: BoolArray
    """(P,) True for the sole points: lowest (within ``SOLE_TOLERANCE``) of their foot when
    the foot body is level, i.e. the points that touch the floor when the foot is flat."""


#: Height band in m above a foot's lowest point within which a point counts as a sole point.
SOLE_TOLERANCE = 1e-3


def _sole_mask(lowest: FloatArray, foot: IntArray) -> BoolArray:
    """Points within SOLE_TOLERANCE of their foot's lowest body-frame height."""
    mask = np.zeros(lowest.shape, dtype=np.bool_)
    for f in np.unique(foot):
        sel = foot == f
        mask[sel] = lowest[sel] <= lowest[sel].min() + SOLE_TOLERANCE
    return mask


def _geom_points(model: Any, geom: int) -> tuple[FloatArray, float]:
    """(n, 3) points in the geom's body frame and their radius."""
    import mujoco

    kind = int(model.geom_type[geom])
    pos = np.array(model.geom_pos[geom])
    flat = np.zeros(9)
    mujoco.mju_quat2Mat(flat, model.geom_quat[geom])
    rot = flat.reshape(3, 3)
    size = np.array(model.geom_size[geom])
    gt = mujoco.mjtGeom
    if kind == gt.mjGEOM_SPHERE:
        return pos[None, :], float(size[0])
    if kind == gt.mjGEOM_CAPSULE:
        ends = np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]])
        return pos + ends @ rot.T, float(size[0])
    aabb = np.array(model.geom_aabb[geom]).reshape(2, 3)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = aabb[0] + signs * aabb[1]
    return pos + corners @ rot.T, 0.0


def _foot_body_frame(robot: PinocchioRobot, body: str) -> int:
    import pinocchio as pin

    if not robot.model.existFrame(body, pin.FrameType.BODY):
        raise InputError(f"foot body '{body}' has no pinocchio frame")
    return int(robot.model.getFrameId(body, pin.FrameType.BODY))


def foot_geometry_from_mujoco(
    profile: RobotProfile, robot: PinocchioRobot, model: Any | None = None
) -> FootGeometry:
    """Foot collision points from the MuJoCo model's collision geoms on the foot bodies."""
    model = load_mujoco_model(profile) if model is None else model
    index = mujoco_index(profile, model)
    names: list[str] = []
    nodes: list[int] = []
    local: list[FloatArray] = []
    radius: list[float] = []
    foot: list[int] = []
    lowest: list[float] = []
    for f, body in enumerate(index.foot_body_ids):
        body_name = model.body(body).name
        frame = _foot_body_frame(robot, body_name)
        geoms = [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == body
            and (model.geom_contype[g] != 0 or model.geom_conaffinity[g] != 0)
        ]
        if not geoms:
            raise InputError(
                f"robot profile '{profile.name}': foot body '{body_name}' has no collision geom"
            )
        for g in geoms:
            pts, r = _geom_points(model, g)
            for i, p in enumerate(pts):
                node, pos = _frame_point(robot, frame, p)
                names.append(f"{FEET[f]}_geom{g}_{i}")
                nodes.append(node)
                local.append(pos)
                radius.append(r)
                foot.append(f)
                lowest.append(float(p[2]) - r)
    foot_arr = np.array(foot, dtype=np.int64)
    return FootGeometry(
        points=PointSet(
            tuple(names), np.array(nodes, dtype=np.int64), np.array(local).reshape(-1, 3)
        ),
        radius=np.array(radius, dtype=np.float64),
        foot=foot_arr,
        sole=_sole_mask(np.array(lowest), foot_arr),
    )


def foot_geometry_from_offsets(
    robot: PinocchioRobot,
    foot_bodies: Sequence[str],
    offsets: Sequence[tuple[int, tuple[float, float, float], float]],
) -> FootGeometry:
    """Foot points given as (foot, offset in the foot body frame, radius)."""
    frames = [_foot_body_frame(robot, b) for b in foot_bodies]
    foot = np.array([f for f, _, _ in offsets], dtype=np.int64)
    nodes, local = [], []
    for f, off, _ in offsets:
        node, pos = _frame_point(robot, frames[f], np.asarray(off, dtype=np.float64))
        nodes.append(node)
        local.append(pos)
    return FootGeometry(
        points=PointSet(
            tuple(f"{FEET[f]}_point{i}" for i, (f, _, _) in enumerate(offsets)),
            np.array(nodes, dtype=np.int64),
            np.array(local, dtype=np.float64).reshape(-1, 3),
        ),
        radius=np.array([r for _, _, r in offsets], dtype=np.float64),
        foot=foot,
        sole=_sole_mask(np.array([off[2] - r for _, off, r in offsets]), foot),
    )
