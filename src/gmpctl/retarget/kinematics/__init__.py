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

from gmpctl.retarget.kinematics.fk import forward_kinematics, point_positions
from gmpctl.retarget.kinematics.jacobians import (
    JacobianPattern,
    combination_jacobians,
    combination_pattern,
    combination_values,
    jacobian_pattern,
    point_jacobians,
)
from gmpctl.retarget.kinematics.points import FootGeometry, PointSet, foot_geometry_from_offsets
from gmpctl.retarget.kinematics.pose import (
    BASE_DOF,
    Pose,
    quat_to_rotation,
    rotation_to_quat,
    so3_exp,
    so3_left_jacobian_inverse,
    so3_log,
)
from gmpctl.retarget.kinematics.robot import (
    RobotKinematics,
    load_robot_kinematics,
    pinocchio_points_and_jacobians,
)

__all__ = [
    "BASE_DOF",
    "FootGeometry",
    "JacobianPattern",
    "PointSet",
    "Pose",
    "RobotKinematics",
    "combination_jacobians",
    "combination_pattern",
    "combination_values",
    "foot_geometry_from_offsets",
    "forward_kinematics",
    "jacobian_pattern",
    "load_robot_kinematics",
    "pinocchio_points_and_jacobians",
    "point_jacobians",
    "point_positions",
    "quat_to_rotation",
    "rotation_to_quat",
    "so3_exp",
    "so3_left_jacobian_inverse",
    "so3_log",
]
