"""Settings of the retargeting optimisation (:func:`gmpctl.retarget.solver.retarget_clip`).

The objective of one clip, summed over frames t (units in brackets are those of the
residual that is squared):

* ``alpha * L_vec``: profile segment weight * |u_human - u_robot|^2 over the
  retarget segments, u the unit direction from the segment's first to its second
  point [1];
* ``beta * L_foot``: while the source foot is in contact, ``foot_height_weight *``
  (contact keypoint z - sole height)^2 [m] and ``foot_velocity_weight *`` |finite
  difference of the contact keypoint between consecutive contact frames * fps|^2
  [m/s] (x, y and z);
* ``gamma * L_smo``: |x_{t+1} - 2 x_t + x_{t-1}|^2 [rad per frame^2], the squared
  change of joint velocity between consecutive frames, for the active joints and
  (scaled by ``smooth_base_position_weight`` / ``smooth_base_orientation_weight``)
  the base position [m] and base orientation [rad, Lie-group difference];

plus small terms that pin what directions alone leave free (documented per field):
root position, base orientation, a pull towards the default pose, and the
no-penetration penalty on the foot geometry (active only below the floor).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec3 = tuple[float, float, float]

#: Largest weight any solver term takes: the defaults reach 1e5 (penetration); far larger
#: ones overflow the normal equations (beta = 1e308 did) long before they mean anything.
MAX_WEIGHT = 1e9
_WEIGHTS = {"alpha", "beta", "gamma"}
"""The paper's three weights; every ``*_weight`` field is bounded as well."""


