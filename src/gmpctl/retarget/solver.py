"""Whole-clip retargeting of a human motion to a robot: the GMP paper's optimisation.

:func:`retarget_clip` minimises ``alpha L_vec + beta L_foot + gamma L_smo`` plus the
small terms of :class:`~gmpctl.retarget.config.SolverConfig` over the trajectory
x_t = (base position, base orientation, active joints), t = 0..T-1. The base
orientation is a rotation matrix updated on the left by the exponential of a
world-frame rotation-vector step (``R <- exp([w]x) R``); see
:mod:`gmpctl.retarget.kinematics` for the tangent.

1. **Initialisation**: base orientation = the human pelvis frame, base position so
   that the robot root sits on the human root, joints at the default pose.
2. **Warm start**: ``warm_start_iterations`` Levenberg-Marquardt iterations of every
   frame on its own (the per-frame terms only; all frames solved at once as a batch
   of (6 + J)-sized systems, each frame with its own damping and step acceptance);
   the second half also pulls each contact foot to its footprint (the mean of its
   positions over the contact run), so the whole-clip solve starts with planted feet.
3. **Whole clip**: Levenberg-Marquardt on all frames together (a step is accepted
   when it lowers the cost; damping lambda * I, down on success, up on failure).
   Smoothness and foot velocity couple neighbouring frames, so the Gauss-Newton matrix
   is block pentadiagonal; its (t, t+2) blocks are diagonal (plus a 3x3 rotation
   block), so in LAPACK's symmetric band storage its half-bandwidth is 2n + 2
   (n = 6 + J); it is filled straight from the blocks and factorised with ``dpbtrf``.
4. **Constraints**: joint limits are box constraints: every step is projected onto
   them (clip) and joints at a bound whose gradient points outwards are held (active
   set), so the output satisfies them exactly. Penetration: a one-sided penalty on
   every foot collision point below the floor; points the linearised step would push
   through the floor are pinned (:func:`guarded_step`); finally the base is lifted in
   any frame still below the floor, so no output frame penetrates.

Residuals and their Gauss-Newton blocks are evaluated ``chunk_frames`` frames at a
time (the arrays stay in cache); nothing is looped per frame in Python.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import numpy.typing as npt
from scipy.linalg import lapack

from gmpctl.core.errors import InputError
from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.human import FEET, HumanMotion
from gmpctl.retarget.kinematics import (
    BASE_DOF,
    FootGeometry,
    JacobianPattern,
    PointSet,
    Pose,
    RobotKinematics,
    combination_jacobians,
    combination_pattern,
    combination_values,
    foot_geometry_from_offsets,
    forward_kinematics,
    rotation_to_quat,
)
from gmpctl.retarget.losses import (
    DiagonalResidual,
    FrameResidual,
    PairResidual,
    Residual,
    SecondDifference,
    TripleResidual,
    anchor_residual,
    direction_residual,
    foot_height_residual,
    foot_velocity_residual,
    orientation_residual,
    orientation_smoothness_residual,
    penetration_residual,
    point_residual,
    posture_residual,
    smoothness_residual,
    sole_height_residual,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

#: Which paper term each solver term belongs to (the rest are the extra terms).
PAPER_TERMS = {
    "vec": "L_vec",
    "foot_height": "L_foot",
    "foot_velocity": "L_foot",
    "smooth": "L_smo",
    "smooth_orientation": "L_smo",
}
_BOUND_EPS = 1e-12
_ROT = slice(3, 6)


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class SolverStats:
    """How the solve went."""

    warm_start_iterations: int
    """Per-frame iterations run."""
    iterations: int
    """Whole-clip Levenberg-Marquardt iterations run (accepted or not)."""
    rejected_steps: int
    """Whole-clip steps rejected (damping raised)."""
    converged: bool
    """Whether the relative cost decrease fell below the tolerance."""
    cost: dict[str, float]
    """Final weighted cost of every term, ``total`` and the paper groups L_vec/L_foot/L_smo."""
    initial_cost: float
    """Total cost after the warm start."""
    max_lift: float
    """Deepest foot penetration in m left by the optimisation, i.e. the largest base lift
    the final no-penetration projection applied (0 if none was needed)."""
    seconds: float
    """Wall time of :func:`retarget_clip`."""


@dataclass(frozen=True, eq=False)
class RobotTrajectory:
    """A retargeted clip: the robot's configuration and keypoints at every frame."""

    name: str
    fps: float
    joint_names: tuple[str, ...]
    """Active joints, profile order (columns of ``joint_pos``)."""
    keypoint_names: tuple[str, ...]
    """Profile keypoints (axis 1 of ``keypoint_pos``)."""
    base_pos: FloatArray
    """(T, 3) base position in m."""
    base_quat: FloatArray
    """(T, 4) base orientation, wxyz, sign-continuous over time."""
    joint_pos: FloatArray
    """(T, J) active joint angles in rad."""
    keypoint_pos: FloatArray
    """(T, K, 3) keypoint positions in m."""
    foot_clearance: FloatArray
    """(T, 2) height in m of the lowest collision point of each foot (FEET order)."""
    stats: SolverStats = field(repr=False)

    @property
    def n_frames(self) -> int:
        return int(self.base_pos.shape[0])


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
        contacts=np.asarray(human.contacts, dtype=np.bool_),
        geometry=geometry,
        geometry_start=len(used),
        sole=np.flatnonzero(geometry.sole).astype(np.int64),
        sole_weight=_sole_weights(geometry, config.beta * config.foot_height_weight),
        default=np.clip(robot.default_joints, robot.lower, robot.upper),
        lower=robot.lower,
        upper=robot.upper,
    )


