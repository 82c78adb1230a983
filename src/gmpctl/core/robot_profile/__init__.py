"""Robot profiles: the one description of a humanoid that every gmpctl stage reads.

A robot profile is a TOML file (``profiles/robots/<name>.toml``) validated by
:class:`RobotProfile`. It names the robot model file, the physics and control
rates, THE ordered list of active joints (every joint vector in gmpctl for that
robot is in this order), the locked joints, keypoints, feet, the default pose,
PD gains and torque limits, command ranges, reward weights and the human ->
robot retargeting correspondence.

This module is deliberately light (pydantic + stdlib only) so that importing
it, e.g. for ``gmpctl --help``, stays fast; MuJoCo and pinocchio are only
touched by :mod:`gmpctl.core.robot_model`.
"""

from gmpctl.core.conventions import DEFAULT_PROFILE
from gmpctl.core.robot_profile.loading import (
    list_robot_profiles,
    load_robot_profile,
    parse_robot_profile,
    resolve_robot_profile_path,
    robots_dir,
)
from gmpctl.core.robot_profile.mapping import Contacts, FootContact, FootContacts, Retarget, Segment
from gmpctl.core.robot_profile.profile import TASK_SECTIONS, RobotProfile
from gmpctl.core.robot_profile.rewards import (
    GaitRewards,
    GuidanceRewards,
    RegularizationRewards,
    Rewards,
    RewardTerm,
    TaskRewards,
    TrackingTerm,
)
from gmpctl.core.robot_profile.sections import (
    HUMAN_SEMANTIC_JOINTS,
    ROBOT_PROFILE_SCHEMA_VERSION,
    ROBOTS_SUBDIR,
    Commands,
    Control,
    DefaultPose,
    Feet,
    Foot,
    GainGroup,
    HumanJoint,
    Joints,
    Keypoint,
    ModelSource,
    Pattern,
    Physics,
    Range,
    Vec3,
)

__all__ = [
    "DEFAULT_PROFILE",
    "HUMAN_SEMANTIC_JOINTS",
    "ROBOTS_SUBDIR",
    "ROBOT_PROFILE_SCHEMA_VERSION",
    "TASK_SECTIONS",
    "Commands",
    "Contacts",
    "Control",
    "DefaultPose",
    "Feet",
    "Foot",
    "FootContact",
    "FootContacts",
    "GainGroup",
    "GaitRewards",
    "GuidanceRewards",
    "HumanJoint",
    "Joints",
    "Keypoint",
    "ModelSource",
    "Pattern",
    "Physics",
    "Range",
    "RegularizationRewards",
    "Retarget",
    "RewardTerm",
    "Rewards",
    "RobotProfile",
    "Segment",
    "TaskRewards",
    "TrackingTerm",
    "Vec3",
    "list_robot_profiles",
    "load_robot_profile",
    "parse_robot_profile",
    "resolve_robot_profile_path",
    "robots_dir",
]
