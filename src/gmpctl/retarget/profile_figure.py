"""The still image of ``gmpctl profiles check --image``: a BVH rest pose (gmpctl's axes,
scaled to the robot's leg length) beside the robot's default pose, front and side views."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from gmpctl.core.robot_profile import RobotProfile

FloatArray = npt.NDArray[np.float64]

_SPACING = 0.5
"""Horizontal distance (m) of each figure from the middle of a view."""

_LINKS = tuple(
    (a, f"{side}_{b}")
    for side in ("left", "right")
    for a, b in (("chest", "shoulder"), ("pelvis", "hip"))
)
"""Lines drawn besides the retarget segments (named alike for the human and the robot)."""


def _robot_pose(robot: RobotProfile) -> dict[str, FloatArray]:
    from gmpctl.core.robot_model import load_pinocchio_model

    model = load_pinocchio_model(robot)
    points = model.keypoints(model.q())
    return dict(zip(model.keypoint_names, points, strict=True))


def _standing(points: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Points moved so the lowest stands on z = 0 with the pelvis at the origin in x, y."""
    low = min(p[2] for p in points.values())
    pelvis = points["pelvis"]
    return {k: p - np.array([pelvis[0], pelvis[1], low]) for k, p in points.items()}


def _human_scaled(world: dict[str, FloatArray], robot_leg: float) -> dict[str, FloatArray]:
    leg = np.mean(
        [
            np.linalg.norm(world[f"{s}_hip"] - world[f"{s}_knee"])
            + np.linalg.norm(world[f"{s}_knee"] - world[f"{s}_ankle"])
            for s in ("left", "right")
        ]
    )
    return {k: v * (robot_leg / max(float(leg), 1e-9)) for k, v in world.items()}


def rest_pose_figure(
    world: dict[str, FloatArray], robot: RobotProfile, path: Path, *, title: str = ""
) -> None:
    """Write the PNG at ``path``; ``world``: semantic joint -> rest position (m, gmpctl's
    axes: x forward, y left, z up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gmpctl.retarget.preprocess import robot_leg_length

    segments = [(s.human, s.robot) for s in robot.retarget.segments] + [(k, k) for k in _LINKS]
    human = _standing(_human_scaled(world, robot_leg_length(robot)))
    machine = _standing(_robot_pose(robot))
    fig, axes = plt.subplots(1, 2, figsize=(9, 5))
    for ax, (axis, label) in zip(
        axes,
        ((1, "front (+y, the left, to the right)"), (0, "side (+x, forward, to the right)")),
        strict=True,
    ):
        for points, names, shift, colour, who in (
            (human, [h for h, _ in segments], -_SPACING, "tab:blue", "human"),
            (machine, [r for _, r in segments], _SPACING, "tab:orange", robot.name),
        ):
            for a, b in names:
                if a in points and b in points:
                    xs = [points[a][axis] + shift, points[b][axis] + shift]
                    ax.plot(xs, [points[a][2], points[b][2]], color=colour, lw=2)
            for name, p in points.items():
                if name.startswith("left_"):
                    ax.plot(p[axis] + shift, p[2], "o", color=colour, ms=4)
            ax.text(shift, -0.08, who, ha="center", color=colour)
        ax.set_title(label)
        ax.set_aspect("equal")
        ax.set_ylim(-0.15, None)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title}\n(dots: the joints mapped as left)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