# --------------------------------------------------------------------------- normal equations


@dataclass(eq=False)
class _System:
    """Gauss-Newton matrix H = J^T J by blocks and gradient g = J^T r.

    ``hd[t]`` = H(t, t); ``h1[t]`` = H(t, t+1); ``h2d[t]`` the diagonal of H(t, t+2) and
    ``h2r[t]`` its 3x3 base-rotation block (the only other nonzero part of H(t, t+2)).
    """

    hd: FloatArray
    h1: FloatArray
    h2d: FloatArray
    h2r: FloatArray
    g: FloatArray

    @classmethod
    def zeros(cls, n_frames: int, n_dof: int) -> _System:
        pairs, triples = max(n_frames - 1, 0), max(n_frames - 2, 0)
        return cls(
            hd=np.zeros((n_frames, n_dof, n_dof)),
            h1=np.zeros((pairs, n_dof, n_dof)),
            h2d=np.zeros((triples, n_dof)),
            h2r=np.zeros((triples, 3, 3)),
            g=np.zeros((n_frames, n_dof)),
        )

    @property
    def n_dof(self) -> int:
        return int(self.hd.shape[1])

    def window(self, start: int, stop: int) -> _System:
        """Views of frames start..stop-1 (their pair blocks included)."""
        return _System(
            self.hd[start:stop],
            self.h1[start : stop - 1],
            self.h2d[start : stop - 2],
            self.h2r[start : stop - 2],
            self.g[start:stop],
        )

    def add_frames(self, residuals: list[FrameResidual]) -> None:
        """Per-frame rows: the dense ones in one batched product, the others by parts."""
        n = self.n_dof
        dense = [
            res
            for res in residuals
            if not res.sparse and res.col0 == 0 and res.jac is not None and res.jac.shape[2] == n
        ]
        if dense:
            jac = np.concatenate([res.jac for res in dense if res.jac is not None], axis=1)
            r = np.concatenate([res.r for res in dense], axis=1)
            jt = np.swapaxes(jac, 1, 2)
            self.hd += jt @ jac
            self.g += (jt @ r[:, :, None])[..., 0]
        for res in residuals:
            if res.jac is not None and not any(res is d for d in dense):
                self._add_partial(res)

    def _add_partial(self, res: FrameResidual) -> None:
        """Rows on a column range, or on the few frames where they are nonzero."""
        assert res.jac is not None
        cs = slice(res.col0, res.col0 + res.jac.shape[2])
        if res.sparse:
            rows = np.flatnonzero(np.any(res.r != 0.0, axis=1))
            if rows.size == 0:
                return
            jac, r = res.jac[rows], res.r[rows]
            jt = np.swapaxes(jac, 1, 2)
            self.hd[rows, cs, cs] += jt @ jac
            self.g[rows, cs] += (jt @ r[:, :, None])[..., 0]
        else:
            jt = np.swapaxes(res.jac, 1, 2)
            self.hd[:, cs, cs] += jt @ res.jac
            self.g[:, cs] += (jt @ res.r[:, :, None])[..., 0]

    def add_pair(self, res: PairResidual) -> None:
        """Rows on frames t and t + 1: diagonal blocks and gradient via
        :func:`pair_as_frames` (one batched product with the frame rows), then H(t, t+1)."""
        assert res.jac0 is not None and res.jac1 is not None
        self.add_frames(pair_as_frames(res, self.hd.shape[0]))
        self.h1 += np.swapaxes(res.jac0, 1, 2) @ res.jac1

    def add_diagonal(self, res: DiagonalResidual) -> None:
        diag = self.hd.reshape(self.hd.shape[0], -1)[:, :: self.n_dof + 1]
        diag += res.d * res.d
        self.g += res.d * res.r

    def add_second_difference(self, res: SecondDifference) -> None:
        if res.r.shape[0] == 0:
            return
        w2 = res.w * res.w
        n = self.n_dof
        hd = self.hd.reshape(self.hd.shape[0], -1)[:, :: n + 1]
        h1 = self.h1.reshape(self.h1.shape[0], -1)[:, :: n + 1]
        hd[:-2] += w2
        hd[1:-1] += 4.0 * w2
        hd[2:] += w2
        h1[:-1] -= 2.0 * w2
        h1[1:] -= 2.0 * w2
        self.h2d += w2
        wr = res.w * res.r
        self.g[:-2] += wr
        self.g[1:-1] -= 2.0 * wr
        self.g[2:] += wr

    def add_triple(self, res: TripleResidual) -> None:
        if res.r.shape[0] == 0:
            return
        assert res.jac is not None
        cs = slice(res.col0, res.col0 + res.jac.shape[-1])
        a, b, c = res.jac[:, 0], res.jac[:, 1], res.jac[:, 2]
        at, bt, ct = (np.swapaxes(m, 1, 2) for m in (a, b, c))
        self.hd[:-2, cs, cs] += at @ a
        self.hd[1:-1, cs, cs] += bt @ b
        self.hd[2:, cs, cs] += ct @ c
        self.h1[:-1, cs, cs] += at @ b
        self.h1[1:, cs, cs] += bt @ c
        self.h2r += at @ c
        r = res.r[:, :, None]
        self.g[:-2, cs] += (at @ r)[..., 0]
        self.g[1:-1, cs] += (bt @ r)[..., 0]
        self.g[2:, cs] += (ct @ r)[..., 0]

    def add(self, res: Residual) -> None:
        """Add any residual with its Jacobian."""
        if isinstance(res, FrameResidual):
            self.add_frames([res])
        elif isinstance(res, DiagonalResidual):
            self.add_diagonal(res)
        elif isinstance(res, PairResidual):
            self.add_pair(res)
        elif isinstance(res, SecondDifference):
            self.add_second_difference(res)
        else:
            self.add_triple(res)

    def copy_frames(self) -> _System:
        """A copy whose per-frame parts (hd, g) can be changed; coupling blocks shared."""
        return _System(self.hd.copy(), self.h1, self.h2d, self.h2r, self.g.copy())

    def mean_diagonal(self) -> float:
        return float(np.mean(np.diagonal(self.hd, axis1=1, axis2=2)))


