"""The pipeline of one clip: from a BVH file to the :class:`HumanMotion` the solver reads."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import RobotProfile, load_robot_profile
from gmpctl.core.skeleton_profile import (
    SEMANTIC_JOINTS,
    SkeletonProfile,
    detect_skeleton,
    load_skeleton_profile,
)
from gmpctl.retarget.bvh import MIN_FRAMES, parse_bvh, world_positions
from gmpctl.retarget.human import FEET, FloatArray, HumanMotion
from gmpctl.retarget.preprocess.config import PreprocessConfig, Preprocessed
from gmpctl.retarget.preprocess.floor import floor_and_contacts
from gmpctl.retarget.preprocess.frames import (
    _reference_frames,
    initial_yaw,
    leg_length,
    resample,
    robot_leg_length,
    rotate_z,
)
from gmpctl.retarget.preprocess.mirror import mirror

# --------------------------------------------------------------------------- pipeline


def _skeleton(
    skeleton: SkeletonProfile | str | Path | None, names: Sequence[str], source: str
) -> SkeletonProfile:
    if skeleton is None:
        return detect_skeleton(names, source=source)
    if isinstance(skeleton, SkeletonProfile):
        return skeleton
    return load_skeleton_profile(skeleton)


def _foot_joints(profile: RobotProfile, joints: Sequence[str], source: str) -> list[list[int]]:
    """Per foot (FEET order), the columns of its contact joints (all feet alike)."""
    mapping = profile.retarget.foot_contact
    columns = []
    for side in FEET:
        names = [n for n in getattr(mapping, side).human if n in joints]
        if not names:
            raise InputError(
                f"{source}: none of retarget.foot_contact.{side}.human "
                f"{getattr(mapping, side).human} of robot profile '{profile.name}' is mapped by "
                "the skeleton profile"
            )
        columns.append([joints.index(n) for n in names])
    if len({len(c) for c in columns}) != 1:
        raise InputError(
            f"{source}: the feet have different numbers of contact joints mapped "
            f"({[len(c) for c in columns]}); expected the same joints on both sides"
        )
    return columns


def _semantic_positions(
    path: Path, skeleton: SkeletonProfile | str | Path | None
) -> tuple[FloatArray, tuple[str, ...], SkeletonProfile, float]:
    clip = parse_bvh(path)
    profile = _skeleton(skeleton, clip.joint_names, str(path))
    if clip.n_frames < MIN_FRAMES:
        raise InputError(
            f"{path}: {clip.n_frames} frame(s); retargeting needs at least {MIN_FRAMES} "
            "(velocities and foot contacts are differences between frames)"
        )
    index = profile.resolve(clip.joint_names, str(path))
    joints = tuple(n for n in SEMANTIC_JOINTS if n in index)
    world = world_positions(clip, profile)[:, [index[n] for n in joints]]
    return world, joints, profile, clip.fps


def _scale_factor(
    positions: FloatArray, joints: Sequence[str], robot: RobotProfile, config: PreprocessConfig
) -> float:
    if config.scale == "leg":
        human = leg_length(positions, joints)
        if not np.isfinite(human) or human < 1e-6:
            raise InputError(
                f"the human legs (hip-knee-ankle) have zero length ({human:.3g} m): the BVH's "
                "leg OFFSETs are zero; expected a skeleton with bone lengths"
            )
        return robot_leg_length(robot) / human
    return float(config.scale)


def preprocess_clip(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> Preprocessed:
    """Preprocess one BVH clip (steps in the module docstring), keeping the floor it removed."""
    path = Path(path)
    config = PreprocessConfig() if config is None else config
    robot = load_robot_profile(robot_profile) if isinstance(robot_profile, str) else robot_profile
    fps = robot.physics.motion_fps if config.fps is None else config.fps
    world, joints, profile, source_fps = _semantic_positions(path, skeleton)
    dropped = _reference_frames(
        world, joints.index("pelvis"), source_fps, config.reference_frame_speed
    )
    positions = resample(world[dropped:], source_fps, fps)
    yaw = initial_yaw(positions, joints, round(config.heading_window_s * fps))
    positions = rotate_z(positions, -yaw)
    positions[..., :2] -= positions[0, joints.index("pelvis"), :2]
    try:
        scale = _scale_factor(positions, joints, robot, config)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    positions = positions * scale
    feet = _foot_joints(robot, joints, str(path))
    floor, contacts, _ = floor_and_contacts(positions[:, feet], fps, config)
    positions[..., 2] -= floor[:, None]
    human = HumanMotion(
        name=path.stem,
        source=str(path),
        skeleton=profile.name,
        mirrored=False,
        fps=float(fps),
        joints=joints,
        positions=positions,
        contacts=contacts,
        scale=scale,
        source_fps=float(source_fps),
    )
    return Preprocessed(human=human, floor=floor, dropped_frames=dropped)


def load_human_motion(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> HumanMotion:
    """The preprocessed clip (never mirrored; see :func:`load_human_motions`)."""
    return preprocess_clip(path, robot_profile, skeleton, config).human


def load_human_motions(
    path: str | Path,
    robot_profile: RobotProfile | str,
    skeleton: SkeletonProfile | str | Path | None = None,
    config: PreprocessConfig | None = None,
) -> tuple[HumanMotion, ...]:
    """The clip, followed by its mirror when ``config.mirror`` is set."""
    config = PreprocessConfig() if config is None else config
    human = load_human_motion(path, robot_profile, skeleton, config)
    return (human, mirror(human)) if config.mirror else (human,)
