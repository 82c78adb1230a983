"""The kinematic tree read off the pinocchio model: parents, joint axes and offsets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model import (
    PinocchioRobot,
)
from gmpctl.retarget.kinematics.pose import _AXES, FloatArray, IntArray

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