def pair_as_frames(res: PairResidual, n_frames: int) -> list[FrameResidual]:
    """A pair residual's rows seen from frame t (as first) and from frame t + 1 (as second):
    their J^T J and J^T r are its diagonal blocks and gradient."""
    assert res.jac0 is not None and res.jac1 is not None
    out = []
    for jac, rows in ((res.jac0, slice(0, n_frames - 1)), (res.jac1, slice(1, n_frames))):
        r = np.zeros((n_frames, res.r.shape[1]))
        j = np.zeros((n_frames, *jac.shape[1:]))
        r[rows], j[rows] = res.r, jac
        out.append(FrameResidual(r, j))
    return out


def band_matrix(system: _System, free: BoolArray, damping: float) -> FloatArray:
    """Lower symmetric band storage (2n + 3, T n) of H + damping I with held coordinates
    decoupled (row and column zeroed, unit diagonal).

    Band column t n + j holds H(t n + j + o, t n + j) at row o: as a (T, n, kd + 1) array
    (a view of the Fortran-ordered band) row j of frame t is H(t, t)[j, j:], then
    H(t, t+1)[j, :], then H(t, t+2)'s diagonal (and base-rotation block) entries.
    """
    n_frames, n = system.hd.shape[:2]
    kd = 2 * n + 2
    ab = np.zeros((kd + 1, n_frames * n), order="F")
    rows = ab.T.reshape(n_frames, n, kd + 1)
    hd, h1, h2d, h2r = system.hd, system.h1, system.h2d, system.h2r
    if not free.all():
        m = free.astype(np.float64)
        hd = hd * (m[:, :, None] * m[:, None, :])
        h1 = h1 * (m[:-1, :, None] * m[1:, None, :])
        h2d = h2d * m[:-2] * m[2:]
        h2r = h2r * (m[:-2, _ROT, None] * m[2:, None, _ROT])
    for j in range(n):
        rows[:, j, : n - j] = hd[:, j, j:]
        if n_frames > 1:
            rows[:-1, j, n - j : 2 * n - j] = h1[:, j, :]
    if n_frames > 2:
        rows[:-2, :, 2 * n] = h2d
        for a in range(3):
            for b in range(3):
                rows[:-2, 3 + a, 2 * n + b - a] += h2r[:, a, b]
    rows[:, :, 0] += np.where(free, damping, 1.0)
    return ab


def solve_banded(system: _System, free: BoolArray, damping: float) -> FloatArray | None:
    """Step h (T, n) of (H + damping I) h = -g on the free coordinates (banded Cholesky,
    LAPACK dpbtrf/dpbtrs); None if the matrix is not positive definite."""
    ab = band_matrix(system, free, damping)
    chol, info = lapack.dpbtrf(ab, lower=1, overwrite_ab=1)
    if info != 0:
        return None
    rhs = -np.where(free, system.g, 0.0).ravel()
    step, info = lapack.dpbtrs(chol, rhs, lower=1, overwrite_b=1)
    if info != 0:
        return None
    result: FloatArray = step.reshape(system.g.shape)
    return result


def solve_frames(system: _System, free: BoolArray, damping: FloatArray) -> FloatArray:
    """Per-frame steps (T, n) of (H(t, t) + damping_t I) h_t = -g_t on the free coordinates."""
    m = free.astype(np.float64)
    n = system.n_dof
    h = system.hd * (m[:, :, None] * m[:, None, :])
    diag = h.reshape(h.shape[0], -1)[:, :: n + 1]
    diag += np.where(free, damping[:, None], 1.0)
    rhs = -np.where(free, system.g, 0.0)
    result = np.linalg.solve(h, rhs[:, :, None])[..., 0]
    return np.asarray(result, dtype=np.float64)


# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Costs at a pose, the foot points' floor gaps and (optionally) the Gauss-Newton system."""

    frame_costs: dict[str, FloatArray]
    """(T,) weighted cost in each frame of every per-frame term."""
    clip_costs: dict[str, float]
    """Weighted cost of every coupled term."""
    gaps: FloatArray
    """(T, Pg) height above the margin of each foot collision point's lowest point."""
    gap_jac: FloatArray | None
    """(T, Pg, n) Jacobian of ``gaps``."""
    feet: FloatArray
    """(T, 2, 3) contact keypoints."""
    feet_jac: FloatArray | None
    """(T, 2, 3, n) their Jacobians."""
    system: _System | None

    @property
    def costs(self) -> dict[str, float]:
        """Weighted cost of every term."""
        out = {name: float(np.sum(c)) for name, c in self.frame_costs.items()}
        out.update(self.clip_costs)
        return out

    @property
    def frame_cost(self) -> FloatArray:
        """(T,) cost of the per-frame terms in each frame."""
        result: FloatArray = np.sum(list(self.frame_costs.values()), axis=0)
        return result

    def cost(self) -> float:
        return float(sum(self.costs.values()))


def _window(pb: _Problem, start: int, stop: int) -> tuple[FloatArray, FloatArray, BoolArray]:
    return pb.seg_target[start:stop], pb.root_target[start:stop], pb.contacts[start:stop]


@dataclass(frozen=True, eq=False)
class _Accumulator:
    """What the chunks of one evaluation fill in."""

    frame_costs: dict[str, FloatArray]
    clip_costs: dict[str, float]
    gaps: FloatArray
    gap_jac: FloatArray | None
    feet: FloatArray
    feet_jac: FloatArray | None
    system: _System | None

    @classmethod
    def empty(cls, n_frames: int, n_geo: int, n_dof: int, jacobian: bool) -> _Accumulator:
        return cls(
            frame_costs={},
            clip_costs={},
            gaps=np.empty((n_frames, n_geo)),
            gap_jac=np.empty((n_frames, n_geo, n_dof)) if jacobian else None,
            feet=np.empty((n_frames, 2, 3)),
            feet_jac=np.empty((n_frames, 2, 3, n_dof)) if jacobian else None,
            system=_System.zeros(n_frames, n_dof) if jacobian else None,
        )

    def add(self, name: str, res: Residual, frames: slice = slice(None)) -> None:
        """Cost of a residual of the given frames."""
        if isinstance(res, FrameResidual | DiagonalResidual):
            if name not in self.frame_costs:
                self.frame_costs[name] = np.zeros(self.gaps.shape[0])
            self.frame_costs[name][frames] += res.frame_cost()
        else:
            self.clip_costs[name] = self.clip_costs.get(name, 0.0) + res.cost()

    def evaluation(self) -> Evaluation:
        return Evaluation(
            self.frame_costs,
            self.clip_costs,
            self.gaps,
            self.gap_jac,
            self.feet,
            self.feet_jac,
            self.system,
        )


