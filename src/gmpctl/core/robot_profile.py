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

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    model_validator,
)

from gmpctl.core.errors import InputError
from gmpctl.core.paths import profiles_dir
from gmpctl.core.skeleton_profile import SEMANTIC_JOINTS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: Version of the robot profile schema; bump on any incompatible field change.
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
    termination: RewardTerm = Field(description="Reward on early termination (not timeout).")


class GaitRewards(_Strict):
    """Rewards for stepping when and where the gait source steps (the prior's reference,
    or a fixed clock for the baseline): :mod:`gmpctl.locomotion.gait`."""

    contact_match: RewardTerm = Field(
        default=RewardTerm(weight=0.0),
        description="Fraction of feet whose (filtered) floor contact equals the gait's.",
    )
    foot_height: RewardTerm = Field(
        default=RewardTerm(weight=0.0, sigma=0.0025),
        description="exp(-sum_f (h_f - h_ref_f)^2 / sigma): sole heights above the floor "
        "against the gait's (m^2).",
    )


class GuidanceRewards(_Strict):
    """Rewards for following the motion prior's reference motion (err: plain norm)."""

    joint_pos: TrackingTerm = Field(description="Active joint angles vs reference.")
    keypoint_pos: TrackingTerm = Field(
        description="Keypoint positions (relative to the base, heading frame) vs reference."
    )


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
    task: TaskRewards = Field(description="Command-following rewards.")
    regularization: RegularizationRewards = Field(description="Stability and smoothness terms.")
    guidance: GuidanceRewards = Field(description="Motion-prior guidance rewards.")
    gait: GaitRewards = Field(
        default_factory=GaitRewards, description="Stepping with the gait source."
    )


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
        kp_names = set(self.keypoints)
        for side in ("left", "right"):
            foot: Foot = getattr(self.feet, side)
            if foot.keypoint not in kp_names:
                raise ValueError(f"feet.{side}.keypoint: '{foot.keypoint}' is not a keypoint")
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

        Independent of where the file lives, of comments and of TOML formatting.
        """
        return self.model_dump(mode="json")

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
        return {"source": str(self._source) if self._source else None, **self.canonical_dict()}


#: ``--profile``'s default; stages never assume it (each takes its robot from its lineage).
DEFAULT_PROFILE = "unitree_g1"

#: Sections only the locomotion task reads (out of the retarget stage's profile hash).
TASK_SECTIONS = frozenset({"control", "commands", "rewards", "contacts"})


# ---------------------------------------------------------------------- loading


def robots_dir() -> Path:
    """Folder of the shipped robot profiles."""
    return profiles_dir() / ROBOTS_SUBDIR


def list_robot_profiles() -> list[str]:
    """Names of the robot profiles in :func:`robots_dir`, sorted."""
    folder = robots_dir()
    if not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.glob("*.toml") if p.is_file())


def _looks_like_path(name_or_path: str) -> bool:
    return name_or_path.endswith(".toml") or "/" in name_or_path or "\\" in name_or_path


def resolve_robot_profile_path(name_or_path: str) -> Path:
    """The TOML file a profile name or path refers to; InputError if there is none."""
    if _looks_like_path(name_or_path):
        path = Path(name_or_path).expanduser()
        if not path.is_file():
            raise InputError(f"robot profile file not found: {path} (expected an existing .toml)")
        return path
    path = robots_dir() / f"{name_or_path}.toml"
    if not path.is_file():
        names = list_robot_profiles()
        raise InputError(
            f"unknown robot profile '{name_or_path}': expected one of "
            f"{', '.join(names) if names else '(none found)'} (in {robots_dir()}) "
            f"or a path to a .toml file"
        )
    return path


_FIELD_PREFIX_RE = re.compile(r"^([a-z_][a-z0-9_]*(?:\.[a-z0-9_]+)*): (.*)$")


def _format_validation_error(path: Path, exc: ValidationError) -> str:
    """One line: file, dotted field path, what was wrong (validators may add a sub-path)."""
    errors = exc.errors()
    first = errors[0]
    loc = [str(part) for part in first["loc"]]
    msg = str(first["msg"]).removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown field (not in the robot profile schema)"
    elif first["type"] == "missing":
        msg = "required field is missing"
    elif first["type"] != "value_error" and not isinstance(first.get("input"), dict | list):
        msg = f"{msg} (got {first.get('input')!r})"
    sub = _FIELD_PREFIX_RE.match(msg)
    if sub:
        loc.append(sub.group(1))
        msg = sub.group(2)
    where = f"field '{'.'.join(loc)}': " if loc else ""
    more = f" (+{len(errors) - 1} more errors)" if len(errors) > 1 else ""
    return f"{path}: {where}{msg}{more}"


def parse_robot_profile(data: dict[str, Any], source: Path) -> RobotProfile:
    """Validate already-parsed TOML data; errors name ``source`` and the field."""
    try:
        profile = RobotProfile.model_validate(data)
    except ValidationError as exc:
        raise InputError(_format_validation_error(source, exc)) from None
    if profile.name != source.stem:
        raise InputError(
            f"{source}: field 'name': '{profile.name}' must equal the file name '{source.stem}'"
        )
    profile._source = source.resolve()
    return profile


def load_robot_profile(name_or_path: str) -> RobotProfile:
    """Load a robot profile by name (``profiles/robots/<name>.toml``) or by .toml path."""
    path = resolve_robot_profile_path(name_or_path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: TOML syntax error: {exc}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read robot profile: {exc.strerror}") from None
    return parse_robot_profile(data, path)
