"""The sections of a robot profile that describe the robot: its model file, physics, joints,
keypoints, feet, default pose, PD control and command ranges; and the validators they share."""

from __future__ import annotations

import math
import re
import sys
from typing import Annotated

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    model_validator,
)

from gmpctl.core.skeleton_profile import SEMANTIC_JOINTS

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on Python 3.10 only
    pass

ROBOT_PROFILE_SCHEMA_VERSION = 1

#: Sub-folder of :func:`gmpctl.core.paths.profiles_dir` holding robot profiles.
ROBOTS_SUBDIR = "robots"

#: Semantic human joint names a retargeting segment may use: the skeleton profiles' vocabulary.
HUMAN_SEMANTIC_JOINTS: tuple[str, ...] = SEMANTIC_JOINTS

_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")


def _range(value: tuple[float, float]) -> tuple[float, float]:
    lo, hi = value
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"range bounds must be finite, got [{lo}, {hi}]")
    if lo > hi:
        raise ValueError(f"range must have lo <= hi, got [{lo}, {hi}]")
    return value


def _human_joint(value: str) -> str:
    if value not in HUMAN_SEMANTIC_JOINTS:
        raise ValueError(
            f"unknown human joint '{value}', expected one of {', '.join(HUMAN_SEMANTIC_JOINTS)}"
        )
    return value


def _regex(value: str) -> str:
    try:
        re.compile(value)
    except re.error as exc:
        raise ValueError(f"invalid regular expression '{value}': {exc}") from exc
    return value


Range = Annotated[tuple[float, float], AfterValidator(_range)]
HumanJoint = Annotated[str, AfterValidator(_human_joint)]
Pattern = Annotated[str, AfterValidator(_regex)]
Vec3 = tuple[float, float, float]


class _Strict(BaseModel):
    """Base of every profile model: unknown fields are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ModelSource(_Strict):
    """Where the robot's MJCF file comes from and how to sanity-check it."""

    package: str | None = Field(
        default=None,
        description="Installed Python package holding the model (located via importlib); "
        "None means `path` is relative to the profile file's folder (vendored model).",
    )
    path: str = Field(
        description="MJCF file, relative to the package root (or to the profile file's folder)."
    )
    license: str = Field(
        description="Licence file of the model, relative to the same root as `path`."
    )
    base_body: str = Field(description="Body carrying the free joint (the robot's base).")
    mass_range_kg: Range = Field(
        description="Plausible [lo, hi] total mass of the compiled robot in kg (checked by tests)."
    )


class Physics(_Strict):
    """Simulation and control rates."""

    timestep: float = Field(gt=0, le=0.05, description="MuJoCo physics timestep in s.")
    decimation: int = Field(
        ge=1, description="Physics steps per policy step (policy dt = timestep * decimation)."
    )
    motion_fps: float = Field(
        gt=0, description="Frame rate of retargeted motions and of the motion prior in Hz."
    )

    @property
    def policy_dt(self) -> float:
        """Policy period in s."""
        return self.timestep * self.decimation

    @model_validator(mode="after")
    def _rates_agree(self) -> Physics:
        policy_hz = 1.0 / self.policy_dt
        if abs(policy_hz - self.motion_fps) > 1e-6 * self.motion_fps:
            raise ValueError(
                f"decimation: policy rate 1/(timestep*decimation) = {policy_hz:g} Hz must equal "
                f"motion_fps = {self.motion_fps:g} Hz (the prior is queried once per policy step)"
            )
        return self


class Joints(_Strict):
    """Active (policy-controlled) and locked joints."""

    active: list[str] = Field(
        min_length=1,
        description="Ordered active hinge joints; THE joint order of this robot in gmpctl.",
    )
    locked: dict[str, float] = Field(
        default_factory=dict, description="Locked hinge joints -> fixed angle in rad."
    )

    @model_validator(mode="after")
    def _distinct(self) -> Joints:
        seen: set[str] = set()
        for name in self.active:
            if name in seen:
                raise ValueError(f"active: duplicate joint '{name}'")
            seen.add(name)
        both = [name for name in self.locked if name in seen]
        if both:
            raise ValueError(f"locked: {both} are also listed in joints.active")
        return self


class Keypoint(_Strict):
    """A point rigidly attached to a body (or a site) of the model."""

    body: str | None = Field(default=None, description="Body the point is attached to.")
    site: str | None = Field(
        default=None, description="Site the point is attached to (instead of `body`)."
    )
    offset: Vec3 = Field(
        default=(0.0, 0.0, 0.0),
        description="Offset [x, y, z] in m in the body's (or site's) frame.",
    )

    @model_validator(mode="after")
    def _one_anchor(self) -> Keypoint:
        if (self.body is None) == (self.site is None):
            raise ValueError("keypoint needs exactly one of 'body' or 'site'")
        return self


class Foot(_Strict):
    """One foot: its keypoint and the distance from that keypoint down to the sole."""

    keypoint: str = Field(description="Keypoint of the foot (its body is the contact body).")
    sole_height: float = Field(
        ge=0,
        description="Distance in m from the keypoint down to the sole when the foot is flat: "
        "the foot is on the floor when keypoint z - sole_height ~ 0.",
    )
    toe: str | None = Field(
        default=None,
        description="Keypoint at the front of the sole, at sole level. With it, a GMP "
        "reference's foot is also in contact while its toe is on the floor (heel-off, "
        "toe-off), as the robot's own contacts count any part of the sole "
        "(gmpctl.locomotion.gait.reference_gait). None: the foot keypoint alone decides.",
    )


class Feet(_Strict):
    """Both feet."""

    left: Foot = Field(description="Left foot.")
    right: Foot = Field(description="Right foot.")


class DefaultPose(_Strict):
    """Standing pose: PD targets for a zero action and the reset pose."""

    base_height: float = Field(
        gt=0, description="Base body height in m with feet resting on the floor."
    )
    joints: dict[str, float] = Field(description="Active joint -> angle in rad.")


class GainGroup(_Strict):
    """PD gains and torque limit of the joints matched by `joints`."""

    joints: list[Pattern] = Field(
        min_length=1, description="Regular expressions, each fully matching joint names."
    )
    kp: float = Field(ge=0, description="Proportional gain in N m / rad.")
    kd: float = Field(ge=0, description="Derivative gain in N m s / rad.")
    torque_limit: float = Field(gt=0, description="Symmetric torque limit in N m.")

    def matches(self, joint: str) -> bool:
        """Whether this group applies to ``joint``."""
        return any(re.fullmatch(p, joint) for p in self.joints)


class Control(_Strict):
    """Joint PD control: target = default + action_scale * action."""

    action_scale: float = Field(gt=0, description="Scale from policy action to rad offset.")
    groups: dict[str, GainGroup] = Field(
        min_length=1,
        description="Named gain groups; every active joint must match exactly one group.",
    )


class Commands(_Strict):
    """Ranges of the velocity commands sampled in training."""

    lin_vel_x: Range = Field(description="Forward velocity [lo, hi] in m/s (heading frame).")
    lin_vel_y: Range = Field(description="Lateral velocity [lo, hi] in m/s (heading frame).")
    ang_vel_yaw: Range = Field(description="Yaw rate [lo, hi] in rad/s.")