@dataclass(eq=False)
class _Evaluator:
    """Evaluates the objective at poses, chunk by chunk of ``chunk_frames`` frames.

    Per chunk the kinematics, residuals and their Gauss-Newton blocks are computed while
    they are in cache; terms that need no kinematics run on the whole clip.
    """

    problem: _Problem
    buffers: dict[int, FloatArray] = field(default_factory=dict)
    """Combination Jacobian arrays by frame count, reused between calls."""

    def __call__(self, pose: Pose, jacobian: bool, coupled: bool) -> Evaluation:
        """All terms at ``pose`` (``coupled``: with foot velocity and smoothness)."""
        pb, cfg = self.problem, self.problem.config
        acc = _Accumulator.empty(pb.n_frames, pb.geometry.radius.size, pb.n_dof, jacobian)
        step = max(cfg.chunk_frames, 1)
        for start in range(0, pb.n_frames, step):
            stop = min(start + step, pb.n_frames)
            reach = min(stop + 1, pb.n_frames) if coupled else stop
            self._chunk(pose, (start, stop, reach), acc, coupled)
        for name, res in self._clip_terms(pose, jacobian, True, coupled).items():
            acc.add(name, res)
            if acc.system is not None:
                acc.system.add(res)
        return acc.evaluation()

    def _chunk(
        self,
        pose: Pose,
        frames: tuple[int, int, int],
        acc: _Accumulator,
        coupled: bool,
    ) -> None:
        """Terms of frames start..stop-1 and, when coupled, the foot velocity of the
        frame pairs in start..reach-1 (reach = stop + 1 except at the clip's end)."""
        pb, cfg = self.problem, self.problem.config
        start, stop, reach = frames
        fk = forward_kinematics(pb.robot.tree, pose.frames(slice(start, reach)), pb.points)
        vals = combination_values(fk, pb.pattern)
        jac: FloatArray | None = None
        if acc.system is not None:
            jac = combination_jacobians(fk, pb.pattern, self.buffers.get(reach - start))
            self.buffers[reach - start] = jac
        m, own = stop - start, slice(start, stop)
        terms = self._frame_terms(vals[:m], None if jac is None else jac[:m], start, stop)
        for name, res in terms.items():
            acc.add(name, res, own)
        acc.gaps[own] = vals[:m, pb.foot_points, 2] - pb.geometry.radius - cfg.penetration_margin
        acc.feet[own] = vals[:m, pb.feet]
        if acc.gap_jac is not None and acc.feet_jac is not None and jac is not None:
            acc.gap_jac[own] = jac[:m, pb.foot_points, 2]
            acc.feet_jac[own] = jac[:m, pb.feet]
        pair = None
        if coupled and reach - start > 1:
            pair = self._foot_velocity(
                vals[:, pb.feet], None if jac is None else jac[:, pb.feet], start, reach
            )
            acc.add("foot_velocity", pair)
        if acc.system is not None:
            acc.system.window(start, stop).add_frames(list(terms.values()))
            if pair is not None:
                acc.system.window(start, reach).add_pair(pair)

    def _foot_velocity(
        self, feet: FloatArray, jac: FloatArray | None, start: int, stop: int
    ) -> PairResidual:
        pb, cfg = self.problem, self.problem.config
        return foot_velocity_residual(
            feet, jac, pb.contacts[start:stop], pb.fps, cfg.beta * cfg.foot_velocity_weight
        )

    def add_coupling(self, ev: Evaluation, pose: Pose) -> Evaluation:
        """``ev`` (a per-frame evaluation at ``pose``, consumed) with the coupled terms."""
        pb = self.problem
        system = ev.system
        acc = _Accumulator(
            dict(ev.frame_costs),
            dict(ev.clip_costs),
            ev.gaps,
            ev.gap_jac,
            ev.feet,
            ev.feet_jac,
            system,
        )
        pair = self._foot_velocity(ev.feet, ev.feet_jac, 0, pb.n_frames)
        acc.add("foot_velocity", pair)
        if system is not None and pb.n_frames > 1:
            system.add_pair(pair)
        for name, res in self._clip_terms(pose, system is not None, False, True).items():
            acc.add(name, res)
            if system is not None:
                system.add(res)
        return acc.evaluation()

    def _frame_terms(
        self, vals: FloatArray, jac: FloatArray | None, start: int, stop: int
    ) -> dict[str, FrameResidual]:
        """The kinematic per-frame terms of frames start..stop-1."""
        pb, cfg = self.problem, self.problem.config
        seg_target, root_target, contacts = _window(pb, start, stop)

        def j(index: slice) -> FloatArray | None:
            return None if jac is None else jac[:, index]

        feet, geo = vals[:, pb.feet], vals[:, pb.foot_points]
        terms: dict[str, FrameResidual] = {
            "vec": direction_residual(
                vals[:, pb.segments], j(pb.segments), seg_target, pb.seg_weight
            ),
            "root": point_residual(
                vals[:, pb.root.start],
                None if jac is None else jac[:, pb.root.start],
                root_target,
                pb.root_weight,
            ),
            "foot_height": self._foot_height(feet, geo, j(pb.feet), j(pb.foot_points), contacts),
            "penetration": penetration_residual(
                geo,
                j(pb.foot_points),
                pb.geometry.radius,
                cfg.penetration_margin,
                cfg.penetration_weight,
            ),
        }
        return terms

    def _foot_height(
        self,
        feet: FloatArray,
        geo: FloatArray,
        feet_jac: FloatArray | None,
        geo_jac: FloatArray | None,
        contacts: BoolArray,
    ) -> FrameResidual:
        pb = self.problem
        if pb.config.contact_height == "keypoint":
            return foot_height_residual(
                feet,
                feet_jac,
                pb.sole_height,
                contacts,
                pb.config.beta * pb.config.foot_height_weight,
            )
        return sole_height_residual(
            geo[:, pb.sole],
            None if geo_jac is None else geo_jac[:, pb.sole],
            pb.geometry.radius[pb.sole],
            pb.geometry.foot[pb.sole],
            contacts,
            pb.sole_weight,
        )

    def _clip_terms(
        self, pose: Pose, jacobian: bool, per_frame: bool, coupled: bool
    ) -> dict[str, Residual]:
        """Terms that need no kinematics: per frame orientation and posture; coupled the
        smoothness terms."""
        pb, cfg = self.problem, self.problem.config
        terms: dict[str, Residual] = {}
        if per_frame:
            terms["orientation"] = orientation_residual(
                pose.base_rot, pb.orient_target, cfg.base_orientation_weight, pb.n_dof, jacobian
            )
            terms["posture"] = posture_residual(pose.joints, pb.default, cfg.posture_weight)
        if coupled:
            terms["smooth"] = smoothness_residual(
                pose.base_pos, pose.joints, cfg.gamma * cfg.smooth_base_position_weight, cfg.gamma
            )
            terms["smooth_orientation"] = orientation_smoothness_residual(
                pose.base_rot, cfg.gamma * cfg.smooth_base_orientation_weight, jacobian
            )
        return terms


def cost_breakdown(costs: dict[str, float]) -> dict[str, float]:
    """Weighted cost of every term, the paper groups and the total."""
    out = dict(costs)
    for group in ("L_vec", "L_foot", "L_smo"):
        out[group] = sum(v for k, v in costs.items() if PAPER_TERMS.get(k) == group)
    out["total"] = float(sum(costs.values()))
    return out


