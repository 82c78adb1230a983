"""The terminating contacts and the retargeting correspondence (human segments to robot
keypoint pairs, foot contacts) of a robot profile."""

from __future__ import annotations

import sys

from pydantic import (
    Field,
)

from gmpctl.core.robot_profile.sections import HumanJoint, Pattern, _Strict

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on Python 3.10 only
    pass


class Contacts(_Strict):
    """Bodies whose contact with the floor ends an episode (contacts between the robot's
    own bodies are the self-collision penalty)."""

    terminate: list[Pattern] = Field(
        default_factory=list, description="Regexes of body names whose contact ends an episode."
    )


class Segment(_Strict):
    """A human bone mapped to a robot keypoint pair (direction/length correspondence)."""

    human: tuple[HumanJoint, HumanJoint] = Field(description="Human (from, to) semantic joints.")
    robot: tuple[str, str] = Field(description="Robot (from, to) keypoints.")
    weight: float = Field(default=1.0, gt=0, description="Relative weight in retargeting.")


class FootContact(_Strict):
    """Which human joints decide foot contact and which robot keypoint they drive."""

    human: list[HumanJoint] = Field(
        min_length=1, description="Human joints (e.g. toe, ankle) used to detect contact."
    )
    robot: str = Field(description="Robot foot keypoint placed on the floor during contact.")


class FootContacts(_Strict):
    """Foot contact mapping for both feet."""

    left: FootContact = Field(description="Left foot.")
    right: FootContact = Field(description="Right foot.")


class Retarget(_Strict):
    """Human -> robot correspondence used by motion retargeting."""

    segments: list[Segment] = Field(min_length=1, description="Corresponding segments.")
    foot_contact: FootContacts = Field(description="Foot contact mapping.")
