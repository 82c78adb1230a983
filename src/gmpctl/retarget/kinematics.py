"""Batched robot kinematics for retargeting: every frame of a clip at once, in numpy.

The kinematic tree (joint placements, axes, parents) and the keypoint frames are read
once from the pinocchio model of :func:`gmpctl.core.robot_model.load_pinocchio_model`
(locked joints already welded at their angles by ``buildReducedModel``); forward
kinematics and point Jacobians are then evaluated for all T frames together with
numpy, level by level of the tree (time-last arrays, so every product is a plain
vector operation over frames). Measured on the G1, 1,000 frames, the 21 keypoints'
positions and Jacobians (``benchmarks/retarget_solver.py --kinematics``, one core):
~7 ms here; ~35 ms for the leanest Python loop over pinocchio's
``computeJointJacobians`` + ``updateFramePlacements`` + ``getFrameJacobian`` of the 18
keypoint frames (6D frame Jacobians, before turning them into point Jacobians); ~110
ms (1 thread) / ~57 ms (2 threads) for ``mujoco.batch.Batch.forward`` + ``jac`` of the
16 keypoint bodies. So the solver uses this module everywhere; pinocchio stays the
reference the tests check positions and Jacobians against
(:func:`pinocchio_points_and_jacobians`), and MuJoCo supplies the foot geometry.

Configuration of one frame, in gmpctl conventions: base position ``p`` (3), base
rotation ``R`` (3x3, world from base) and the active joints ``q`` (J, profile order).
Tangent (the 6 + J columns of every Jacobian here):

* 0:3  base translation in the world frame, ``p <- p + dp``;
* 3:6  base rotation as a world-frame rotation vector, ``R <- exp([dw]x) R`` (rotation
  about the base origin, pinocchio's LOCAL_WORLD_ALIGNED convention);
* 6:   active joint angles, ``q <- q + dq``.

Foot geometry points (for the no-penetration constraint) come from the MuJoCo
collision geoms of the two foot bodies: sphere centres, capsule end centres (with
their radius) and box / mesh bounding-box corners (radius 0). A point's lowest
height is ``z - radius`` whatever the foot's orientation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model import (
    PinocchioRobot,
    load_mujoco_model,
    load_pinocchio_model,
    mujoco_index,
)
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.retarget.human import FEET

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Size of the base part of the tangent (translation 3 + rotation 3).
BASE_DOF = 6

_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


# --------------------------------------------------------------------------- SO(3)


def skew(v: FloatArray) -> FloatArray:
    """(..., 3, 3) cross-product matrices of (..., 3) vectors."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def so3_exp(w: FloatArray) -> FloatArray:
    """(..., 3, 3) rotation matrices of (..., 3) rotation vectors (Rodrigues)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = skew(w)
    result: FloatArray = np.eye(3) + a * k + b * (k @ k)
    return result


def so3_log(rot: FloatArray) -> FloatArray:
    """(..., 3) rotation vectors (angle <= pi) of (..., 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    flat = rot.reshape(-1, 3, 3)
    out: FloatArray = Rotation.from_matrix(flat).as_rotvec().reshape(*rot.shape[:-2], 3)
    return out


def so3_left_jacobian_inverse(phi: FloatArray) -> FloatArray:
    """(..., 3, 3) inverse left Jacobian of SO(3): d log(exp(d) exp(phi)) / d d at d = 0.

    The right one is ``so3_left_jacobian_inverse(-phi)``.
    """
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(np.where(small, 1.0, safe))),
    )
    k = skew(phi)
    result: FloatArray = np.eye(3) - 0.5 * k + coef * (k @ k)
    return result