# --------------------------------------------------------------------------- steps


def free_coordinates(pose: Pose, g: FloatArray, lower: FloatArray, upper: FloatArray) -> BoolArray:
    """(T, n) False for joints at a bound whose gradient pushes them outwards."""
    free = np.ones(g.shape, dtype=np.bool_)
    q, gq = pose.joints, g[:, BASE_DOF:]
    held = ((q <= lower + _BOUND_EPS) & (gq > 0.0)) | ((q >= upper - _BOUND_EPS) & (gq < 0.0))
    free[:, BASE_DOF:] = ~held
    return free


def projected_step(pose: Pose, step: FloatArray, lower: FloatArray, upper: FloatArray) -> Pose:
    """The pose moved by ``step`` with its joints clipped to the limits."""
    moved = pose.retract(step)
    return Pose(moved.base_pos, moved.base_rot, np.clip(moved.joints, lower, upper))


def model_decrease(system: _System, step: FloatArray, damping: FloatArray | float) -> float:
    """Decrease of the Gauss-Newton model |r + J h|^2 for the solution h of
    (H + damping I) h = -g: h . (damping h - g) (Nielsen), >= 0."""
    lam = np.asarray(damping, dtype=np.float64)
    lam = lam[:, None] if lam.ndim == 1 else lam
    return float(np.sum(step * (lam * step - system.g)))


# --------------------------------------------------------------------------- floor guard


def pin_rows(ev: Evaluation, pinned: BoolArray, weight: float) -> FrameResidual:
    """Rows sqrt(w) * (gap + J step) for the ``pinned`` foot points that are not below the
    floor (those below already have their penetration row)."""
    assert ev.gap_jac is not None
    scale = np.sqrt(weight) * (pinned & (ev.gaps >= 0.0))
    return FrameResidual(scale * ev.gaps, scale[..., None] * ev.gap_jac, sparse=True)


def _predicted_gaps(ev: Evaluation, step: FloatArray) -> FloatArray:
    assert ev.gap_jac is not None
    result: FloatArray = ev.gaps + (ev.gap_jac @ step[:, :, None])[..., 0]
    return result


@dataclass(frozen=True, eq=False)
class _Step:
    step: FloatArray
    active: BoolArray
    """(T, Pg) foot points the model puts below the floor (pinned next iteration)."""


def guarded_step(
    pb: _Problem,
    ev: Evaluation,
    system: _System,
    pinned: BoolArray,
    damping: FloatArray | float,
    solve: Callable[[_System], FloatArray | None],
) -> _Step | None:
    """A step that keeps foot points out of the floor in the linearised model.

    Points above the floor have no penetration residual, so the Gauss-Newton model does
    not see them. ``system`` already holds :func:`pin_rows` for the ``pinned`` points
    (those the previous step's model put below the floor), which hold them at the
    floor. After solving, if the step would push other points below the floor and the
    penetration cost this causes exceeds ``floor_guard_fraction`` of the model decrease,
    they are pinned too and the system re-solved (at most ``floor_guard_passes`` times).
    Returned ``active``: the points the final model keeps below the floor (a pinned
    point that the other terms pull upwards ends slightly above and is released).
    """
    cfg = pb.config
    weight = cfg.penetration_weight
    step = solve(system)
    base, added = system, np.zeros_like(pinned)
    for _ in range(cfg.floor_guard_passes):
        if step is None:
            return None
        predicted = _predicted_gaps(ev, step)
        new = (predicted < 0.0) & (ev.gaps >= 0.0) & ~pinned & ~added
        if not new.any():
            break
        crossing = weight * float(np.sum(predicted[new] ** 2))
        if crossing <= cfg.floor_guard_fraction * model_decrease(base, step, damping):
            break
        added |= new
        system = base.copy_frames()
        system.add_frames([pin_rows(ev, added, weight)])
        step = solve(system)
    if step is None:
        return None
    return _Step(step, _predicted_gaps(ev, step) < 0.0)


# --------------------------------------------------------------------------- loops


def _initial_pose(pb: _Problem) -> Pose:
    n_frames = pb.n_frames
    rot = pb.orient_target.copy()
    joints = np.broadcast_to(pb.default, (n_frames, pb.default.size)).copy()
    rest = Pose(np.zeros((1, 3)), np.eye(3)[None], joints[:1])
    fk = forward_kinematics(pb.robot.tree, rest, pb.points)
    offset = combination_values(fk, pb.pattern)[0, pb.root.start]
    base_pos = pb.root_target - rot @ offset
    return Pose(base_pos, rot, joints)


def run_means(values: FloatArray, mask: BoolArray) -> FloatArray:
    """(T, F, D) mean of (T, F, D) ``values`` over each run of True in (T, F) ``mask``
    (left as is outside the runs)."""
    out = values.copy()
    for f in range(mask.shape[1]):
        m = mask[:, f]
        if not m.any():
            continue
        start = m & ~np.concatenate([[False], m[:-1]])
        run = np.cumsum(start) - 1
        ids, vals = run[m], values[m, f]
        count = np.bincount(ids)
        for d in range(values.shape[2]):
            out[m, f, d] = (np.bincount(ids, weights=vals[:, d]) / count)[ids]
    return out


