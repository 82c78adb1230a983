"""The Gauss-Newton normal equations: block pentadiagonal over the whole clip (LAPACK band
storage, ``dpbtrf``), or one small system per frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from gmpctl.retarget.losses import (
    DiagonalResidual,
    FrameResidual,
    PairResidual,
    Residual,
    SecondDifference,
    TripleResidual,
)
from gmpctl.retarget.solver.common import _ROT, BoolArray, FloatArray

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
        """Rows on frames t and t + 1: H(t, t), H(t+1, t+1), H(t, t+1) and the gradient."""
        assert res.jac0 is not None and res.jac1 is not None
        a, b, r = res.jac0, res.jac1, res.r[:, :, None]
        at, bt = np.swapaxes(a, 1, 2), np.swapaxes(b, 1, 2)
        self.hd[:-1] += at @ a
        self.hd[1:] += bt @ b
        self.h1 += at @ b
        self.g[:-1] += (at @ r)[..., 0]
        self.g[1:] += (bt @ r)[..., 0]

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
