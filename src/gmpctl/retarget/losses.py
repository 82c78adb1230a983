"""Residuals of the retargeting objective and their Jacobians, vectorised over frames.

Every term is a residual vector whose squared norm is its cost (weights are folded in
as square roots). Jacobians are with respect to the per-frame tangent of
:mod:`gmpctl.retarget.kinematics` (base translation 3, world-frame base rotation 3,
active joints J; n = 6 + J columns). Residuals come in five shapes, by which frames
a row depends on:

* :class:`FrameResidual`: row block t depends on frame t only (dense (T, m, n) Jacobian);
* :class:`DiagonalResidual`: entry (t, i) depends on coordinate i of frame t only;
* :class:`PairResidual`: row block t depends on frames t and t + 1;
* :class:`SecondDifference`: w * (x_{t+2} - 2 x_{t+1} + x_t) on the vector coordinates;
* :class:`TripleResidual`: row block t depends on a few columns of frames t, t+1, t+2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gmpctl.retarget.kinematics import (
    BASE_DOF,
    so3_left_jacobian_inverse,
    so3_log,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


# --------------------------------------------------------------------------- shapes


@dataclass(frozen=True, eq=False)
class FrameResidual:
    """r (T, m); jac (T, m, c) = d r[t] / d x[t, col0 : col0 + c] (None when not requested).

    ``sparse`` marks residuals that are zero in most frames (only frames with a nonzero
    row need assembling).
    """

    r: FloatArray
    jac: FloatArray | None
    col0: int = 0
    sparse: bool = False

    def cost(self) -> float:
        return float(np.sum(self.r * self.r))

    def frame_cost(self) -> FloatArray:
        """(T,) cost of each frame."""
        result: FloatArray = np.sum(self.r * self.r, axis=1)
        return result


@dataclass(frozen=True, eq=False)
class DiagonalResidual:
    """r (T, n); r[t, i] depends on x[t, i] only, with derivative d[i] (n,)."""

    r: FloatArray
    d: FloatArray

    def cost(self) -> float:
        return float(np.sum(self.r * self.r))

    def frame_cost(self) -> FloatArray:
        result: FloatArray = np.sum(self.r * self.r, axis=1)
        return result


@dataclass(frozen=True, eq=False)
class PairResidual:
    """r (T - 1, m); jac0 / jac1 (T - 1, m, n) wrt frames t and t + 1."""

    r: FloatArray
    jac0: FloatArray | None
    jac1: FloatArray | None

    def cost(self) -> float:
        return float(np.sum(self.r * self.r))


@dataclass(frozen=True, eq=False)
class SecondDifference:
    """r (T - 2, n) = w * (x_{t+2} - 2 x_{t+1} + x_t); w (n,) is 0 on non-vector columns."""

    r: FloatArray
    w: FloatArray

    def cost(self) -> float:
        return float(np.sum(self.r * self.r))


@dataclass(frozen=True, eq=False)
class TripleResidual:
    """r (T - 2, m); jac (T - 2, 3, m, c) wrt columns col0 : col0 + c of frames t, t+1, t+2."""

    r: FloatArray
    jac: FloatArray | None
    col0: int

    def cost(self) -> float:
        return float(np.sum(self.r * self.r))


Residual = FrameResidual | DiagonalResidual | PairResidual | SecondDifference | TripleResidual


# --------------------------------------------------------------------------- terms


def direction_residual(
    d: FloatArray, jac: FloatArray | None, target: FloatArray, weight: FloatArray
) -> FrameResidual:
    """sqrt(w_s) * (u_robot - u_human) per segment s: rows (T, 3 S).

    ``d`` (T, S, 3) robot segment vectors (to - from), ``jac`` (T, S, 3, n) their
    Jacobians, ``target`` (T, S, 3) unit human directions, ``weight`` (S,).
    """
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    u = d / length
    sw = np.sqrt(weight)[None, :, None]
    r = (sw * (u - target)).reshape(d.shape[0], -1)
    if jac is None:
        return FrameResidual(r, None)
    proj = (np.eye(3) - u[..., :, None] * u[..., None, :]) * (sw / length)[..., None]
    result = proj @ jac
    return FrameResidual(r, result.reshape(d.shape[0], -1, jac.shape[-1]))


def point_residual(
    point: FloatArray, jac: FloatArray | None, target: FloatArray, weight: FloatArray
) -> FrameResidual:
    """sqrt(w_k) * (point_k - target_k) per axis k: rows (T, 3); ``weight`` (3,)."""
    sw = np.sqrt(weight)
    r = sw * (point - target)
    return FrameResidual(r, None if jac is None else sw[None, :, None] * jac)


def orientation_residual(
    base_rot: FloatArray,
    target_rot: FloatArray,
    weight: float,
    n_dof: int,
    with_jacobian: bool = True,
) -> FrameResidual:
    """sqrt(w) * log(R_base R_target^T): rows (T, 3); Jacobian J_l^-1 on the rotation columns."""
    phi = so3_log(base_rot @ np.swapaxes(target_rot, -1, -2))
    sw = np.sqrt(weight)
    if not with_jacobian:
        return FrameResidual(sw * phi, None, col0=3)
    return FrameResidual(sw * phi, sw * so3_left_jacobian_inverse(phi), col0=3)


def foot_height_residual(
    foot: FloatArray,
    jac: FloatArray | None,
    sole_height: FloatArray,
    contact: BoolArray,
    weight: float,
) -> FrameResidual:
    """sqrt(w) * (z - sole height) of each foot keypoint in contact: rows (T, F).

    ``foot`` (T, F, 3), ``jac`` (T, F, 3, n), ``sole_height`` (F,), ``contact`` (T, F).
    """
    scale = np.sqrt(weight) * contact.astype(np.float64)
    r = scale * (foot[..., 2] - sole_height)
    return FrameResidual(r, None if jac is None else scale[..., None] * jac[..., 2, :])


def sole_height_residual(
    points: FloatArray,
    jac: FloatArray | None,
    radius: FloatArray,
    foot: npt.NDArray[np.int64],
    contact: BoolArray,
    weight: FloatArray,
) -> FrameResidual:
    """sqrt(w_p) * (z - radius) of each sole point in contact: rows (T, P).

    ``points`` (T, P, 3), ``foot`` (P,) the column of ``contact`` (T, C) of each point
    (its foot's, or its own), ``weight`` (P,): a flat foot on the floor has every residual
    zero.
    """
    scale = np.sqrt(weight) * contact[:, foot].astype(np.float64)
    r = scale * (points[..., 2] - radius)
    return FrameResidual(r, None if jac is None else scale[..., None] * jac[..., 2, :])


def anchor_residual(
    foot: FloatArray,
    jac: FloatArray | None,
    anchor: FloatArray,
    contact: BoolArray,
    weight: float,
) -> FrameResidual:
    """sqrt(w) * (xy - anchor xy) of each foot keypoint in contact: rows (T, 2 F).

    ``foot`` (T, F, 3), ``anchor`` (T, F, 2): a footprint the foot is pulled to.
    """
    scale = (np.sqrt(weight) * contact.astype(np.float64))[..., None]
    r = (scale * (foot[..., :2] - anchor)).reshape(foot.shape[0], -1)
    if jac is None:
        return FrameResidual(r, None)
    j = scale[..., None] * jac[..., :2, :]
    return FrameResidual(r, j.reshape(foot.shape[0], -1, jac.shape[-1]))


def contact_pairs(contact: BoolArray) -> BoolArray:
    """(T - 1, F) True where a foot is in contact at both t and t + 1."""
    result: BoolArray = contact[1:] & contact[:-1]
    return result


def foot_velocity_residual(
    foot: FloatArray,
    jac: FloatArray | None,
    contact: BoolArray,
    fps: float,
    weight: float,
) -> PairResidual:
    """sqrt(w) * fps * (p_{t+1} - p_t) of each foot keypoint in contact at t and t + 1.

    Rows (T - 1, 3 F): foot-major, x y z.
    """
    scale = (np.sqrt(weight) * fps * contact_pairs(contact).astype(np.float64))[..., None]
    n_pairs, rows = foot.shape[0] - 1, 3 * foot.shape[1]
    r = (scale * (foot[1:] - foot[:-1])).reshape(n_pairs, rows)
    if jac is None:
        return PairResidual(r, None, None)
    j1 = (scale[..., None] * jac[1:]).reshape(n_pairs, rows, jac.shape[-1])
    j0 = (-scale[..., None] * jac[:-1]).reshape(n_pairs, rows, jac.shape[-1])
    return PairResidual(r, j0, j1)


def penetration_residual(
    points: FloatArray,
    jac: FloatArray | None,
    radius: FloatArray,
    margin: float,
    weight: float,
) -> FrameResidual:
    """sqrt(w) * min(0, z - radius - margin) per foot point: rows (T, P).

    Zero (and with zero Jacobian) wherever the point is above the margin.
    """
    gap = points[..., 2] - radius - margin
    below = gap < 0.0
    sw = np.sqrt(weight)
    r = np.where(below, sw * gap, 0.0)
    if jac is None:
        return FrameResidual(r, None, sparse=True)
    return FrameResidual(r, (sw * below)[..., None] * jac[..., 2, :], sparse=True)


def posture_residual(joints: FloatArray, default: FloatArray, weight: float) -> DiagonalResidual:
    """sqrt(w) * (q - q_default) on the joint columns (base columns zero)."""
    sw = np.sqrt(weight)
    n_frames, n_joints = joints.shape
    r = np.zeros((n_frames, BASE_DOF + n_joints))
    r[:, BASE_DOF:] = sw * (joints - default)
    d = np.zeros(BASE_DOF + n_joints)
    d[BASE_DOF:] = sw
    return DiagonalResidual(r, d)


def smoothness_residual(
    base_pos: FloatArray, joints: FloatArray, position_weight: float, joint_weight: float
) -> SecondDifference:
    """Second differences of base position and joints (base rotation columns zero)."""
    x = np.concatenate([base_pos, np.zeros_like(base_pos), joints], axis=1)
    w = np.zeros(x.shape[1])
    w[0:3] = np.sqrt(position_weight)
    w[BASE_DOF:] = np.sqrt(joint_weight)
    r = w * (x[2:] - 2.0 * x[1:-1] + x[:-2])
    return SecondDifference(r, w)


def orientation_smoothness_residual(
    base_rot: FloatArray, weight: float, with_jacobian: bool = True
) -> TripleResidual:
    """sqrt(w) * (log(R_{t+2} R_{t+1}^T) - log(R_{t+1} R_t^T)): rows (T - 2, 3)."""
    omega = so3_log(base_rot[1:] @ np.swapaxes(base_rot[:-1], -1, -2))
    sw = np.sqrt(weight)
    r = sw * (omega[1:] - omega[:-1])
    if not with_jacobian:
        return TripleResidual(r, None, 3)
    jl = so3_left_jacobian_inverse(omega)
    jr = so3_left_jacobian_inverse(-omega)
    jac = np.empty((r.shape[0], 3, 3, 3))
    jac[:, 0] = sw * jr[:-1]
    jac[:, 1] = -sw * (jr[1:] + jl[:-1])
    jac[:, 2] = sw * jl[1:]
    return TripleResidual(r, jac, 3)


# --------------------------------------------------------------------------- dense views


def residual_vector(res: Residual) -> FloatArray:
    """All entries of a residual, flattened (the order of :func:`dense_jacobian`'s rows)."""
    return res.r.ravel()


def dense_jacobian(res: Residual, n_frames: int, n_dof: int) -> FloatArray:
    """(rows, T * n) Jacobian of ``res`` wrt the stacked tangent (for tests and debugging)."""
    rows = res.r.size
    out = np.zeros((rows, n_frames * n_dof))
    m = res.r.shape[1]
    for block in range(res.r.shape[0]):
        sl = slice(block * m, (block + 1) * m)
        _dense_block(res, block, out[sl], n_dof)
    return out


def _dense_block(res: Residual, t: int, out: FloatArray, n: int) -> None:
    if isinstance(res, FrameResidual):
        assert res.jac is not None
        start = t * n + res.col0
        out[:, start : start + res.jac.shape[-1]] = res.jac[t]
    elif isinstance(res, DiagonalResidual):
        out[:, t * n : (t + 1) * n] = np.diag(res.d)
    elif isinstance(res, PairResidual):
        assert res.jac0 is not None and res.jac1 is not None
        out[:, t * n : (t + 1) * n] = res.jac0[t]
        out[:, (t + 1) * n : (t + 2) * n] = res.jac1[t]
    elif isinstance(res, SecondDifference):
        for k, c in enumerate((1.0, -2.0, 1.0)):
            out[:, (t + k) * n : (t + k + 1) * n] += c * np.diag(res.w)
    else:
        assert res.jac is not None
        c = res.jac.shape[-1]
        for k in range(3):
            start = (t + k) * n + res.col0
            out[:, start : start + c] = res.jac[t, k]
