"""The optimisation problem of one clip: the human targets, segments, feet and the residual
combinations, built once before solving."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.human import FEET, HumanMotion
from gmpctl.retarget.kinematics import (
    FootGeometry,
    JacobianPattern,
    PointSet,
    RobotKinematics,
    combination_pattern,
    foot_geometry_from_offsets,
)
from gmpctl.retarget.solver.common import BoolArray, FloatArray, IntArray

# --------------------------------------------------------------------------- problem


@dataclass(frozen=True, eq=False)
class _Problem:
    """One clip's targets, the robot points the terms use, and the settings."""

    config: SolverConfig
    robot: RobotKinematics
    fps: float
    points: PointSet
    """Keypoints the terms use, then the foot collision points."""
    pattern: JacobianPattern
    """Combinations of ``points`` the terms use: S segment vectors (to - from), the root
    (mean of the root keypoints), the 2 contact keypoints, then every foot point."""
    seg_target: FloatArray
    """(T, S, 3) human segment directions."""
    seg_weight: FloatArray
    """(S,) alpha * segment weight."""
    root_target: FloatArray
    root_weight: FloatArray
    """(3,) weights of x, y, z."""
    orient_target: FloatArray
    feet_points: IntArray
    """(2,) index in ``points`` of the contact keypoint of each foot."""
    sole_height: FloatArray
    contacts: BoolArray
    """(T, F) flat-foot contact: the human foot in contact with neither its heel nor its
    toe raised (the foot keypoint's height, velocity and footprint terms)."""
    sole_contacts: BoolArray
    """(T, len(sole)) contact of each sole point: its foot in contact and its end of the
    foot (heel or toe) not raised (:func:`_sole_contacts`)."""
    geometry: FootGeometry
    geometry_start: int
    """Index in ``points`` of the first foot collision point."""
    sole: IntArray
    """Indices in the foot points of the sole points (``contact_height='sole'``)."""
    sole_weight: FloatArray
    """Weight of each sole point's height residual."""
    default: FloatArray
    lower: FloatArray
    upper: FloatArray

    @property
    def n_frames(self) -> int:
        return int(self.seg_target.shape[0])

    @property
    def n_segments(self) -> int:
        return int(self.seg_target.shape[1])

    @property
    def segments(self) -> slice:
        return slice(0, self.n_segments)

    @property
    def root(self) -> slice:
        return slice(self.n_segments, self.n_segments + 1)

    @property
    def feet(self) -> slice:
        return slice(self.n_segments + 1, self.n_segments + 3)

    @property
    def foot_points(self) -> slice:
        return slice(self.n_segments + 3, None)

    @property
    def n_dof(self) -> int:
        return self.robot.n_dof


def _unit(v: FloatArray, human: HumanMotion, a: str, b: str) -> FloatArray:
    """``v`` (the human's ``a`` -> ``b`` direction per frame) made unit length; a zero-length
    one is an :class:`InputError` naming the file, the BVH joints and the first frame."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(norm > 1e-9):
        frame = int(np.flatnonzero(~(norm[..., 0] > 1e-9))[0])
        raise InputError(
            f"{human.source}: the human's {a} -> {b} ({_bvh_names(human, a, b)}) has zero "
            f"length at frame {frame}: the two joints coincide"
        )
    result: FloatArray = v / norm
    return result


def _bvh_names(human: HumanMotion, *semantic: str) -> str:
    """The BVH joints behind semantic joints, as the clip's skeleton profile maps them."""
    from gmpctl.core.skeleton_profile import load_skeleton_profile

    try:
        joints = load_skeleton_profile(human.skeleton).joints
    except InputError:
        return f"skeleton {human.skeleton!r}"
    names = [repr(joints.get(s, s)) for s in semantic]
    return f"BVH joints {' -> '.join(names)}, skeleton {human.skeleton!r}"