def warm_start(pb: _Problem, evaluate: _Evaluator, pose: Pose) -> tuple[Pose, Evaluation]:
    """Per-frame Levenberg-Marquardt from ``pose`` (every frame independent, batched).

    The second half of the iterations also pulls every contact foot to its footprint
    (mean xy over the contact run after the first half). Returns the pose and its
    per-frame evaluation (without the footprint pull).
    """
    cfg = pb.config
    first = (cfg.warm_start_iterations + 1) // 2
    ev = evaluate(pose, jacobian=True, coupled=False)
    pose, ev = _frame_lm(pb, evaluate, pose, ev, first, None)
    if cfg.anchor_weight > 0.0 and cfg.warm_start_iterations > first:
        anchors = run_means(ev.feet[..., :2], pb.contacts)
        pose, ev = _frame_lm(pb, evaluate, pose, ev, cfg.warm_start_iterations - first, anchors)
    return pose, ev


def _anchor_rows(pb: _Problem, ev: Evaluation, anchors: FloatArray | None) -> list[FrameResidual]:
    if anchors is None:
        return []
    return [anchor_residual(ev.feet, ev.feet_jac, anchors, pb.contacts, pb.config.anchor_weight)]


def _frame_lm(
    pb: _Problem,
    evaluate: _Evaluator,
    pose: Pose,
    ev: Evaluation,
    iterations: int,
    anchors: FloatArray | None,
) -> tuple[Pose, Evaluation]:
    """``iterations`` per-frame LM steps, each frame with its own damping and acceptance;
    ``anchors`` (T, 2, 2): footprints the contact feet are pulled to."""
    cfg = pb.config
    assert ev.system is not None
    damping = np.full(
        pb.n_frames, max(cfg.initial_damping * ev.system.mean_diagonal(), cfg.min_damping)
    )
    pinned = np.zeros(ev.gaps.shape, dtype=np.bool_)
    extra = _anchor_rows(pb, ev, anchors)
    cost = ev.frame_cost + sum((r.frame_cost() for r in extra), np.zeros(pb.n_frames))
    for _ in range(iterations):
        system = ev.system
        assert system is not None
        rows = extra + ([pin_rows(ev, pinned, cfg.penetration_weight)] if pinned.any() else [])
        if rows:
            system = system.copy_frames()
            system.add_frames(rows)
        free = free_coordinates(pose, system.g, pb.lower, pb.upper)
        lam = damping
        guarded = guarded_step(
            pb, ev, system, pinned, lam, partial(solve_frames, free=free, damping=lam)
        )
        assert guarded is not None
        trial = projected_step(pose, guarded.step, pb.lower, pb.upper)
        trial_ev = evaluate(trial, jacobian=True, coupled=False)
        trial_extra = _anchor_rows(pb, trial_ev, anchors)
        trial_cost = trial_ev.frame_cost + sum(
            (r.frame_cost() for r in trial_extra), np.zeros(pb.n_frames)
        )
        better = trial_cost < cost
        pose = _select(better, trial, pose)
        ev = _select_evaluation(better, trial_ev, ev)
        extra = _anchor_rows(pb, ev, anchors)
        cost = np.where(better, trial_cost, cost)
        pinned = np.where(better[:, None], guarded.active, pinned)
        damping = np.maximum(
            np.where(better, damping * cfg.damping_down, damping * cfg.damping_up), cfg.min_damping
        )
    return pose, ev


def _select(mask: BoolArray, a: Pose, b: Pose) -> Pose:
    return Pose(
        np.where(mask[:, None], a.base_pos, b.base_pos),
        np.where(mask[:, None, None], a.base_rot, b.base_rot),
        np.where(mask[:, None], a.joints, b.joints),
    )


def _select_evaluation(mask: BoolArray, a: Evaluation, b: Evaluation) -> Evaluation:
    """Per frame, ``a`` where ``mask`` else ``b`` (per-frame evaluations only)."""
    if mask.all():
        return a
    if not mask.any():
        return b
    assert a.gap_jac is not None and b.gap_jac is not None
    assert a.system is not None and b.system is not None
    m2, m3 = mask[:, None], mask[:, None, None]
    system = _System(
        np.where(m3, a.system.hd, b.system.hd),
        a.system.h1,
        a.system.h2d,
        a.system.h2r,
        np.where(m2, a.system.g, b.system.g),
    )
    assert a.feet_jac is not None and b.feet_jac is not None
    return Evaluation(
        {name: np.where(mask, c, b.frame_costs[name]) for name, c in a.frame_costs.items()},
        {},
        np.where(m2, a.gaps, b.gaps),
        np.where(m3, a.gap_jac, b.gap_jac),
        np.where(m3, a.feet, b.feet),
        np.where(mask[:, None, None, None], a.feet_jac, b.feet_jac),
        system,
    )


@dataclass
class _ClipResult:
    pose: Pose
    evaluation: Evaluation
    iterations: int
    rejected: int
    converged: bool
    initial_cost: float


