"""The robot profile (:class:`RobotProfile`): one robot, everything gmpctl needs to know of it,
and its content views for hashing."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    Field,
    PrivateAttr,
    model_validator,
)

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile.mapping import Contacts, FootContact, Retarget
from gmpctl.core.robot_profile.rewards import Rewards
from gmpctl.core.robot_profile.sections import (
    _NAME_RE,
    Commands,
    Control,
    DefaultPose,
    Feet,
    Foot,
    GainGroup,
    Joints,
    Keypoint,
    ModelSource,
    Physics,
    _Strict,
)

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on Python 3.10 only
    pass


class RobotProfile(_Strict):
    """A validated robot profile (see ``profiles/robots/*.toml``)."""

    schema_version: Literal[1] = Field(description="Robot profile schema version.")
    name: str = Field(description="Profile name; equals the file's stem.")
    description: str = Field(description="One-line human description.")
    model: ModelSource = Field(description="Robot model file and its licence.")
    physics: Physics = Field(description="Simulation and control rates.")
    joints: Joints = Field(description="Active and locked joints.")
    keypoints: dict[str, Keypoint] = Field(min_length=1, description="Named keypoints.")
    feet: Feet = Field(description="Feet used for contact and ground height.")
    default_pose: DefaultPose = Field(description="Standing default pose.")
    control: Control = Field(description="PD gains, torque limits and action scale.")
    commands: Commands = Field(description="Velocity command ranges.")
    rewards: Rewards = Field(description="Reward weights.")
    contacts: Contacts = Field(description="Contact penalty and termination bodies.")
    retarget: Retarget = Field(description="Human -> robot retargeting correspondence.")

    _source: Path | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _cross_checks(self) -> RobotProfile:
        if not _NAME_RE.match(self.name):
            raise ValueError(f"name: '{self.name}' must be snake_case ([a-z][a-z0-9_]*)")
        active = self.joints.active
        pose = set(self.default_pose.joints)
        missing = [j for j in active if j not in pose]
        extra = sorted(pose - set(active))
        if missing or extra:
            raise ValueError(
                f"default_pose.joints: keys must equal joints.active "
                f"(missing {missing}, not active {extra})"
            )
        self._check_gains()
        self.guidance_joint_scale()  # every pattern matches a joint, no joint two
        kp_names = set(self.keypoints)
        for side in ("left", "right"):
            foot: Foot = getattr(self.feet, side)
            if foot.keypoint not in kp_names:
                raise ValueError(f"feet.{side}.keypoint: '{foot.keypoint}' is not a keypoint")
            if foot.toe is not None and foot.toe not in kp_names:
                raise ValueError(f"feet.{side}.toe: '{foot.toe}' is not a keypoint")
            contact: FootContact = getattr(self.retarget.foot_contact, side)
            if contact.robot not in kp_names:
                raise ValueError(
                    f"retarget.foot_contact.{side}.robot: '{contact.robot}' is not a keypoint"
                )
        for i, seg in enumerate(self.retarget.segments):
            for kp in seg.robot:
                if kp not in kp_names:
                    raise ValueError(f"retarget.segments.{i}.robot: '{kp}' is not a keypoint")
            if seg.human[0] == seg.human[1] or seg.robot[0] == seg.robot[1]:
                raise ValueError(f"retarget.segments.{i}: a segment needs two distinct ends")
        return self

    def guidance_joint_scale(self) -> list[float]:
        """The joint-angle guidance's factor per active joint, in joint order
        (``rewards.guidance.joint_scale``; 1 where no pattern matches)."""
        table = self.rewards.guidance.joint_scale
        for pattern in table:
            if not any(re.fullmatch(pattern, j) for j in self.joints.active):
                raise ValueError(f"rewards.guidance.joint_scale: '{pattern}' matches no joint")
        out = []
        for joint in self.joints.active:
            hits = [f for p, f in table.items() if re.fullmatch(p, joint)]
            if len(hits) > 1:
                raise ValueError(f"rewards.guidance.joint_scale: '{joint}' matches two patterns")
            out.append(hits[0] if hits else 1.0)
        return out

    def _check_gains(self) -> None:
        groups = self.control.groups
        for joint in self.joints.active:
            hits = [name for name, g in groups.items() if g.matches(joint)]
            if len(hits) != 1:
                raise ValueError(
                    f"control.groups: active joint '{joint}' must match exactly one gain group, "
                    f"matched {hits}"
                )
        known = [*self.joints.active, *self.joints.locked]
        for name, group in groups.items():
            if not any(group.matches(j) for j in known):
                raise ValueError(f"control.groups.{name}: matches no active or locked joint")

    # ------------------------------------------------------------------ access

    @property
    def source(self) -> Path | None:
        """The TOML file this profile was loaded from (None if built in memory)."""
        return self._source

    @property
    def active_joint_names(self) -> list[str]:
        """The active joints in gmpctl's joint order (a copy of ``joints.active``)."""
        return list(self.joints.active)

    @property
    def num_active(self) -> int:
        """Number of active joints (the policy's action size)."""
        return len(self.joints.active)

    def joint_index(self, joint: str) -> int:
        """Index of an active joint in gmpctl's joint order."""
        try:
            return self.joints.active.index(joint)
        except ValueError:
            raise InputError(
                f"robot profile '{self.name}': '{joint}' is not an active joint, expected one of "
                f"{', '.join(self.joints.active)}"
            ) from None

    def gains(self, joint: str) -> GainGroup:
        """The gain group of an active (or gain-covered locked) joint."""
        for group in self.control.groups.values():
            if group.matches(joint):
                return group
        raise InputError(f"robot profile '{self.name}': no gain group matches joint '{joint}'")

    def default_joint_positions(self) -> list[float]:
        """Default angles of the active joints, in gmpctl's joint order."""
        return [self.default_pose.joints[j] for j in self.joints.active]

    def kp(self) -> list[float]:
        """Proportional gains of the active joints, in joint order."""
        return [self.gains(j).kp for j in self.joints.active]

    def kd(self) -> list[float]:
        """Derivative gains of the active joints, in joint order."""
        return [self.gains(j).kd for j in self.joints.active]

    def torque_limits(self) -> list[float]:
        """Torque limits of the active joints, in joint order."""
        return [self.gains(j).torque_limit for j in self.joints.active]

    def canonical_dict(self) -> dict[str, Any]:
        """The profile's content as plain JSON types: the stable input of content hashes.

        Independent of where the file lives, of comments and of TOML formatting. Settings
        added after profiles were first hashed are left out at their default
        (:data:`LATER_SETTINGS`), so the artifacts made before them keep their ids.
        """
        from gmpctl.core.hashing import without_later_defaults

        return without_later_defaults(self.model_dump(mode="json"), LATER_SETTINGS)

    def motion_dict(self) -> dict[str, Any]:
        """The task dict without :data:`TASK_SECTIONS`: what decides a retargeted motion
        (a reward edit keeps the motion, and the priors fitted on it)."""
        return {k: v for k, v in self.task_dict().items() if k not in TASK_SECTIONS}

    def task_dict(self) -> dict[str, Any]:
        """The canonical dict without the free-text description: what decides a trained
        policy (every section: the robot, its control, commands and rewards)."""
        return {k: v for k, v in self.canonical_dict().items() if k != "description"}

    def json_dict(self) -> dict[str, Any]:
        """JSON-able view for ``gmpctl profiles show`` (the canonical dict plus its source)."""
        return {
            "source": str(self._source) if self._source else None,
            **self.model_dump(mode="json"),
        }


#: Profile settings added after profiles were first hashed (section -> setting -> default).
LATER_SETTINGS: dict[str, dict[str, Any]] = {
    "rewards": {
        "feet_air_time_negative": False,
        "feet_air_time_unfiltered": False,
        "feet_force_limit": 1.5,
        "feet_bounce_air": 0.04,
    },
    "rewards.guidance": {"joint_scale": {}},
    "rewards.regularization": {
        "feet_force": {"weight": 0.0, "sigma": None},
        "flight": {"weight": 0.0, "sigma": None},
        "feet_bounce": {"weight": 0.0, "sigma": None},
        "feet_slip": {"weight": 0.0, "sigma": None},
        "single_stance": {"weight": 0.0, "sigma": None},
    },
    "feet.left": {"toe": None},
    "feet.right": {"toe": None},
}

#: Sections only the locomotion task reads (out of the retarget stage's profile hash).
TASK_SECTIONS = frozenset({"control", "commands", "rewards", "contacts"})