def rotation_to_quat(rot: FloatArray) -> FloatArray:
    """(..., 4) unit wxyz quaternions (w >= 0) of (..., 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    wxyz *= np.where(wxyz[:, :1] < 0.0, -1.0, 1.0)
    result: FloatArray = wxyz.reshape(*rot.shape[:-2], 4)
    return result


def quat_to_rotation(quat: FloatArray) -> FloatArray:
    """(..., 3, 3) rotation matrices of (..., 4) wxyz quaternions."""
    from scipy.spatial.transform import Rotation

    flat = quat.reshape(-1, 4)
    result: FloatArray = Rotation.from_quat(flat[:, [1, 2, 3, 0]]).as_matrix()
    return result.reshape(*quat.shape[:-1], 3, 3)


# --------------------------------------------------------------------------- poses


@dataclass(frozen=True, eq=False)
class Pose:
    """Configurations of T frames: base position, base rotation and active joints."""

    base_pos: FloatArray
    """(T, 3) base origin in the world, m."""
    base_rot: FloatArray
    """(T, 3, 3) base rotation (world from base)."""
    joints: FloatArray
    """(T, J) active joint angles in rad, profile order."""

    @property
    def n_frames(self) -> int:
        return int(self.base_pos.shape[0])

    @property
    def n_dof(self) -> int:
        """Tangent size 6 + J."""
        return BASE_DOF + int(self.joints.shape[1])

    def retract(self, step: FloatArray) -> Pose:
        """The pose moved by a (T, 6 + J) tangent step (see the module docstring)."""
        return Pose(
            base_pos=self.base_pos + step[:, 0:3],
            base_rot=so3_exp(step[:, 3:6]) @ self.base_rot,
            joints=self.joints + step[:, BASE_DOF:],
        )

    def frames(self, index: IntArray | slice) -> Pose:
        """The sub-clip of the selected frames."""
        return Pose(self.base_pos[index], self.base_rot[index], self.joints[index])


# --------------------------------------------------------------------------- tree


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """The moving joints of the robot below its free-flyer base, parents first.

    Node 0 is the base; joint ``b`` of the tree is node ``b + 1``.
    """

    names: tuple[str, ...]
    parent_node: IntArray
    """(B,) node of each joint's parent (0: the base)."""
    place_rot: FloatArray
    """(B, 3, 3) joint placement rotation in the parent joint's frame."""
    place_pos: FloatArray
    """(B, 3) joint placement translation in the parent joint's frame."""
    axis: FloatArray
    """(B, 3) unit rotation axis in the joint's own frame."""
    active: IntArray
    """(B,) index of the joint in the active joints (profile order), -1 if held fixed."""
    fixed_angle: FloatArray
    """(B,) angle of joints held fixed (0 for active joints)."""
    levels: tuple[IntArray, ...]
    """Joints grouped by depth below the base (each level's parents are in earlier ones)."""
    n_active: int

    @property
    def n_joints(self) -> int:
        return len(self.names)


def _joint_axis(joint: Any) -> tuple[float, float, float]:
    short = joint.shortname()
    if short in _AXES:
        return _AXES[short]
    if short == "JointModelRevoluteUnaligned":
        axis = np.asarray(joint.extract().axis, dtype=np.float64)
        return (float(axis[0]), float(axis[1]), float(axis[2]))
    raise InputError(
        f"pinocchio joint type {short} is not supported by the retargeting kinematics "
        "(expected revolute hinge joints below one free-flyer base)"
    )


def kinematic_tree(robot: PinocchioRobot) -> KinematicTree:
    """The tree of ``robot``'s pinocchio model (joints 2.. below the free flyer)."""
    model = robot.model
    active = {name: i for i, name in enumerate(robot.joint_names)}
    names, parents, rots, poss, axes, act, fixed = [], [], [], [], [], [], []
    depth: list[int] = []
    for jid in range(2, model.njoints):
        parent = int(model.parents[jid])
        if parent < 1:
            raise InputError(f"pinocchio joint {model.names[jid]} is not below the free flyer")
        placement = model.jointPlacements[jid]
        names.append(str(model.names[jid]))
        parents.append(parent - 1)
        rots.append(np.array(placement.rotation))
        poss.append(np.array(placement.translation))
        axes.append(_joint_axis(model.joints[jid]))
        act.append(active.get(names[-1], -1))
        fixed.append(0.0)
        depth.append(1 if parent == 1 else depth[parent - 2] + 1)
    depth_arr = np.array(depth, dtype=np.int64)
    levels = tuple(
        np.flatnonzero(depth_arr == d).astype(np.int64) for d in range(1, int(depth_arr.max()) + 1)
    )
    missing = sorted(set(active) - set(names))
    if missing:
        raise InputError(f"active joints {missing} are not in the pinocchio model")
    return KinematicTree(
        names=tuple(names),
        parent_node=np.array(parents, dtype=np.int64),
        place_rot=np.array(rots, dtype=np.float64).reshape(-1, 3, 3),
        place_pos=np.array(poss, dtype=np.float64).reshape(-1, 3),
        axis=np.array(axes, dtype=np.float64).reshape(-1, 3),
        active=np.array(act, dtype=np.int64),
        fixed_angle=np.array(fixed, dtype=np.float64),
        levels=levels,
        n_active=len(robot.joint_names),
    )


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


# --------------------------------------------------------------------------- Jacobians