class FootPoint(BaseModel):
    """One foot collision point, in the foot body's frame."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    foot: int = Field(ge=0, le=1, description="Foot of the point: 0 left, 1 right.")
    offset: Vec3 = Field(description="Position [x, y, z] in m in the foot body's frame.")
    radius: float = Field(
        default=0.0, ge=0, description="Radius in m: the point's lowest height is z - radius."
    )


class SolverConfig(BaseModel):
    """Weights, constraints and Levenberg-Marquardt settings of the retargeting solver."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # ------------------------------------------------------------ paper weights
    alpha: float = Field(default=1.0, ge=0, description="Weight of L_vec (segment directions).")
    beta: float = Field(
        default=1000.0, ge=0, description="Weight of L_foot (foot height and velocity in contact)."
    )
    gamma: float = Field(
        default=100.0, ge=0, description="Weight of L_smo (squared second differences)."
    )
    contact_height: Literal["sole", "keypoint"] = Field(
        default="sole",
        description="What the contact foot height residual measures: 'sole': the height of "
        "each sole point (the foot collision points lowest in the foot frame; weights split "
        "evenly), so a contact foot lies flat on the floor; 'keypoint': the foot keypoint's "
        "z - sole_height only (a pitched human foot then drives the robot's toe or heel "
        "into the floor, against the penetration penalty).",
    )
    rolling_foot_rise: float = Field(
        default=0.005,
        ge=0,
        description="Rolling feet: while the human foot is in contact, its heel (ankle) or toe "
        "risen more than this (m, scaled) above its flat-foot height frees that end's sole "
        "points, so the robot's heel lifts in heel-off and its toe stays up at heel strike "
        "(the foot segment's direction pitches it); the foot keypoint's height, velocity and "
        "footprint terms then hold only while the foot is flat. 0: every contact foot lies "
        "flat until it leaves the floor (gmpctl <= 0.x: the heel lifted 5-10 frames late).",
    )
    foot_height_weight: float = Field(
        default=1.0,
        ge=0,
        description="Factor on beta for the contact foot height residual "
        "(keypoint z - sole height, m).",
    )
    foot_velocity_weight: float = Field(
        default=1.0,
        ge=0,
        description="Factor on beta for the contact foot velocity residual (m/s, between two "
        "consecutive frames that are both in contact).",
    )
    smooth_base_position_weight: float = Field(
        default=100.0,
        ge=0,
        description="Factor on gamma for the second difference of the base position (m). "
        "100: at 1 the robot's pelvis accelerated up to 7.2x as hard as the human's "
        "(100STYLE clips, whose pelvis is smooth, while planted feet and bone directions "
        "jolt the base in double support); at 100 every one of the 94 clips of data/mocap "
        "and more/ is at most 1.47x with the path within 10% (the runs' 0.90: their "
        "vertical bounce is smoothed most), and foot skate falls (README, Pelvis).",
    )
    smooth_base_orientation_weight: float = Field(
        default=1.0,
        ge=0,
        description="Factor on gamma for the second difference of the base orientation "
        "(log(R_{t+1} R_t^T) - log(R_t R_{t-1}^T), rad).",
    )

    # ------------------------------------------------------------ extra terms
    root_human_joints: tuple[str, ...] = Field(
        default=("left_hip", "right_hip"),
        min_length=1,
        description="Human joints whose mean is the root the robot root follows.",
    )
    root_robot_keypoints: tuple[str, ...] = Field(
        default=("left_hip", "right_hip"),
        min_length=1,
        description="Robot keypoints whose mean is the robot root (hip centre: it matches "
        "the human hip centre better than the pelvis body origin does).",
    )
    root_horizontal_weight: float = Field(
        default=1.0,
        ge=0,
        description="Weight per m^2 of the horizontal (x, y) distance between robot and "
        "scaled human roots; small, so that planted feet win over the human's root path.",
    )
    root_vertical_weight: float = Field(
        default=1.0,
        ge=0,
        description="Weight per m^2 of the vertical distance between robot and scaled human "
        "roots; small: in contact the feet set the height, in flight this term does.",
    )
    base_orientation_weight: float = Field(
        default=0.1,
        ge=0,
        description="Weight per rad^2 of |log(R_base R_human^T)|, R_human the human pelvis "
        "frame (y: right hip -> left hip, z: pelvis -> chest made orthogonal to y); it "
        "shares yaw between the base, hip yaw and waist yaw the way the human does.",
    )
    orientation_up_joints: tuple[str, ...] = Field(
        default=("chest", "spine", "neck", "head"),
        min_length=1,
        description="Human joints tried in order for the up direction (from the pelvis) "
        "of the human pelvis frame; the first the clip has is used.",
    )
    posture_weight: float = Field(
        default=1e-3,
        ge=0,
        description="Weight per rad^2 of the pull of each joint towards the profile's "
        "default pose; tiny, it only settles joints the segments leave free (e.g. shoulder "
        "yaw with a straight elbow).",
    )
    penetration_weight: float = Field(
        default=1e5,
        ge=0,
        description="Weight per m^2 of the depth of each foot collision point below "
        "penetration_margin (a one-sided penalty, zero above it).",
    )
    penetration_margin: float = Field(
        default=0.0,
        ge=0,
        description="Height in m above the floor below which the penetration penalty starts.",
    )
    foot_points: list[FootPoint] | None = Field(
        default=None,
        description="Foot collision points; None derives them from the MuJoCo collision geoms "
        "of the two foot bodies (sphere centres, capsule ends, box/mesh box corners).",
    )

    # ------------------------------------------------------------ solver
    warm_start_iterations: int = Field(
        default=4,
        ge=0,
        description="Per-frame Levenberg-Marquardt iterations (all frames at once, each frame "
        "on its own: no smoothness or foot velocity) that initialise the whole-clip solve.",
    )
    anchor_weight: float = Field(
        default=1000.0,
        ge=0,
        description="Warm start only (second half of its iterations): weight per m^2 pulling "
        "each contact foot's xy to the mean of its warm-start xy over the contact run, so the "
        "whole-clip solve starts from planted feet.",
    )
    floor_guard_passes: int = Field(
        default=1,
        ge=0,
        description="Re-solves per step that pin foot points the linearised step would push "
        "below the floor (they have no penalty row yet, so the Gauss-Newton model misses "
        "them); 0 disables the guard.",
    )
    floor_guard_fraction: float = Field(
        default=0.3,
        ge=0,
        description="A guard re-solve is made only when the penetration cost the step would "
        "cause at newly crossing foot points exceeds this fraction of the predicted cost "
        "decrease (shallow crossings are left to the next iteration's penalty).",
    )
    chunk_frames: int = Field(
        default=128,
        ge=1,
        description="Frames evaluated together (kinematics, residuals, Gauss-Newton blocks): "
        "small enough for the working arrays to stay in cache; any value gives the same "
        "result up to rounding.",
    )
    max_iterations: int = Field(
        default=4,
        ge=0,
        description="Most whole-clip Levenberg-Marquardt iterations. 4 keeps every quality "
        "target with a wide margin on the sample data (skate <= 0.003 m/s, bone cosine >= "
        "0.975); 6 gains ~0.004 of bone cosine for ~1.35x the time "
        "(benchmarks/retarget_iterations.py).",
    )
    initial_damping: float = Field(
        default=1e-4,
        gt=0,
        description="Initial damping as a fraction of the mean diagonal of the Gauss-Newton "
        "matrix (lambda * I is added to it).",
    )
    damping_up: float = Field(
        default=10.0, gt=1, description="Damping factor after a rejected step."
    )
    damping_down: float = Field(
        default=0.3, gt=0, lt=1, description="Damping factor after an accepted step."
    )
    min_damping: float = Field(
        default=1.0,
        gt=0,
        description="Lower bound of the damping lambda (absolute, per unit of the tangent "
        "squared): keeps steps along directions the terms barely constrain (e.g. ankle roll "
        "in swing) from overshooting.",
    )
    max_rejections: int = Field(
        default=6, ge=1, description="Consecutive rejected steps after which the solve stops."
    )
    tolerance: float = Field(
        default=1e-4,
        ge=0,
        description="Stop when an accepted step lowers the total cost by less than this fraction.",
    )
    final_clearance: float = Field(
        default=1e-6,
        ge=0,
        description="After solving, frames whose lowest foot point is below the floor are "
        "lifted so that it sits this high (m): the output never penetrates.",
    )

    @model_validator(mode="after")
    def _weights_in_range(self) -> SolverConfig:
        for key, value in self:
            weight = key in _WEIGHTS or key.endswith("_weight")
            if weight and isinstance(value, float) and value > MAX_WEIGHT:
                raise ValueError(f"{key} = {value:g}: at most {MAX_WEIGHT:g}")
        return self

    @model_validator(mode="after")
    def _root_sizes(self) -> SolverConfig:
        if len(set(self.root_robot_keypoints)) != len(self.root_robot_keypoints):
            raise ValueError("root_robot_keypoints: duplicate keypoints")
        return self
