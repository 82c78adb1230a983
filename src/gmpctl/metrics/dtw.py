"""Dynamic time warping between feature sequences, and the reference-window protocol.

**Distance.** :func:`dtw_distance` is the classic DTW: the minimum, over monotone
warping paths from ``(0, 0)`` to ``(n-1, m-1)`` with steps ``(1,0)``, ``(0,1)``,
``(1,1)``, of the *sum of Euclidean distances* ``||a_i - b_j||`` between the aligned
frames (no square root of the total, no length normalisation).

dtaidistance's default (``inner_dist="squared euclidean"``) is a different quantity:
``sqrt`` of the minimal sum of *squared* frame distances. Its
``inner_dist="euclidean"`` option (dtaidistance >= 2.4; 2.5.1 here) sums plain
Euclidean frame distances and applies no final transform, which is exactly the
definition above; its C implementation (``use_c=True``) is used, ~3 ms (D=21) to
~6 ms (D=42) for 600 x 600 frames on this project's CPU. Without the compiled library
an anti-diagonal numpy wavefront (:func:`dtw_distance_numpy`) computes the same value.
The test suite checks both against a plain O(nm) Python reference.

**Reference windows** (:func:`best_window_dtw`). An evaluated sequence of ``n`` frames
is compared with reference windows of the same ``n`` frames (``window_frames``): in
every reference clip at least that long, windows start at ``0, stride, 2*stride, ...``
plus one ending at the clip's last frame; shorter clips are skipped, and the result
says how many clips and frames were used and which were skipped (an ``InputError``
naming ``--segment-seconds`` if no clip is long enough). Then

* with a ``target_velocity`` (the mean commanded heading-frame ``(vx, vy)``) and the
  clips' per-frame heading-frame base velocities: the single window whose mean
  ``(vx, vy)`` is closest (Euclidean) to the target is used (ties: first window);
* otherwise every window is compared and the minimum DTW is used, exactly: windows are
  tried in order of their lock-step (diagonal path) sum, an upper bound of their DTW,
  and every DTW after the first is abandoned early (dtaidistance's ``max_dist``) once it
  exceeds the best so far. On gait-like data whose windows all score alike this saves
  only ~15%, so this path costs about one full DTW per window.

The result names the clip and frames used, the DTW sum and the DTW per evaluated frame
(``distance / n``; raw sums grow with the length).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from dtaidistance import dtw as _dtw
from dtaidistance import dtw_ndim as _dtw_ndim
from scipy.spatial.distance import cdist

from gmpctl.core.errors import InputError

FloatArray = npt.NDArray[np.float64]
Selection = Literal["velocity", "minimum"]

#: Whether dtaidistance's compiled DTW is available (else the numpy wavefront is used).
HAVE_C_DTW = _dtw.dtw_cc is not None


def _check_sequence(x: npt.ArrayLike, label: str) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"{label}: shape {arr.shape}; expected (n, D) with n >= 1, D >= 1")
    if not np.isfinite(arr).all():
        raise InputError(f"{label}: non-finite values; expected finite features")
    return np.ascontiguousarray(arr)


def _check_pair(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    x, y = _check_sequence(a, "dtw a"), _check_sequence(b, "dtw b")
    if x.shape[1] != y.shape[1]:
        raise InputError(f"dtw: a has D={x.shape[1]}, b has D={y.shape[1]}; expected equal D")
    return x, y


def frame_distances(a: FloatArray, b: FloatArray) -> FloatArray:
    """Euclidean distances ``||a_i - b_j||`` of all frame pairs, ``(n, m)``.

    :func:`scipy.spatial.distance.cdist` sums squared differences directly, so equal
    frames give exactly 0 (the ``|a|^2 + |b|^2 - 2ab`` expansion would leave ~1e-8).
    """
    dist: FloatArray = cdist(a, b, "euclidean")
    return dist


def dtw_distance_numpy(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """:func:`dtw_distance` by an anti-diagonal wavefront in numpy (no compiled code)."""
    x, y = _check_pair(a, b)
    cost = frame_distances(x, y)
    n, m = cost.shape
    before = np.full(n + 1, np.inf)  # diagonal k-2; slot i+1 holds row i, slot 0 row -1
    last = np.full(n + 1, np.inf)  # diagonal k-1
    for k in range(n + m - 1):
        rows = np.arange(max(0, k - m + 1), min(n - 1, k) + 1)
        current = np.full(n + 1, np.inf)
        if k == 0:
            current[1] = cost[0, 0]
        else:
            best = np.minimum(np.minimum(last[rows], last[rows + 1]), before[rows])
            current[rows + 1] = cost[rows, k - rows] + best
        before, last = last, current
    return float(last[n])


def _dtw_c(a: FloatArray, b: FloatArray, max_dist: float | None) -> float:
    return float(_dtw_ndim.distance(a, b, use_c=True, inner_dist="euclidean", max_dist=max_dist))


def dtw_distance(a: npt.ArrayLike, b: npt.ArrayLike, max_dist: float | None = None) -> float:
    """DTW of ``a (n, D)`` and ``b (m, D)``: minimal path sum of Euclidean frame distances.

    1-D inputs are taken as ``D = 1``. With ``max_dist`` the computation may stop early
    and return ``inf`` once the result is known to exceed it (exact otherwise).
    """
    x, y = _check_pair(a, b)
    if HAVE_C_DTW:
        return _dtw_c(x, y, max_dist)
    value = dtw_distance_numpy(x, y)
    return value if max_dist is None or value <= max_dist else float("inf")


@dataclass(frozen=True)
class Window:
    """Frames ``[start, stop)`` of reference clip ``clip``."""

    clip: int
    start: int
    stop: int


@dataclass(frozen=True)
class WindowMatch:
    """The reference window an evaluated sequence was scored against, and its DTW."""

    window: Window
    distance: float
    per_frame: float
    selection: Selection
    candidates: int


def candidate_windows(clip_lengths: Sequence[int], window_frames: int, stride: int) -> list[Window]:
    """Windows of ``window_frames`` at ``stride`` (plus one flush with each clip's end)."""
    if window_frames < 1 or stride < 1:
        raise InputError(
            f"reference windows: window_frames={window_frames}, stride={stride}; expected >= 1"
        )
    windows: list[Window] = []
    for clip, length in enumerate(clip_lengths):
        if length < window_frames:
            continue
        starts = sorted({*range(0, length - window_frames + 1, stride), length - window_frames})
        windows.extend(Window(clip, s, s + window_frames) for s in starts)
    if not windows:
        raise InputError(
            f"reference clips: longest has {max(clip_lengths, default=0)} frames; expected at "
            f"least one clip of >= {window_frames} frames (the evaluated segment length: "
            "shorter segments with `gmpctl eval --segment-seconds S`, or longer reference clips)"
        )
    return windows


def window_mean_velocities(
    windows: Sequence[Window], ref_velocities: Sequence[npt.ArrayLike]
) -> FloatArray:
    """Mean per-frame ``(vx, vy)`` of each window, ``(len(windows), 2)``, via cumulative sums."""
    sums = []
    for vel in ref_velocities:
        arr = np.asarray(vel, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise InputError(f"reference velocities: shape {arr.shape}; expected (m, 2)")
        sums.append(np.vstack((np.zeros((1, 2)), np.cumsum(arr, axis=0))))
    means = [(sums[w.clip][w.stop] - sums[w.clip][w.start]) / (w.stop - w.start) for w in windows]
    return np.asarray(means, dtype=np.float64).reshape(-1, 2)


def _closest_window(
    windows: Sequence[Window], ref_velocities: Sequence[npt.ArrayLike], target: npt.ArrayLike
) -> Window:
    goal = np.asarray(target, dtype=np.float64)
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise InputError(f"target_velocity: {goal!r}; expected finite (vx, vy)")
    means = window_mean_velocities(windows, ref_velocities)
    return windows[int(np.argmin(np.linalg.norm(means - goal, axis=1)))]


def _ordering_key(a: FloatArray, b: FloatArray) -> float:
    """Lock-step sum (the diagonal path: an upper bound of DTW) for equal lengths, else the
    distance of the means (only an ordering heuristic)."""
    if a.shape == b.shape:
        return float(np.linalg.norm(a - b, axis=1).sum())
    return float(np.linalg.norm(a.mean(axis=0) - b.mean(axis=0)))


def _minimum_window(
    seq: FloatArray, clips: Sequence[FloatArray], windows: Sequence[Window]
) -> tuple[Window, float]:
    """The window of least DTW, exact, with upper-bound ordering and early abandoning."""
    refs = [clips[w.clip][w.start : w.stop] for w in windows]
    order = np.argsort([_ordering_key(seq, ref) for ref in refs], kind="stable")
    best_index = int(order[0])
    best = dtw_distance(seq, refs[best_index])
    for index in (int(i) for i in order[1:]):
        if best == 0.0:  # nothing beats an exact match (and max_dist=0 means "no limit")
            break
        value = dtw_distance(seq, refs[index], max_dist=best * (1.0 + 1e-12))
        if value < best:
            best_index, best = index, value
    return windows[best_index], best


def _check_clips(ref_seq: FloatArray | Sequence[npt.ArrayLike], dim: int) -> list[FloatArray]:
    raw: list[npt.ArrayLike] = [ref_seq] if isinstance(ref_seq, np.ndarray) else list(ref_seq)
    if not raw:
        raise InputError("reference clips: none given; expected at least one (m, D) sequence")
    clips = [_check_sequence(c, f"reference clip {i}") for i, c in enumerate(raw)]
    for i, clip in enumerate(clips):
        if clip.shape[1] != dim:
            raise InputError(f"reference clip {i}: D={clip.shape[1]}; expected D={dim}")
    return clips


def _check_velocities(
    ref_velocities: Sequence[npt.ArrayLike] | None, clips: Sequence[FloatArray]
) -> list[FloatArray]:
    if ref_velocities is None or len(ref_velocities) != len(clips):
        raise InputError(
            "best_window_dtw: target_velocity given; expected ref_velocities, one per clip"
        )
    arrays = [np.asarray(v, dtype=np.float64) for v in ref_velocities]
    for i, (vel, clip) in enumerate(zip(arrays, clips, strict=True)):
        if vel.shape != (clip.shape[0], 2) or not np.isfinite(vel).all():
            raise InputError(
                f"ref_velocities[{i}]: shape {vel.shape}; expected finite ({clip.shape[0]}, 2)"
            )
    return arrays


def best_window_dtw(
    eval_seq: npt.ArrayLike,
    ref_seq: FloatArray | Sequence[npt.ArrayLike],
    window_frames: int | None = None,
    stride: int = 50,
    *,
    target_velocity: npt.ArrayLike | None = None,
    ref_velocities: Sequence[npt.ArrayLike] | None = None,
) -> WindowMatch:
    """DTW of ``eval_seq (n, D)`` against its reference window (module docstring protocol).

    ``ref_seq``: one ``(m, D)`` clip or a list of clips; ``window_frames`` defaults to
    ``n``; ``target_velocity`` and ``ref_velocities`` (per clip ``(m_i, 2)``) select the
    window by velocity, else the minimum over all windows is taken.
    """
    seq = _check_sequence(eval_seq, "eval_seq")
    clips = _check_clips(ref_seq, seq.shape[1])
    frames = seq.shape[0] if window_frames is None else int(window_frames)
    windows = candidate_windows([c.shape[0] for c in clips], frames, int(stride))
    if target_velocity is None:
        window, distance = _minimum_window(seq, clips, windows)
        return WindowMatch(window, distance, distance / seq.shape[0], "minimum", len(windows))
    velocities = _check_velocities(ref_velocities, clips)
    window = _closest_window(windows, velocities, target_velocity)
    distance = dtw_distance(seq, clips[window.clip][window.start : window.stop])
    return WindowMatch(window, distance, distance / seq.shape[0], "velocity", len(windows))