@dataclass(frozen=True, eq=False)
class JacobianPattern:
    """Where the Jacobian of point combinations v = sum_i C[v, i] p_i can be nonzero.

    A pair q = (v, b) exists when joint b moves some point of v; its lever is
    ``lever_q = A[q] . p - csum_q o_b`` (A[q, i] = C[v, i] for the points i below b).
    ``flat_*`` index the flattened (V, 3, 6 + J) Jacobian of one frame.
    """

    coef: FloatArray
    """(V, P) combination coefficients C."""
    csum: FloatArray
    """(V,) sum of each combination's coefficients."""
    joint: IntArray
    """(Q,) joint of each pair."""
    lever: FloatArray
    """(Q, P) the matrix A."""
    lever_sum: FloatArray
    """(Q,) row sums of A."""
    flat_joint: tuple[IntArray, IntArray, IntArray]
    """Per row x, y, z: flat index of each pair's entry."""
    flat_base: tuple[IntArray, ...]
    """Flat indices of the base rotation entries (rows/cols 1/3, 2/3, 0/4, 2/4, 0/5, 1/5)."""
    flat_trans: IntArray
    """Flat indices of the base translation diagonal, rows x, y, z of each combination."""
    n_dof: int

    @property
    def n_combinations(self) -> int:
        return int(self.coef.shape[0])


def _ancestors(tree: KinematicTree, node: int) -> list[int]:
    """Active joints moving a point on ``node``, from the node up."""
    out, b = [], node - 1
    while b >= 0:
        if tree.active[b] >= 0:
            out.append(b)
        b = int(tree.parent_node[b]) - 1
    return out


def combination_pattern(tree: KinematicTree, points: PointSet, coef: FloatArray) -> JacobianPattern:
    """Pattern of the combinations ``coef`` (V, P) of ``points``."""
    coef = np.asarray(coef, dtype=np.float64)
    n_dof = BASE_DOF + tree.n_active
    moved_by = [set(_ancestors(tree, int(node))) for node in points.node]
    vv, jj, rows = [], [], []
    for v in range(coef.shape[0]):
        members = np.flatnonzero(coef[v])
        joints = sorted(set().union(*(moved_by[i] for i in members)) if members.size else set())
        for b in joints:
            row = np.zeros(points.n_points)
            below = [i for i in members if b in moved_by[i]]
            row[below] = coef[v, below]
            vv.append(v)
            jj.append(b)
            rows.append(row)
    combo = np.array(vv, dtype=np.int64)
    joint = np.array(jj, dtype=np.int64)
    lever = np.array(rows, dtype=np.float64).reshape(-1, points.n_points)
    column = BASE_DOF + tree.active[joint]
    start = np.arange(coef.shape[0], dtype=np.int64) * 3 * n_dof

    def flat(r: int) -> IntArray:
        return np.asarray(combo * 3 * n_dof + r * n_dof + column, dtype=np.int64)

    pairs = ((1, 3), (2, 3), (0, 4), (2, 4), (0, 5), (1, 5))
    return JacobianPattern(
        coef=coef,
        csum=coef.sum(axis=1),
        joint=joint,
        lever=lever,
        lever_sum=lever.sum(axis=1),
        flat_joint=(flat(0), flat(1), flat(2)),
        flat_base=tuple(start + r * n_dof + c for r, c in pairs),
        flat_trans=np.concatenate([start + r * n_dof + r for r in range(3)]),
        n_dof=n_dof,
    )


def jacobian_pattern(tree: KinematicTree, points: PointSet) -> JacobianPattern:
    """Pattern of the points themselves (the identity combination)."""
    return combination_pattern(tree, points, np.eye(points.n_points))


def combination_values(fk: ForwardKinematics, pattern: JacobianPattern) -> FloatArray:
    """(T, V, 3) the combinations' values."""
    values = pattern.coef @ fk.points_t
    return np.ascontiguousarray(values.T)


def combination_jacobians(
    fk: ForwardKinematics, pattern: JacobianPattern, out: FloatArray | None = None
) -> FloatArray:
    """(T, V, 3, 6 + J) Jacobians of the combinations wrt the tangent.

    ``out``, if given, must come from an earlier call with the same pattern and frame
    count: only the entries that can be nonzero are rewritten.
    """
    n_frames = fk.points.shape[0]
    shape = (n_frames, pattern.n_combinations, 3, pattern.n_dof)
    if out is None or out.shape != shape:
        out = np.zeros(shape)
        out.reshape(n_frames, -1)[:, pattern.flat_trans] = np.tile(pattern.csum, 3)
    flat = out.reshape(n_frames, -1)
    values = pattern.coef @ fk.points_t
    d = values - pattern.csum[:, None] * fk.pos[:, 0:1]
    # e_i x d for the world-frame base rotation columns.
    for index, value in zip(
        pattern.flat_base, (-d[2], d[1], d[2], -d[0], -d[1], d[0]), strict=True
    ):
        flat[:, index] = value.T
    if pattern.joint.size:
        a = fk.axis[:, pattern.joint]
        lever = (
            pattern.lever @ fk.points_t - pattern.lever_sum[:, None] * fk.pos[:, pattern.joint + 1]
        )
        fx, fy, fz = pattern.flat_joint
        flat[:, fx] = (a[1] * lever[2] - a[2] * lever[1]).T
        flat[:, fy] = (a[2] * lever[0] - a[0] * lever[2]).T
        flat[:, fz] = (a[0] * lever[1] - a[1] * lever[0]).T
    return out


