"""The clip driver: :func:`retarget_clip` from the human motion to the robot trajectory, with
the base lifted out of the floor wherever it is still below."""

from __future__ import annotations

import time

import numpy as np

from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.human import HumanMotion
from gmpctl.retarget.kinematics import (
    Pose,
    RobotKinematics,
    forward_kinematics,
    rotation_to_quat,
)
from gmpctl.retarget.solver.common import FloatArray, RobotTrajectory, SolverStats
from gmpctl.retarget.solver.evaluation import _Evaluator, cost_breakdown
from gmpctl.retarget.solver.loops import _initial_pose, warm_start, whole_clip
from gmpctl.retarget.solver.problem import _Problem, _problem

# --------------------------------------------------------------------------- output


def _lowest(pb: _Problem, points: FloatArray) -> FloatArray:
    """(T, 2) lowest height of each foot's collision points."""
    geo = points[:, pb.geometry_start :]
    heights = geo[..., 2] - pb.geometry.radius
    out = np.empty((points.shape[0], 2))
    for f in range(2):
        out[:, f] = heights[:, pb.geometry.foot == f].min(axis=1)
    return out


def lift_out_of_floor(pb: _Problem, pose: Pose) -> tuple[Pose, float]:
    """Pose with the base raised where a foot point is below the floor; the largest lift."""
    points = forward_kinematics(pb.robot.tree, pose, pb.points).points
    lowest = _lowest(pb, points).min(axis=1)
    lift = np.where(lowest < 0.0, pb.config.final_clearance - lowest, 0.0)
    base = pose.base_pos.copy()
    base[:, 2] += lift
    return Pose(base, pose.base_rot, pose.joints), float(lift.max(initial=0.0))


def continuous_quaternions(rot: FloatArray) -> FloatArray:
    """(T, 4) wxyz quaternions, the first with w >= 0 and each next on the same side."""
    quat = rotation_to_quat(rot)
    if quat.shape[0] > 1:
        flips = np.sum(quat[1:] * quat[:-1], axis=1) < 0.0
        sign = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
        quat = quat * sign[:, None]
    return quat


def _trajectory(
    human: HumanMotion, pb: _Problem, pose: Pose, stats: SolverStats
) -> RobotTrajectory:
    robot = pb.robot
    keypoints = forward_kinematics(robot.tree, pose, robot.keypoints).points
    points = forward_kinematics(robot.tree, pose, pb.points).points
    return RobotTrajectory(
        name=human.name,
        fps=float(human.fps),
        joint_names=tuple(robot.profile.joints.active),
        keypoint_names=robot.keypoints.names,
        base_pos=pose.base_pos,
        base_quat=continuous_quaternions(pose.base_rot),
        joint_pos=pose.joints,
        keypoint_pos=keypoints,
        foot_clearance=_lowest(pb, points),
        stats=stats,
    )


def retarget_clip(
    human: HumanMotion, robot: RobotKinematics, config: SolverConfig | None = None
) -> RobotTrajectory:
    """Retarget one preprocessed human clip to the robot (see the module docstring)."""
    start = time.perf_counter()
    config = SolverConfig() if config is None else config
    pb = _problem(human, robot, config)
    evaluate = _Evaluator(pb)
    pose, ev = warm_start(pb, evaluate, _initial_pose(pb))
    result = whole_clip(pb, evaluate, pose, ev)
    pose, lift = lift_out_of_floor(pb, result.pose)
    final = result.evaluation if lift == 0.0 else evaluate(pose, jacobian=False, coupled=True)
    stats = SolverStats(
        warm_start_iterations=config.warm_start_iterations,
        iterations=result.iterations,
        rejected_steps=result.rejected,
        converged=result.converged,
        cost=cost_breakdown(final.costs),
        initial_cost=result.initial_cost,
        max_lift=lift,
        seconds=time.perf_counter() - start,
    )
    return _trajectory(human, pb, pose, stats)
