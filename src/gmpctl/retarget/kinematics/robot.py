"""The robot as retargeting sees it (:class:`RobotKinematics`: tree, points, feet, limits) and
its reference check against pinocchio."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model import (
    PinocchioRobot,
    load_mujoco_model,
    load_pinocchio_model,
    mujoco_index,
)
from gmpctl.core.robot_profile import RobotProfile
from gmpctl.retarget.kinematics.points import (
    FootGeometry,
    PointSet,
    foot_geometry_from_mujoco,
    keypoint_set,
)
from gmpctl.retarget.kinematics.pose import BASE_DOF, FloatArray, Pose, rotation_to_quat, skew
from gmpctl.retarget.kinematics.tree import KinematicTree, kinematic_tree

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