def _human_columns(human: HumanMotion, names: tuple[str, ...], what: str) -> list[int]:
    missing = [n for n in names if n not in human.joints]
    if missing:
        raise InputError(
            f"human motion '{human.name}': {what}: joints {missing} are missing "
            f"(clip has {', '.join(human.joints)})"
        )
    return [human.joints.index(n) for n in names]


def human_pelvis_frame(human: HumanMotion, up_joints: tuple[str, ...]) -> FloatArray:
    """(T, 3, 3) pelvis frame: y right hip -> left hip, z up (pelvis -> chest) made orthogonal."""
    up_name = next((n for n in up_joints if n in human.joints), None)
    if up_name is None:
        raise InputError(
            f"human motion '{human.name}': none of the orientation up joints {up_joints} present"
        )
    y = _unit(human.joint("left_hip") - human.joint("right_hip"), human, "right_hip", "left_hip")
    up = human.joint(up_name) - human.joint("pelvis")
    z = _unit(up - np.sum(up * y, axis=-1, keepdims=True) * y, human, "pelvis", up_name)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def _segments(
    human: HumanMotion, robot: RobotKinematics
) -> tuple[list[int], list[int], FloatArray, FloatArray]:
    """Robot keypoint indices, human directions and weights of the usable segments."""
    kp_from, kp_to, dirs, weights = [], [], [], []
    for seg in robot.profile.retarget.segments:
        if seg.human[0] not in human.joints or seg.human[1] not in human.joints:
            continue
        kp_from.append(robot.keypoint_index(seg.robot[0]))
        kp_to.append(robot.keypoint_index(seg.robot[1]))
        d = human.joint(seg.human[1]) - human.joint(seg.human[0])
        dirs.append(_unit(d, human, seg.human[0], seg.human[1]))
        weights.append(seg.weight)
    if not kp_from:
        raise InputError(
            f"human motion '{human.name}': no retarget segment of robot profile "
            f"'{robot.profile.name}' has both human joints in the clip"
        )
    return kp_from, kp_to, np.stack(dirs, axis=1), np.array(weights, dtype=np.float64)


def _foot_geometry(robot: RobotKinematics, config: SolverConfig) -> FootGeometry:
    if config.foot_points is None:
        return robot.feet
    offsets = [(p.foot, p.offset, p.radius) for p in config.foot_points]
    if {f for f, _, _ in offsets} != {0, 1}:
        raise InputError("solver config: foot_points must give points for both feet (0 and 1)")
    return foot_geometry_from_offsets(robot.pinocchio, robot.foot_bodies, offsets)


def _sole_weights(geometry: FootGeometry, weight: float) -> FloatArray:
    """``weight`` split evenly over the sole points of each foot."""
    foot = geometry.foot[geometry.sole]
    counts = np.bincount(foot, minlength=2).astype(np.float64)
    result: FloatArray = weight / counts[foot]
    return result


def _toe_points(geometry: FootGeometry, sole: IntArray) -> BoolArray:
    """(len(sole),) True for the sole points ahead of their foot's sole centre (x in the
    foot body frame, which faces forward at the default pose for the profiled robots)."""
    x = geometry.points.local[sole, 0]
    foot = geometry.foot[sole]
    centre = np.array([x[foot == f].mean() for f in range(2)])
    result: BoolArray = x > centre[foot]
    return result


def _sole_contacts(
    human: HumanMotion, geometry: FootGeometry, sole: IntArray, rise: float
) -> tuple[BoolArray, BoolArray]:
    """Flat-foot contacts (T, F) and the sole points' contacts (T, len(sole)).

    A foot rolls: at heel strike the toe is still up, in heel-off the heel is up and the
    toe down. The human's ankle (heel) and toe heights give the phases
    (:func:`~gmpctl.retarget.preprocess.contacts.raised_in_contact`); a raised end's sole
    points are left free, so the robot's foot pitches with the human's (the foot segment
    direction) instead of lying flat until toe-off."""
    from gmpctl.retarget.preprocess.contacts import rolling_phases

    contact = np.asarray(human.contacts, dtype=np.bool_)
    heel_up, toe_up = rolling_phases(human.positions, human.joints, contact, rise)
    toe = _toe_points(geometry, sole)
    foot = geometry.foot[sole]
    raised = np.where(toe[None], toe_up[:, foot], heel_up[:, foot])
    points: BoolArray = contact[:, foot] & ~raised
    flat: BoolArray = contact & ~heel_up & ~toe_up
    return flat, points


