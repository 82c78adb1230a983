"""The reward tables of a robot profile: task, regularisation, gait and guidance terms, each
with its weight (and kernel width)."""

from __future__ import annotations

import sys
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    Field,
    field_validator,
)

from gmpctl.core.robot_profile.sections import _Strict

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on Python 3.10 only
    pass


class RewardTerm(_Strict):
    """One reward term: weight * kernel; a weight of 0 disables the term."""

    weight: float = Field(description="Scale of the term (negative for penalties).")
    sigma: float | None = Field(
        default=None,
        gt=0,
        description="Kernel width for tracking terms: weight * exp(-error / sigma); "
        "None for plain penalty terms.",
    )


def _tracking(term: RewardTerm) -> RewardTerm:
    if term.sigma is None:
        raise ValueError("tracking reward term needs a 'sigma'")
    return term


TrackingTerm = Annotated[RewardTerm, AfterValidator(_tracking)]


def _off(description: str) -> Any:
    """A term that is off (weight 0) unless the profile gives it a weight."""
    return Field(default=RewardTerm(weight=0.0), description=description)


class TaskRewards(_Strict):
    """Command-following rewards (err: squared velocity error)."""

    lin_vel_tracking: TrackingTerm = Field(
        description="Base xy linear velocity vs command (its weight is used by the MELV metric)."
    )
    ang_vel_tracking: TrackingTerm = Field(description="Base yaw rate vs command.")


class RegularizationRewards(_Strict):
    """Stability and smoothness terms (the paper's list)."""

    lin_vel_z: RewardTerm = Field(description="Penalty on base vertical velocity squared.")
    ang_vel_xy: RewardTerm = Field(description="Penalty on base roll/pitch rate squared.")
    orientation: RewardTerm = Field(description="Penalty on projected gravity xy squared.")
    torques: RewardTerm = Field(description="Penalty on joint torques squared.")
    dof_vel: RewardTerm = Field(description="Penalty on joint velocities squared.")
    dof_acc: RewardTerm = Field(description="Penalty on joint accelerations squared.")
    action_rate: RewardTerm = Field(description="Penalty on action change squared.")
    action_smoothness: RewardTerm = Field(
        description="Penalty on the second difference of the actions squared."
    )
    dof_deviation: RewardTerm = Field(
        description="Penalty on the sum of (q - q_default)^2 over the active joints (the paper's)."
    )
    feet_air_time: RewardTerm = Field(
        description="Reward at a (contact-filtered) touchdown while commanded to move: "
        "max(0, min(T_air, `rewards.feet_air_time_cap`) - `rewards.feet_air_time_target`)."
    )
    no_fly: RewardTerm = Field(
        description="Reward for a support pattern: exactly one foot on the floor while "
        "commanded to move (single support), both while commanded to stand."
    )
    self_collision: RewardTerm = Field(
        description="Penalty per contact between two of the robot's own bodies."
    )
    feet_force: RewardTerm = _off(
        "Penalty per N of each foot's net floor-contact force above "
        "`rewards.feet_force_limit` body weights (stomping: landing impacts and bounces).",
    )
    flight: RewardTerm = _off(
        "Penalty per step with neither foot on the floor (raw contacts, after "
        "both feet have touched it since the reset): a hop; a walk never needs one.",
    )
    feet_bounce: RewardTerm = _off(
        "Penalty per raw touchdown after a break in the foot's contact of at "
        "most `rewards.feet_bounce_air` s: a foot bouncing off the floor, which the "
        "contact-filtered terms never see.",
    )
    feet_slip: RewardTerm = _off(
        "Penalty on the sum over the feet on the floor (raw contacts) of their "
        "horizontal speed squared, (m/s)^2, from the foot keypoints' motion over the "
        "policy step: a foot that slides or skates while it bears load.",
    )
    single_stance: RewardTerm = _off(
        "Reward per step of single support while commanded to move (filtered contacts), "
        "the shorter of the two feet's times in their current phase (the stance foot's "
        "time on the floor, the swing foot's in the air), capped at "
        "`rewards.feet_air_time_cap` s: a step earns more the longer its swing, a tap "
        "(hidden by the contact filter) nothing. Isaac Lab's biped air-time term.",
    )
    termination: RewardTerm = Field(description="Reward on early termination (not timeout).")


class GaitRewards(_Strict):
    """Rewards for stepping when and where the gait source steps (the prior's reference,
    or a fixed clock for the baseline): :mod:`gmpctl.locomotion.gait`."""

    contact_match: RewardTerm = _off(
        "Fraction of feet whose (filtered) floor contact equals the gait's.",
    )
    foot_height: RewardTerm = Field(
        default=RewardTerm(weight=0.0, sigma=0.0025),
        description="exp(-sum_f (h_f - h_ref_f)^2 / sigma): sole heights above the floor "
        "against the gait's (m^2).",
    )
    timing: RewardTerm = _off(
        "Per contact event out of the gait's phase (a lift-off while the gait's "
        "foot is in stance, a touch-down while it swings; contact-filtered): a penalty "
        "(negative weight).",
    )


class GuidanceRewards(_Strict):
    """Rewards for following the motion prior's reference motion (err: plain norm)."""

    joint_pos: TrackingTerm = Field(description="Active joint angles vs reference.")
    keypoint_pos: TrackingTerm = Field(
        description="Keypoint positions (relative to the base, heading frame) vs reference."
    )
    joint_scale: dict[str, float] = Field(
        default_factory=dict,
        description="Factor on each joint's angle error in joint_pos, err = ||s * (q - q_ref)||: "
        "a full-match regex of active joint names -> factor > 0 (a joint matching none: 1).",
    )

    @field_validator("joint_scale")
    @classmethod
    def _positive(cls, value: dict[str, float]) -> dict[str, float]:
        for pattern, factor in value.items():
            if not factor > 0:
                raise ValueError(f"'{pattern}': factor {factor}, expected > 0")
        return value


class Rewards(_Strict):
    """All reward terms and their shared settings."""

    feet_air_time_target: float = Field(
        ge=0, description="Air time in s subtracted in the feet_air_time term."
    )
    feet_air_time_cap: float | None = Field(
        default=None,
        gt=0,
        description="Air time in s beyond which a swing earns no more (None: no cap).",
    )
    feet_force_limit: float = Field(
        default=1.5,
        gt=0,
        description="Foot contact force, in body weights, above which feet_force penalises.",
    )
    feet_bounce_air: float = Field(
        default=0.04,
        gt=0,
        description="Longest break in a foot's raw contact, s, that feet_bounce counts as a "
        "bounce (0.04: one or two 20 ms policy steps).",
    )
    feet_air_time_unfiltered: bool = Field(
        default=False,
        description="feet_air_time on the raw foot contacts: every break in contact is a "
        "swing, a one-step bounce too (false: contact-filtered, a contact now or at the "
        "last step counts, so a one-step break is no swing).",
    )
    feet_air_time_negative: bool = Field(
        default=False,
        description="Keep the negative part of feet_air_time: a touchdown after a swing "
        "shorter than `feet_air_time_target` costs weight * (T_air - target) (false: "
        "max(0, ...), a short swing earns nothing and costs nothing).",
    )
    task: TaskRewards = Field(description="Command-following rewards.")
    regularization: RegularizationRewards = Field(description="Stability and smoothness terms.")
    guidance: GuidanceRewards = Field(description="Motion-prior guidance rewards.")
    gait: GaitRewards = Field(
        default_factory=GaitRewards, description="Stepping with the gait source."
    )
