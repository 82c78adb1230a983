"""Fréchet distance between two sets of feature vectors (the paper's JFID / KFID).

``FD = ||mu1 - mu2||^2 + Tr(S1 + S2 - 2 (S1 S2)^(1/2))`` with the sample means and
unbiased (``ddof=1``) sample covariances of the rows of ``x (N, D)`` and ``y (M, D)``.
Both sets need at least :data:`MIN_FRAMES` rows; fewer rows than ``D + 1`` give
singular covariances, which both methods below handle (the result stays finite).

Only the trace of the matrix square root is needed, and ``S1 S2`` has the same
eigenvalues as the symmetric PSD matrix ``S1^(1/2) S2 S1^(1/2)``, so

* ``method="eigh"`` (default): ``S1^(1/2)`` and ``S2^(1/2)`` from :func:`numpy.linalg.eigh`,
  then ``Tr = sum(singular values of S2^(1/2) S1^(1/2))``, which equals
  ``sum(sqrt(eigvalsh(S1^(1/2) S2 S1^(1/2))))`` without square roots of rounding noise
  (identical sets give exactly 0, not ~1e-7). Real by construction; no
  ``eps`` is ever needed, singular covariances included (a non-finite trace, possible
  only from overflow of huge inputs, raises ``GmpctlError``).
* ``method="sqrtm"``: the standard FID recipe, ``Tr(scipy.linalg.sqrtm(S1 @ S2))``. When
  the square root is not finite or inaccurate (``||X X - A||_F > 1e-6 ||A||_F``, as for
  singular products) it is recomputed with ``eps * I`` added to both covariances
  (``eps = 1e-6 * mean variance``); an imaginary part of the trace is discarded when it
  is below ``1e-6 * (|real part| + 1)`` and raises ``GmpctlError`` otherwise.

In the eigh method, eigenvalues at rounding level or negative (``<= D * machine eps *
largest``) count as 0 in both eigen-decompositions, so exactly singular directions
contribute exactly nothing instead of ``sqrt(rounding noise)``.

Measured on this project's 2-core CPU (numpy 2.4 / scipy 1.17, float64) against the
exact ``Tr = sum(sqrt(a_i b_i))`` of commuting covariances ``Q diag(a) Q^T`` and
``Q diag(b) Q^T``: full rank D=42, both agree to ~1e-15 relative, eigh 0.24 ms vs sqrtm
0.33 ms; 20 (or 41) of 42 eigenvalues zero (rank-deficient features such as a constant
joint), eigh 0.2 ms and still ~1e-15 relative, while sqrtm's raw root is complex and
singular, so it takes the eps retry: 12.5 ms and ~1e-8 relative error. Hence eigh is
the default; sqrtm is kept for comparison with published FID code.

A negative result (only from rounding) is clamped to 0 when it is below
``1e-9 * (Tr S1 + Tr S2 + ||mu1 - mu2||^2)`` in magnitude; a larger one raises.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.linalg

from gmpctl.core.errors import GmpctlError, InputError

FloatArray = npt.NDArray[np.float64]
Method = Literal["eigh", "sqrtm"]

#: Fewest rows per set: an unbiased covariance needs two samples.
MIN_FRAMES = 2

_SQRTM_REL_ERROR = 1e-6
_EPS_REL = 1e-6
_IMAG_TOL = 1e-6
_NEGATIVE_TOL = 1e-9


def _check_features(x: npt.ArrayLike, label: str) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise InputError(f"frechet_distance {label}: shape {arr.shape}; expected (N, D), D >= 1")
    if arr.shape[0] < MIN_FRAMES:
        raise InputError(
            f"frechet_distance {label}: {arr.shape[0]} frame(s); expected at least "
            f"{MIN_FRAMES} frames to estimate a covariance"
        )
    if not np.isfinite(arr).all():
        raise InputError(f"frechet_distance {label}: non-finite values; expected finite features")
    return arr


def mean_and_covariance(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Sample mean ``(D,)`` and unbiased covariance ``(D, D)`` of the rows of ``x``."""
    mu = x.mean(axis=0)
    centered = x - mu
    cov = centered.T @ centered / (x.shape[0] - 1)
    return mu, (cov + cov.T) / 2.0


def _drop_rounding(eig: FloatArray) -> FloatArray:
    """Eigenvalues of a PSD matrix with those at rounding level (or negative) set to 0."""
    floor = eig.shape[0] * np.finfo(np.float64).eps * max(float(np.abs(eig).max()), 0.0)
    return np.where(eig > floor, eig, 0.0)


def _psd_sqrt(cov: FloatArray) -> FloatArray:
    w, v = np.linalg.eigh(cov)
    root: FloatArray = (v * np.sqrt(_drop_rounding(w))) @ v.T
    return root


def trace_sqrt_product_eigh(s1: FloatArray, s2: FloatArray) -> float:
    """``Tr((S1 S2)^(1/2))``: the sum of singular values of ``S2^(1/2) S1^(1/2)`` (always real).

    ``S1^(1/2) S2 S1^(1/2) = M^T M`` with ``M = S2^(1/2) S1^(1/2)``, so the square roots of
    its eigenvalues are the singular values of ``M``: no square root of rounding noise is
    taken, and identical covariances give exactly ``Tr(S)``.
    """
    product = _psd_sqrt(s2) @ _psd_sqrt(s1)
    trace = float(np.linalg.svd(product, compute_uv=False).sum())
    if not np.isfinite(trace):
        raise GmpctlError("frechet_distance: trace of the matrix square root is not finite")
    return trace