def whole_clip(pb: _Problem, evaluate: _Evaluator, pose: Pose, ev: Evaluation) -> _ClipResult:
    """Levenberg-Marquardt on all frames together (banded normal equations) from ``pose``
    and its per-frame evaluation ``ev`` (consumed)."""
    cfg = pb.config
    ev = evaluate.add_coupling(ev, pose)
    cost = initial = ev.cost()
    damping = -1.0
    iterations = rejected = streak = 0
    converged = False
    pinned = np.zeros(ev.gaps.shape, dtype=np.bool_)
    while iterations < cfg.max_iterations:
        iterations += 1
        system = ev.system
        assert system is not None
        if damping < 0:
            damping = max(cfg.initial_damping * system.mean_diagonal(), cfg.min_damping)
        free = free_coordinates(pose, system.g, pb.lower, pb.upper)
        lam = damping
        guarded = guarded_step(
            pb, ev, system, pinned, lam, partial(solve_banded, free=free, damping=lam)
        )
        trial_ev = None
        if guarded is not None:
            trial = projected_step(pose, guarded.step, pb.lower, pb.upper)
            last = iterations == cfg.max_iterations
            trial_ev = evaluate(trial, jacobian=not last, coupled=True)
        if guarded is None or trial_ev is None or not trial_ev.cost() < cost:
            rejected += 1
            streak += 1
            damping *= cfg.damping_up
            if streak >= cfg.max_rejections:
                break
            continue
        streak = 0
        decrease = (cost - trial_ev.cost()) / max(cost, 1e-300)
        pose, ev, cost = trial, trial_ev, trial_ev.cost()
        pinned = guarded.active
        damping = max(damping * cfg.damping_down, cfg.min_damping)
        if decrease < cfg.tolerance:
            converged = True
            break
        if ev.system is not None and pinned.any():
            ev.system.add_frames([pin_rows(ev, pinned, cfg.penetration_weight)])
    return _ClipResult(pose, ev, iterations, rejected, converged, initial)


# --------------------------------------------------------------------------- output


def _lowest(pb: _Problem, points: FloatArray) -> FloatArray:
    """(T, 2) lowest height of each foot's collision points."""
    geo = points[:, pb.geometry_start :]
    heights = geo[..., 2] - pb.geometry.radius
    out = np.empty((points.shape[0], 2))
    for f in range(2):
        out[:, f] = heights[:, pb.geometry.foot == f].min(axis=1)
    return out


def lift_out_of_floor(pb: _Problem, pose: Pose) -> tuple[Pose, float]:
    """Pose with the base raised where a foot point is below the floor; the largest lift."""
    points = forward_kinematics(pb.robot.tree, pose, pb.points).points
    lowest = _lowest(pb, points).min(axis=1)
    lift = np.where(lowest < 0.0, pb.config.final_clearance - lowest, 0.0)
    base = pose.base_pos.copy()
    base[:, 2] += lift
    return Pose(base, pose.base_rot, pose.joints), float(lift.max(initial=0.0))


def continuous_quaternions(rot: FloatArray) -> FloatArray:
    """(T, 4) wxyz quaternions, the first with w >= 0 and each next on the same side."""
    quat = rotation_to_quat(rot)
    if quat.shape[0] > 1:
        flips = np.sum(quat[1:] * quat[:-1], axis=1) < 0.0
        sign = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
        quat = quat * sign[:, None]
    return quat


def _trajectory(
    human: HumanMotion, pb: _Problem, pose: Pose, stats: SolverStats
) -> RobotTrajectory:
    robot = pb.robot
    keypoints = forward_kinematics(robot.tree, pose, robot.keypoints).points
    points = forward_kinematics(robot.tree, pose, pb.points).points
    return RobotTrajectory(
        name=human.name,
        fps=float(human.fps),
        joint_names=tuple(robot.profile.joints.active),
        keypoint_names=robot.keypoints.names,
        base_pos=pose.base_pos,
        base_quat=continuous_quaternions(pose.base_rot),
        joint_pos=pose.joints,
        keypoint_pos=keypoints,
        foot_clearance=_lowest(pb, points),
        stats=stats,
    )


def retarget_clip(
    human: HumanMotion, robot: RobotKinematics, config: SolverConfig | None = None
) -> RobotTrajectory:
    """Retarget one preprocessed human clip to the robot (see the module docstring)."""
    start = time.perf_counter()
    config = SolverConfig() if config is None else config
    pb = _problem(human, robot, config)
    evaluate = _Evaluator(pb)
    pose, ev = warm_start(pb, evaluate, _initial_pose(pb))
    result = whole_clip(pb, evaluate, pose, ev)
    pose, lift = lift_out_of_floor(pb, result.pose)
    final = result.evaluation if lift == 0.0 else evaluate(pose, jacobian=False, coupled=True)
    stats = SolverStats(
        warm_start_iterations=config.warm_start_iterations,
        iterations=result.iterations,
        rejected_steps=result.rejected,
        converged=result.converged,
        cost=cost_breakdown(final.costs),
        initial_cost=result.initial_cost,
        max_lift=lift,
        seconds=time.perf_counter() - start,
    )
    return _trajectory(human, pb, pose, stats)