def _combinations(
    n_points: int,
    seg_from: list[int],
    seg_to: list[int],
    root: list[int],
    feet: list[int],
    geometry_start: int,
) -> FloatArray:
    """(V, P) coefficients: segments, root, contact keypoints, foot points (see _Problem)."""
    n_seg, n_geo = len(seg_from), n_points - geometry_start
    coef = np.zeros((n_seg + 3 + n_geo, n_points))
    coef[np.arange(n_seg), seg_to] += 1.0
    coef[np.arange(n_seg), seg_from] -= 1.0
    coef[n_seg, root] = 1.0 / len(root)
    coef[n_seg + 1 + np.arange(2), feet] = 1.0
    coef[n_seg + 3 + np.arange(n_geo), geometry_start + np.arange(n_geo)] = 1.0
    return coef


def _problem(human: HumanMotion, robot: RobotKinematics, config: SolverConfig) -> _Problem:
    if human.n_frames < 1:
        raise InputError(f"human motion '{human.name}' has no frames")
    if not np.all(np.isfinite(human.positions)):
        raise InputError(f"human motion '{human.name}': positions are not all finite")
    profile = robot.profile
    kp_from, kp_to, seg_target, seg_weight = _segments(human, robot)
    root_kp = [robot.keypoint_index(n) for n in config.root_robot_keypoints]
    root_cols = _human_columns(human, config.root_human_joints, "root_human_joints")
    contact = profile.retarget.foot_contact
    foot_kp = [robot.keypoint_index(getattr(contact, side).robot) for side in FEET]
    used = sorted(set(kp_from) | set(kp_to) | set(root_kp) | set(foot_kp))
    where = {k: i for i, k in enumerate(used)}
    kp = robot.keypoints
    selected = PointSet(
        names=tuple(kp.names[k] for k in used), node=kp.node[used], local=kp.local[used]
    )
    geometry = _foot_geometry(robot, config)
    points = selected.concat(geometry.points)
    coef = _combinations(
        points.n_points,
        [where[k] for k in kp_from],
        [where[k] for k in kp_to],
        [where[k] for k in root_kp],
        [where[k] for k in foot_kp],
        len(used),
    )
    horizontal, vertical = config.root_horizontal_weight, config.root_vertical_weight
    sole = np.flatnonzero(geometry.sole).astype(np.int64)
    flat, sole_contacts = _sole_contacts(human, geometry, sole, config.rolling_foot_rise)
    return _Problem(
        config=config,
        robot=robot,
        fps=float(human.fps),
        points=points,
        pattern=combination_pattern(robot.tree, points, coef),
        seg_target=seg_target,
        seg_weight=config.alpha * seg_weight,
        root_target=human.positions[:, root_cols].mean(axis=1),
        root_weight=np.array([horizontal, horizontal, vertical]),
        orient_target=human_pelvis_frame(human, config.orientation_up_joints),
        feet_points=np.array([where[k] for k in foot_kp], dtype=np.int64),
        sole_height=np.array([getattr(profile.feet, side).sole_height for side in FEET]),
        contacts=flat,
        sole_contacts=sole_contacts,
        geometry=geometry,
        geometry_start=len(used),
        sole=sole,
        sole_weight=_sole_weights(geometry, config.beta * config.foot_height_weight),
        default=np.clip(robot.default_joints, robot.lower, robot.upper),
        lower=robot.lower,
        upper=robot.upper,
    )
