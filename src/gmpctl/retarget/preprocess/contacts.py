"""Foot contacts: height and speed thresholds with hysteresis and minimum run lengths."""

from __future__ import annotations

import numpy as np

from gmpctl.retarget.human import BoolArray, FloatArray
from gmpctl.retarget.preprocess.config import ContactConfig, IntArray

# --------------------------------------------------------------------------- runs


def _runs(mask: BoolArray) -> tuple[IntArray, IntArray, BoolArray]:
    """Start, length and value of each run of equal values of a 1-D mask."""
    if mask.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0, dtype=np.bool_)
    starts = np.concatenate([[0], np.flatnonzero(mask[1:] != mask[:-1]) + 1]).astype(np.int64)
    lengths = np.diff(np.concatenate([starts, [mask.size]])).astype(np.int64)
    return starts, lengths, mask[starts]


def _set_runs(mask: BoolArray, pick: BoolArray, starts: IntArray, lengths: IntArray) -> BoolArray:
    """``mask`` with the picked runs inverted."""
    out = mask.copy()
    change = np.zeros(mask.size + 1, dtype=np.int64)
    np.add.at(change, starts[pick], 1)
    np.add.at(change, starts[pick] + lengths[pick], -1)
    flip = np.cumsum(change[:-1]) > 0
    out[flip] = ~out[flip]
    return out


def clean_runs(mask: BoolArray, min_on: int, min_off: int) -> BoolArray:
    """Fill interior False gaps shorter than ``min_off``, then drop True runs shorter than
    ``min_on`` (1-D)."""
    starts, lengths, values = _runs(mask)
    interior = (starts > 0) & (starts + lengths < mask.size)
    mask = _set_runs(mask, ~values & interior & (lengths < min_off), starts, lengths)
    starts, lengths, values = _runs(mask)
    return _set_runs(mask, values & (lengths < min_on), starts, lengths)


def hysteresis(strict: BoolArray, loose: BoolArray) -> BoolArray:
    """(T, ...) True from a frame where ``strict`` holds while ``loose`` keeps holding."""
    state = np.where(strict, 1, np.where(loose, -1, 0))
    index = np.arange(state.shape[0]).reshape((-1,) + (1,) * (state.ndim - 1))
    last = np.maximum.accumulate(np.where(state >= 0, index, 0), axis=0)
    settled = np.take_along_axis(state, last, axis=0)
    return np.asarray(settled == 1, dtype=np.bool_)


# --------------------------------------------------------------------------- contacts


def detect_contacts(heights: FloatArray, speeds: FloatArray, config: ContactConfig) -> BoolArray:
    """(T, F) contacts from sole heights above the floor (m) and foot speeds (m/s)."""
    strict = (heights < config.height_on) & (speeds < config.speed_on)
    loose = (heights < config.height_off) & (speeds < config.speed_off)
    held = hysteresis(strict, loose)
    cleaned = [
        clean_runs(held[:, f], config.min_contact_frames, config.min_flight_frames)
        for f in range(held.shape[1])
    ]
    return np.stack(cleaned, axis=1)


def _speeds(points: FloatArray, fps: float) -> FloatArray:
    """(T, ...) speeds in m/s of (T, ..., D) points (central differences)."""
    if points.shape[0] < 2:
        return np.zeros(points.shape[:-1])
    speed: FloatArray = np.linalg.norm(np.gradient(points, axis=0), axis=-1) * fps
    return speed


def rest_speeds(points: FloatArray, fps: float) -> FloatArray:
    """(T, ...) the smaller of the backward and forward speeds in m/s of (T, ..., 3) points.

    A point that stops at frame t (or starts moving after it) has rest speed 0 there, so
    contact edges are not blurred by a frame as with central differences.
    """
    if points.shape[0] < 2:
        return np.zeros(points.shape[:-1])
    step = np.linalg.norm(np.diff(points, axis=0), axis=-1) * fps
    backward = np.concatenate([step[:1], step])
    forward = np.concatenate([step, step[-1:]])
    result: FloatArray = np.minimum(backward, forward)
    return result


# --------------------------------------------------------------------------- phases


def raised_in_contact(
    z: FloatArray, contact: BoolArray, rise: float, min_frames: int = 2
) -> BoolArray:
    """(T, F) frames of contact where the point (``z`` (T, F), e.g. the ankle: the heel)
    is more than ``rise`` m above its flat-foot height, the 25th percentile of its height
    over the foot's contact frames: the heel-off phase of a rolling foot (heel up, toe
    down) for the ankle, heel strike (toe still up) for the toe. Runs shorter than
    ``min_frames`` are dropped; ``rise <= 0`` gives no such frames."""
    out = np.zeros(contact.shape, dtype=np.bool_)
    if rise <= 0:
        return out
    for f in range(contact.shape[1]):
        c = contact[:, f]
        if not c.any():
            continue
        level = float(np.percentile(z[c, f], 25.0))
        raised = c & (z[:, f] > level + rise)
        out[:, f] = clean_runs(raised, min_frames, 1)
    return out


def rolling_phases(
    positions: FloatArray, joints: tuple[str, ...], contact: BoolArray, rise: float
) -> tuple[BoolArray, BoolArray]:
    """(T, F) heel-up (heel-off) and toe-up (heel strike) frames of contact, from the
    ankle and toe joints of ``positions`` (T, S, 3); none if the skeleton lacks them."""
    ends = []
    for end in ("ankle", "toe"):
        names = [f"{side}_{end}" for side in ("left", "right")]
        if any(n not in joints for n in names):
            ends.append(np.zeros(contact.shape, dtype=np.bool_))
            continue
        z = positions[:, [joints.index(n) for n in names], 2]
        ends.append(raised_in_contact(z, contact, rise))
    return ends[0], ends[1]