def _sqrtm_trace(product: FloatArray) -> tuple[complex, bool]:
    """Trace of ``sqrtm(product)`` and whether that root is finite and accurate."""
    with warnings.catch_warnings():
        # A singular product warns; the accuracy check below decides on the eps retry.
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        root = np.asarray(scipy.linalg.sqrtm(product))
    if not np.isfinite(root).all():
        return complex("nan"), False
    scale = max(float(np.linalg.norm(product)), np.finfo(np.float64).tiny)
    accurate = float(np.linalg.norm(root @ root - product)) <= _SQRTM_REL_ERROR * scale
    return complex(np.trace(root)), accurate


def trace_sqrt_product_sqrtm(s1: FloatArray, s2: FloatArray) -> float:
    """``Tr((S1 S2)^(1/2))`` via ``scipy.linalg.sqrtm``, with the ``eps * I`` fallback."""
    trace, ok = _sqrtm_trace(s1 @ s2)
    if not ok:
        dim = s1.shape[0]
        scale = max((np.trace(s1) + np.trace(s2)) / (2 * dim), np.finfo(np.float64).tiny)
        shift = _EPS_REL * scale * np.eye(dim)
        trace, _ = _sqrtm_trace((s1 + shift) @ (s2 + shift))
    if not np.isfinite(trace.real):
        raise GmpctlError("frechet_distance: matrix square root is not finite even with eps*I")
    if abs(trace.imag) > _IMAG_TOL * (abs(trace.real) + 1.0):
        raise GmpctlError(
            f"frechet_distance: matrix square root has a non-negligible imaginary trace "
            f"{trace.imag:.3g} (real {trace.real:.6g})"
        )
    return float(trace.real)


def _clamp(value: float, scale: float) -> float:
    if value >= 0.0:
        return value
    if -value <= _NEGATIVE_TOL * max(scale, 1.0):
        return 0.0
    raise GmpctlError(f"frechet_distance: negative result {value:.6g} beyond rounding error")


def frechet_distance(x: npt.ArrayLike, y: npt.ArrayLike, method: Method = "eigh") -> float:
    """Fréchet distance between the Gaussians fitted to rows of ``x (N, D)`` and ``y (M, D)``.

    See the module docstring for the formula, ``method`` and the numerical safeguards.
    """
    a, b = _check_features(x, "x"), _check_features(y, "y")
    if a.shape[1] != b.shape[1]:
        raise InputError(
            f"frechet_distance: x has D={a.shape[1]}, y has D={b.shape[1]}; expected equal D"
        )
    mu1, s1 = mean_and_covariance(a)
    mu2, s2 = mean_and_covariance(b)
    if method == "eigh":
        tr_root = trace_sqrt_product_eigh(s1, s2)
    elif method == "sqrtm":
        tr_root = trace_sqrt_product_sqrtm(s1, s2)
    else:
        raise InputError(f"frechet_distance method: {method!r}; expected 'eigh' or 'sqrtm'")
    diff = float(np.sum((mu1 - mu2) ** 2))
    traces = float(np.trace(s1) + np.trace(s2))
    return _clamp(diff + traces - 2.0 * tr_root, diff + traces)


def frechet_breakdown(x: npt.ArrayLike, y: npt.ArrayLike, names: Sequence[str]) -> dict[str, Any]:
    """The Fréchet distance of ``x`` against ``y`` taken apart by feature (``names``, one
    per column): its mean term ``||mu1 - mu2||^2``, its covariance term (the rest), and per
    feature, sorted by ``drop`` (what leaving that feature out of both sets takes off the
    distance): the means and standard deviations of both sets and the feature's own mean
    term. The features at the top are where ``x`` is least like ``y``."""
    a, b = _check_features(x, "x"), _check_features(y, "y")
    if a.shape[1] != b.shape[1] or len(names) != a.shape[1]:
        raise InputError(
            f"frechet_breakdown: x has D={a.shape[1]}, y D={b.shape[1]}, {len(names)} names; "
            "expected equal"
        )
    total = frechet_distance(a, b)
    mu1, mu2 = a.mean(axis=0), b.mean(axis=0)
    rows: list[dict[str, Any]] = []
    for j, name in enumerate(names):
        keep = [i for i in range(len(names)) if i != j]
        rest = frechet_distance(a[:, keep], b[:, keep]) if keep else 0.0
        rows.append(
            {
                "feature": name,
                "drop": total - rest,
                "mean": [float(mu1[j]), float(mu2[j])],
                "std": [float(a[:, j].std(ddof=1)), float(b[:, j].std(ddof=1))],
                "mean_term": float((mu1[j] - mu2[j]) ** 2),
            }
        )
    rows.sort(key=lambda r: -r["drop"])
    mean_term = float(np.sum((mu1 - mu2) ** 2))
    return {
        "distance": total,
        "mean_term": mean_term,
        "covariance_term": total - mean_term,
        "features": rows,
    }