def point_jacobians(
    fk: ForwardKinematics, pattern: JacobianPattern, out: FloatArray | None = None
) -> FloatArray:
    """(T, P, 3, 6 + J) point Jacobians (``pattern`` from :func:`jacobian_pattern`)."""
    return combination_jacobians(fk, pattern, out)


# --------------------------------------------------------------------------- robot


@dataclass(frozen=True, eq=False)
class RobotKinematics:
    """Everything the retargeting solver needs to know about one robot."""

    profile: RobotProfile
    pinocchio: PinocchioRobot
    tree: KinematicTree
    keypoints: PointSet
    """The profile's keypoints, profile order."""
    feet: FootGeometry
    """Foot collision points."""
    lower: FloatArray
    """(J,) lower joint limits in rad (the model's joint ranges)."""
    upper: FloatArray
    """(J,) upper joint limits in rad."""
    default_joints: FloatArray
    """(J,) the profile's default pose."""
    foot_bodies: tuple[str, str]
    """Pinocchio body of each foot (``FEET`` order)."""

    @property
    def n_joints(self) -> int:
        return self.tree.n_active

    @property
    def n_dof(self) -> int:
        return BASE_DOF + self.tree.n_active

    def keypoint_index(self, name: str) -> int:
        try:
            return self.keypoints.names.index(name)
        except ValueError:
            raise InputError(
                f"robot profile '{self.profile.name}': '{name}' is not a keypoint; expected one "
                f"of {', '.join(self.keypoints.names)}"
            ) from None


def _foot_bodies(profile: RobotProfile, model: Any) -> tuple[str, str]:
    index = mujoco_index(profile, model)
    left, right = (str(model.body(b).name) for b in index.foot_body_ids)
    return left, right


def load_robot_kinematics(profile: RobotProfile) -> RobotKinematics:
    """Pinocchio model, tree, keypoints, foot geometry and joint limits of ``profile``."""
    robot = load_pinocchio_model(profile)
    tree = kinematic_tree(robot)
    lower, upper = robot.active_limits()
    # Only the foot bodies' collision geoms are read. Without meshes the model compiles in
    # ms instead of ~0.5 s; feet that collide through meshes need the full model.
    mj_model = load_mujoco_model(profile, scene=False, meshes=False)
    try:
        feet = foot_geometry_from_mujoco(profile, robot, mj_model)
    except InputError:
        mj_model = load_mujoco_model(profile, scene=False)
        feet = foot_geometry_from_mujoco(profile, robot, mj_model)
    return RobotKinematics(
        profile=profile,
        pinocchio=robot,
        tree=tree,
        keypoints=keypoint_set(robot),
        feet=feet,
        lower=lower,
        upper=upper,
        default_joints=robot.default_joints.copy(),
        foot_bodies=_foot_bodies(profile, mj_model),
    )


# --------------------------------------------------------------------------- reference


def pinocchio_points_and_jacobians(
    robot: PinocchioRobot,
    pose: Pose,
    frames: Sequence[int],
    local: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Reference (slow) positions (T, P, 3) and Jacobians (T, P, 3, 6 + J) via pinocchio.

    Point p is ``local[p]`` in pinocchio frame ``frames[p]``; one pinocchio call per
    frame and point (``computeJointJacobians`` + ``getFrameJacobian`` with
    LOCAL_WORLD_ALIGNED), converted to this module's tangent.
    """
    import pinocchio as pin

    model, data = robot.model, robot.data
    n_frames, n_points = pose.n_frames, len(frames)
    pos = np.empty((n_frames, n_points, 3))
    jac = np.zeros((n_frames, n_points, 3, BASE_DOF + len(robot.joint_names)))
    quats = rotation_to_quat(pose.base_rot)
    for t in range(n_frames):
        q = robot.q(pose.base_pos[t], quats[t], pose.joints[t])
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rot_b = pose.base_rot[t]
        for p, fid in enumerate(frames):
            placement = data.oMf[fid]
            lever = placement.rotation @ local[p]
            pos[t, p] = placement.translation + lever
            j6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            jp = j6[:3] - skew(lever) @ j6[3:]
            # Free-flyer v is in the base frame: dp = R v_lin; world dw = R v_ang.
            jac[t, p, :, 0:3] = jp[:, 0:3] @ rot_b.T
            jac[t, p, :, 3:6] = jp[:, 3:6] @ rot_b.T
            jac[t, p, :, BASE_DOF:] = jp[:, robot.v_idx]
    return pos, jac
