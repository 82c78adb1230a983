"""Jacobians of point combinations with respect to the pose tangent, batched, with their
sparsity pattern."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gmpctl.retarget.kinematics.fk import ForwardKinematics
from gmpctl.retarget.kinematics.points import PointSet
from gmpctl.retarget.kinematics.pose import BASE_DOF, FloatArray, IntArray
from gmpctl.retarget.kinematics.tree import KinematicTree

# --------------------------------------------------------------------------- Jacobians


@dataclass(frozen=True, eq=False)
class JacobianPattern:
    """Where the Jacobian of point combinations v = sum_i C[v, i] p_i can be nonzero.

    A pair q = (v, b) exists when joint b moves some point of v; its lever is
    ``lever_q = A[q] . p - csum_q o_b`` (A[q, i] = C[v, i] for the points i below b).
    ``flat_*`` index the flattened (V, 3, 6 + J) Jacobian of one frame.
    """

    coef: FloatArray
    """(V, P) combination coefficients C."""
    csum: FloatArray
    """(V,) sum of each combination's coefficients."""
    joint: IntArray
    """(Q,) joint of each pair."""
    lever: FloatArray
    """(Q, P) the matrix A."""
    lever_sum: FloatArray
    """(Q,) row sums of A."""
    flat_joint: tuple[IntArray, IntArray, IntArray]
    """Per row x, y, z: flat index of each pair's entry."""
    flat_base: tuple[IntArray, ...]
    """Flat indices of the base rotation entries (rows/cols 1/3, 2/3, 0/4, 2/4, 0/5, 1/5)."""
    flat_trans: IntArray
    """Flat indices of the base translation diagonal, rows x, y, z of each combination."""
    n_dof: int

    @property
    def n_combinations(self) -> int:
        return int(self.coef.shape[0])


def _ancestors(tree: KinematicTree, node: int) -> list[int]:
    """Active joints moving a point on ``node``, from the node up."""
    out, b = [], node - 1
    while b >= 0:
        if tree.active[b] >= 0:
            out.append(b)
        b = int(tree.parent_node[b]) - 1
    return out


def combination_pattern(tree: KinematicTree, points: PointSet, coef: FloatArray) -> JacobianPattern:
    """Pattern of the combinations ``coef`` (V, P) of ``points``."""
    coef = np.asarray(coef, dtype=np.float64)
    n_dof = BASE_DOF + tree.n_active
    moved_by = [set(_ancestors(tree, int(node))) for node in points.node]
    vv, jj, rows = [], [], []
    for v in range(coef.shape[0]):
        members = np.flatnonzero(coef[v])
        joints = sorted(set().union(*(moved_by[i] for i in members)) if members.size else set())
        for b in joints:
            row = np.zeros(points.n_points)
            below = [i for i in members if b in moved_by[i]]
            row[below] = coef[v, below]
            vv.append(v)
            jj.append(b)
            rows.append(row)
    combo = np.array(vv, dtype=np.int64)
    joint = np.array(jj, dtype=np.int64)
    lever = np.array(rows, dtype=np.float64).reshape(-1, points.n_points)
    column = BASE_DOF + tree.active[joint]
    start = np.arange(coef.shape[0], dtype=np.int64) * 3 * n_dof

    def flat(r: int) -> IntArray:
        return np.asarray(combo * 3 * n_dof + r * n_dof + column, dtype=np.int64)

    pairs = ((1, 3), (2, 3), (0, 4), (2, 4), (0, 5), (1, 5))
    return JacobianPattern(
        coef=coef,
        csum=coef.sum(axis=1),
        joint=joint,
        lever=lever,
        lever_sum=lever.sum(axis=1),
        flat_joint=(flat(0), flat(1), flat(2)),
        flat_base=tuple(start + r * n_dof + c for r, c in pairs),
        flat_trans=np.concatenate([start + r * n_dof + r for r in range(3)]),
        n_dof=n_dof,
    )


def jacobian_pattern(tree: KinematicTree, points: PointSet) -> JacobianPattern:
    """Pattern of the points themselves (the identity combination)."""
    return combination_pattern(tree, points, np.eye(points.n_points))


def combination_values(fk: ForwardKinematics, pattern: JacobianPattern) -> FloatArray:
    """(T, V, 3) the combinations' values."""
    values = pattern.coef @ fk.points_t
    return np.ascontiguousarray(values.T)


def combination_jacobians(
    fk: ForwardKinematics, pattern: JacobianPattern, out: FloatArray | None = None
) -> FloatArray:
    """(T, V, 3, 6 + J) Jacobians of the combinations wrt the tangent.

    ``out``, if given, must come from an earlier call with the same pattern and frame
    count: only the entries that can be nonzero are rewritten.
    """
    n_frames = fk.points.shape[0]
    shape = (n_frames, pattern.n_combinations, 3, pattern.n_dof)
    if out is None or out.shape != shape:
        out = np.zeros(shape)
        out.reshape(n_frames, -1)[:, pattern.flat_trans] = np.tile(pattern.csum, 3)
    flat = out.reshape(n_frames, -1)
    values = pattern.coef @ fk.points_t
    d = values - pattern.csum[:, None] * fk.pos[:, 0:1]
    # e_i x d for the world-frame base rotation columns.
    for index, value in zip(
        pattern.flat_base, (-d[2], d[1], d[2], -d[0], -d[1], d[0]), strict=True
    ):
        flat[:, index] = value.T
    if pattern.joint.size:
        a = fk.axis[:, pattern.joint]
        lever = (
            pattern.lever @ fk.points_t - pattern.lever_sum[:, None] * fk.pos[:, pattern.joint + 1]
        )
        fx, fy, fz = pattern.flat_joint
        flat[:, fx] = (a[1] * lever[2] - a[2] * lever[1]).T
        flat[:, fy] = (a[2] * lever[0] - a[0] * lever[2]).T
        flat[:, fz] = (a[0] * lever[1] - a[1] * lever[0]).T
    return out


def point_jacobians(
    fk: ForwardKinematics, pattern: JacobianPattern, out: FloatArray | None = None
) -> FloatArray:
    """(T, P, 3, 6 + J) point Jacobians (``pattern`` from :func:`jacobian_pattern`)."""
    return combination_jacobians(fk, pattern, out)
