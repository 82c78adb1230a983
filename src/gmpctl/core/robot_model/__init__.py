"""Robot models built from a robot profile: MuJoCo scene and pinocchio kinematics.

Heavy imports (mujoco, pinocchio) happen inside the functions so that importing
this module is cheap.

Both engines are fed the same configuration triple, in gmpctl conventions
(:mod:`gmpctl.core.conventions`): base position (3), base quaternion (4, wxyz)
and the active joint angles in the profile's joint order. :class:`MujocoIndex`
and :class:`PinocchioRobot` turn that triple into each engine's own
configuration vector (pinocchio stores the free-flyer quaternion as xyzw).
"""

from gmpctl.core.robot_model.files import FLOOR_GEOM, robot_license_path, robot_xml_path
from gmpctl.core.robot_model.index import MujocoIndex, mujoco_index
from gmpctl.core.robot_model.mujoco_model import load_mujoco_model
from gmpctl.core.robot_model.pinocchio import PinocchioRobot, joint_limits, load_pinocchio_model

__all__ = [
    "FLOOR_GEOM",
    "MujocoIndex",
    "PinocchioRobot",
    "joint_limits",
    "load_mujoco_model",
    "load_pinocchio_model",
    "mujoco_index",
    "robot_license_path",
    "robot_xml_path",
]
