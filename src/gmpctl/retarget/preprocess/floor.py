"""The floor under the feet: a robust local fit that follows a slow drift."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from gmpctl.retarget.human import BoolArray, FloatArray
from gmpctl.retarget.preprocess.config import (
    _BISQUARE_C,
    _MIN_RESIDUAL,
    _ROBUST_ITERATIONS,
    FloorConfig,
    PreprocessConfig,
)
from gmpctl.retarget.preprocess.contacts import detect_contacts, rest_speeds

# --------------------------------------------------------------------------- floor


def _tricube(half_width: float) -> tuple[FloatArray, FloatArray]:
    reach = max(int(np.ceil(half_width)), 1)
    u = np.arange(-reach, reach + 1, dtype=np.float64)
    weights = np.clip(1.0 - np.abs(u / max(half_width, 1.0)) ** 3, 0.0, None) ** 3
    return u, weights


def _local_linear(weights: FloatArray, values: FloatArray, half_width: float) -> FloatArray:
    """(T,) local-linear fit at every frame of (T, F) samples with (T, F) weights."""
    u, kernel = _tricube(half_width)
    reach = (u.size - 1) // 2
    w = np.pad(weights.sum(axis=1), reach)
    wy = np.pad((weights * values).sum(axis=1), reach)
    win_w = sliding_window_view(w, u.size)
    win_wy = sliding_window_view(wy, u.size)
    s0, s1, s2 = win_w @ kernel, win_w @ (u * kernel), win_w @ (u * u * kernel)
    sy, suy = win_wy @ kernel, win_wy @ (u * kernel)
    det = s0 * s2 - s1 * s1
    good = det > 1e-9 * np.maximum(s0 * s2, 1e-300)
    local = np.where(s0 > 0, sy / np.where(s0 > 0, s0, 1.0), np.nan)
    fit = np.where(good, (s2 * sy - s1 * suy) / np.where(good, det, 1.0), local)
    return _fill_gaps(fit)


def _fill_gaps(values: FloatArray) -> FloatArray:
    """NaNs replaced by linear interpolation (constant beyond the ends)."""
    ok = np.isfinite(values)
    if ok.all() or not ok.any():
        return values
    t = np.arange(values.size)
    filled: FloatArray = np.interp(t, t[ok], values[ok])
    return filled


def _bisquare(residuals: FloatArray, weights: FloatArray) -> FloatArray:
    """Robustness weights of LOWESS from the residuals of the weighted samples."""
    scale = np.median(np.abs(residuals[weights > 0])) if (weights > 0).any() else 0.0
    if scale <= _MIN_RESIDUAL:
        return weights
    r = residuals / (_BISQUARE_C * scale)
    robust: FloatArray = weights * np.clip(1.0 - r * r, 0.0, None) ** 2
    return robust


def fit_floor(
    soles: FloatArray, contacts: BoolArray, fps: float, config: FloorConfig
) -> FloatArray:
    """(T,) floor height through (T, F) sole heights at contact frames."""
    if not contacts.any():
        return np.full(soles.shape[0], float(np.percentile(soles, 5)))
    if config.model == "constant":
        return np.full(soles.shape[0], float(np.median(soles[contacts])))
    weights = contacts.astype(np.float64)
    floor = _local_linear(weights, soles, config.bandwidth_s * fps)
    for _ in range(_ROBUST_ITERATIONS):
        robust = _bisquare(soles - floor[:, None], weights)
        floor = _local_linear(robust, soles, config.bandwidth_s * fps)
    return floor


def _joint_offsets(heights: FloatArray, contacts: BoolArray, clearance: float) -> FloatArray:
    """(F, J) height of each foot joint above the sole when flat (from contact frames)."""
    above = heights - heights.min(axis=2, keepdims=True)
    offsets = np.empty(heights.shape[1:])
    for f in range(heights.shape[1]):
        rows = above[contacts[:, f], f] if contacts[:, f].any() else above[:, f]
        offsets[f] = np.median(rows, axis=0)
    return offsets + clearance


def floor_and_contacts(
    feet: FloatArray, fps: float, config: PreprocessConfig
) -> tuple[FloatArray, BoolArray, FloatArray]:
    """Floor (T,), contacts (T, F) and sole heights above the floor (T, F).

    ``feet`` (T, F, J, 3): for each foot, the positions of its contact joints.
    The sole height of a foot is min over its joints of (joint height - the joint's
    height above the sole when flat); contact needs a low sole and a slow foot
    (the slowest of its joints).
    """
    heights = feet[..., 2]
    speeds = rest_speeds(feet, fps).min(axis=2)
    contacts = speeds < config.contact.speed_on
    for _ in range(config.floor.iterations):
        soles = (heights - _joint_offsets(heights, contacts, config.floor.clearance)).min(axis=2)
        floor = fit_floor(soles, contacts, fps, config.floor)
        above = soles - floor[:, None]
        contacts = detect_contacts(above, speeds, config.contact)
    return floor, contacts, above
