"""The paper's naturalness (JFID, KFID, JDTW, KDTW) and tracking (MELV) metrics.

:func:`evaluate_motion` compares evaluated motions (policy rollouts) with reference
motions (retargeted mocap clips) of the same robot; features are J and K of
:mod:`gmpctl.metrics.features`. The protocol, also returned as a dict for manifests:

* **FID** (:mod:`gmpctl.metrics.fid`): all frames of all evaluated motions against all
  frames of all reference clips, once for J (JFID) and once for K (KFID).
* **DTW** (:mod:`gmpctl.metrics.dtw`): each evaluated motion is cut into consecutive,
  non-overlapping segments of ``segment_seconds`` (default 12 s, 600 frames at 50 fps;
  a trailing remainder shorter than a segment is dropped and counted; a motion shorter
  than one segment is one segment of its own length). Each segment is compared with
  reference windows of its length taken every ``stride_seconds`` (default 1 s) from the
  reference clips: if the motion has a command, the single window whose mean
  heading-frame base ``(vx, vy)`` is closest to the segment's mean commanded
  ``(vx, vy)`` (shared by J and K); otherwise the minimum DTW over all windows (chosen
  separately for J and K). Per segment this costs one DTW with a command and one per
  window without. JDTW / KDTW are the mean over all segments of the DTW sums;
  ``*_per_frame`` the mean of those sums divided by the segment length. All motions
  must share one fps for DTW.
* **MELV** (:mod:`gmpctl.metrics.melv`): each evaluated motion is one episode; ``None``
  when the evaluated motions have no command.

:func:`evaluate_speed_protocol` runs the paper's protocol: forward commands of 0.5, 1.0
and 1.5 m/s for 12 s each, metrics per speed and their unweighted mean.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.heading import rotate_into_heading
from gmpctl.core.motion import Motion
from gmpctl.metrics.dtw import WindowMatch, best_window_dtw
from gmpctl.metrics.features import (
    check_comparable,
    check_same_profile,
    joint_features,
    keypoint_features,
    stacked_features,
)
from gmpctl.metrics.fid import MIN_FRAMES, frechet_distance
from gmpctl.metrics.melv import DEFAULT_LIN_VEL_WEIGHT, TRACKING_SHARPNESS, episode_melvs

FloatArray = npt.NDArray[np.float64]

METRIC_NAMES = frozenset({"fid", "dtw", "melv"})

#: The paper's evaluation: forward speeds (m/s), each commanded for this many seconds.
PAPER_SPEEDS = (0.5, 1.0, 1.5)
PAPER_EPISODE_SECONDS = 12.0

DEFAULT_SEGMENT_SECONDS = 12.0
DEFAULT_STRIDE_SECONDS = 1.0

FEATURE_TEXT = {
    "J": "joint angles (T, J), rad, Motion.joint_names order",
    "K": "keypoints minus base position, heading frame, flattened (T, 3K), m",
}


def _check_metrics(metrics: Collection[str] | str) -> frozenset[str]:
    chosen = frozenset([metrics] if isinstance(metrics, str) else metrics)
    unknown = sorted(chosen - METRIC_NAMES)
    if unknown or not chosen:
        raise InputError(
            f"metrics: {sorted(chosen)}; expected a non-empty subset of {sorted(METRIC_NAMES)}"
        )
    return chosen


def _check_inputs(evaluated: Sequence[Motion], reference: Sequence[Motion]) -> None:
    for label, motions in (("evaluated", evaluated), ("reference", reference)):
        if isinstance(motions, Motion) or not all(isinstance(m, Motion) for m in motions):
            raise InputError(f"{label}: expected a list of Motion")
        check_same_profile(motions, label)
    check_comparable(evaluated[0], reference[0], "evaluated vs reference")


def _fid(evaluated: Sequence[Motion], reference: Sequence[Motion]) -> dict[str, Any]:
    for label, motions in (("evaluated", evaluated), ("reference", reference)):
        frames = sum(m.n_frames for m in motions)
        if frames < MIN_FRAMES:
            raise InputError(
                f"FID: {label} motions have {frames} frame(s) in all; expected at least "
                f"{MIN_FRAMES} to estimate a covariance"
            )
    ev_j, ev_k = stacked_features(evaluated)
    ref_j, ref_k = stacked_features(reference)
    protocol = {
        "compared": "all frames of all evaluated motions vs all frames of all reference clips",
        "statistics": "sample mean, unbiased sample covariance (ddof=1)",
        "matrix_sqrt": "eigh of S1^(1/2) S2 S1^(1/2)",
    }
    return {
        "JFID": frechet_distance(ev_j, ref_j),
        "KFID": frechet_distance(ev_k, ref_k),
        "protocol": protocol,
    }


def segment_bounds(n_frames: int, segment_frames: int) -> list[tuple[int, int]]:
    """Consecutive ``[start, stop)`` segments of ``segment_frames``; one if shorter than that."""
    if n_frames < segment_frames:
        return [(0, n_frames)]
    return [
        (s, s + segment_frames) for s in range(0, n_frames - segment_frames + 1, segment_frames)
    ]


def _common_fps(motions: Sequence[Motion]) -> float:
    rates = sorted({m.fps for m in motions})
    if len(rates) != 1:
        raise InputError(f"DTW: motions at fps {rates}; expected one common fps")
    return rates[0]


def _frames(seconds: float, fps: float, label: str) -> int:
    if not math.isfinite(seconds) or seconds <= 0:
        raise InputError(f"{label}: {seconds!r}; expected a positive number of seconds")
    return max(1, round(seconds * fps))


def _heading_velocity(motion: Motion) -> FloatArray:
    return rotate_into_heading(motion.base_lin_vel, motion.base_quat)[:, :2]


def _match_record(match: WindowMatch) -> dict[str, Any]:
    w = match.window
    return {
        "clip": w.clip,
        "start": w.start,
        "stop": w.stop,
        "distance": match.distance,
        "per_frame": match.per_frame,
    }


def _features(motion: Motion) -> dict[str, FloatArray]:
    return {"J": joint_features(motion), "K": keypoint_features(motion)}


def _segment_dtw(
    segment: Motion, refs: dict[str, list[FloatArray]], ref_vel: list[FloatArray], stride: int
) -> dict[str, Any]:
    """DTW records of one evaluated segment for J and K."""
    target = None if segment.command is None else segment.command[:, :2].mean(axis=0)
    record: dict[str, Any] = {"selection": "minimum" if target is None else "velocity"}
    for name, seq in _features(segment).items():
        match = best_window_dtw(
            seq, refs[name], stride=stride, target_velocity=target, ref_velocities=ref_vel
        )
        record[name] = _match_record(match)
    return record


def _dtw(
    evaluated: Sequence[Motion],
    reference: Sequence[Motion],
    segment_seconds: float,
    stride_seconds: float,
) -> dict[str, Any]:
    fps = _common_fps([*evaluated, *reference])
    seg = _frames(segment_seconds, fps, "segment_seconds")
    stride = _frames(stride_seconds, fps, "stride_seconds")
    ref_feats = [_features(m) for m in reference]
    refs = {name: [f[name] for f in ref_feats] for name in ("J", "K")}
    ref_vel = [_heading_velocity(m) for m in reference]
    records: list[dict[str, Any]] = []
    dropped = 0
    for index, motion in enumerate(evaluated):
        bounds = segment_bounds(motion.n_frames, seg)
        dropped += motion.n_frames - bounds[-1][1]
        records.extend(
            {
                "motion": index,
                "start": lo,
                "stop": hi,
                **_segment_dtw(motion.slice(lo, hi), refs, ref_vel, stride),
            }
            for lo, hi in bounds
        )
    result = {f"{n}DTW": float(np.mean([r[n]["distance"] for r in records])) for n in "JK"}
    result |= {
        f"{n}DTW_per_frame": float(np.mean([r[n]["per_frame"] for r in records])) for n in "JK"
    }
    window = max(hi - lo for r in records for lo, hi in [(r["start"], r["stop"])])
    used = [m.n_frames >= window for m in reference]
    protocol = {
        "distance": "DTW, steps (1,0),(0,1),(1,1), sum of Euclidean frame distances",
        "reference_clips": len(reference),
        "reference_clips_used": int(sum(used)),
        "reference_frames_used": int(
            sum(m.n_frames for m, u in zip(reference, used, strict=True) if u)
        ),
        "reference_frames_skipped": int(
            sum(m.n_frames for m, u in zip(reference, used, strict=True) if not u)
        ),
        "segment_frames": seg,
        "segment_seconds": seg / fps,
        "stride_frames": stride,
        "fps": fps,
        "segments": len(records),
        "dropped_frames": dropped,
        "window": "reference windows of the segment's length, every stride frames plus one "
        "flush with each clip's end; clips shorter than a segment are skipped (counted in "
        "reference_clips_used / reference_frames_skipped)",
        "selection": "commanded: window with mean heading-frame (vx, vy) closest to the mean "
        "command (shared by J and K); uncommanded: minimum DTW over all windows",
        "aggregation": "mean over segments of the selected DTW; per_frame: divided by the "
        "segment length",
        "matches": records,
    }
    return {**result, "protocol": protocol}


def _melv(evaluated: Sequence[Motion], lin_vel_weight: float) -> dict[str, Any]:
    values = episode_melvs(list(evaluated), lin_vel_weight)
    protocol = {
        "episodes": len(evaluated),
        "lin_vel_weight": float(lin_vel_weight),
        "applicable": values is not None,
        "definition": f"mean over episodes of mean_t w*exp(-{TRACKING_SHARPNESS:g}*"
        "||v_xy - c_xy||^2), v_xy heading-frame base velocity",
    }
    return {"MELV": None if values is None else float(values.mean()), "protocol": protocol}


def evaluate_motion(
    evaluated: Sequence[Motion],
    reference: Sequence[Motion],
    metrics: Collection[str] | str = METRIC_NAMES,
    lin_vel_weight: float = DEFAULT_LIN_VEL_WEIGHT,
    *,
    segment_seconds: float = DEFAULT_SEGMENT_SECONDS,
    stride_seconds: float = DEFAULT_STRIDE_SECONDS,
) -> dict[str, Any]:
    """Metrics of ``evaluated`` against ``reference`` (see the module docstring).

    Returns the requested entries of ``JFID``, ``KFID`` (``"fid"``); ``JDTW``, ``KDTW``,
    ``JDTW_per_frame``, ``KDTW_per_frame`` (``"dtw"``); ``MELV`` (``"melv"``, ``None`` if
    not applicable); and ``protocol``, a JSON-ready description of what was compared.
    """
    chosen = _check_metrics(metrics)
    _check_inputs(evaluated, reference)
    protocol: dict[str, Any] = {
        "features": FEATURE_TEXT,
        "evaluated": {"motions": len(evaluated), "frames": sum(m.n_frames for m in evaluated)},
        "reference": {"clips": len(reference), "frames": sum(m.n_frames for m in reference)},
    }
    result: dict[str, Any] = {}
    parts = {
        "fid": lambda: _fid(evaluated, reference),
        "dtw": lambda: _dtw(evaluated, reference, segment_seconds, stride_seconds),
        "melv": lambda: _melv(evaluated, lin_vel_weight),
    }
    for name in sorted(chosen):
        part = parts[name]()
        protocol[name] = part.pop("protocol")
        result.update(part)
    return {**result, "protocol": protocol}


def paper_commands(
    fps: float = 50.0,
    speeds: Sequence[float] = PAPER_SPEEDS,
    seconds: float = PAPER_EPISODE_SECONDS,
) -> dict[float, FloatArray]:
    """Per speed, the ``(T, 3)`` command ``(v, 0, 0)`` held for ``seconds`` at ``fps``."""
    frames = _frames(seconds, fps, "seconds")
    return {float(v): np.tile([float(v), 0.0, 0.0], (frames, 1)) for v in speeds}


def _check_speed_keys(
    evaluated_by_speed: Mapping[float, Sequence[Motion]], speeds: Sequence[float]
) -> list[float]:
    given = sorted(float(k) for k in evaluated_by_speed)
    expected = sorted(float(v) for v in speeds)
    if given != expected:
        raise InputError(f"evaluated_by_speed: speeds {given}; expected exactly {expected} m/s")
    return expected


def _mean_over_speeds(per_speed: Mapping[str, Mapping[str, Any]]) -> dict[str, float | None]:
    names = [k for k in next(iter(per_speed.values())) if k != "protocol"]
    means: dict[str, float | None] = {}
    for name in names:
        values = [r[name] for r in per_speed.values()]
        means[name] = None if any(v is None for v in values) else float(np.mean(values))
    return means


def evaluate_speed_protocol(
    evaluated_by_speed: Mapping[float, Sequence[Motion]],
    reference: Sequence[Motion],
    metrics: Collection[str] | str = METRIC_NAMES,
    lin_vel_weight: float = DEFAULT_LIN_VEL_WEIGHT,
    *,
    speeds: Sequence[float] = PAPER_SPEEDS,
    segment_seconds: float = PAPER_EPISODE_SECONDS,
    stride_seconds: float = DEFAULT_STRIDE_SECONDS,
) -> dict[str, Any]:
    """The paper's protocol: :func:`evaluate_motion` per commanded speed, and the mean.

    ``evaluated_by_speed`` maps each of ``speeds`` (m/s) to the episodes rolled out under
    that forward command (12 s each in the paper). Returns ``per_speed`` (keyed
    ``f"{speed:g}"``, each without its protocol), ``mean`` (unweighted over speeds;
    ``None`` where any speed's value is ``None``) and ``protocol``.
    """
    ordered = _check_speed_keys(evaluated_by_speed, speeds)
    lookup = {float(k): v for k, v in evaluated_by_speed.items()}
    per_speed: dict[str, dict[str, Any]] = {}
    protocols: dict[str, Any] = {}
    for speed in ordered:
        result = evaluate_motion(
            lookup[speed],
            reference,
            metrics,
            lin_vel_weight,
            segment_seconds=segment_seconds,
            stride_seconds=stride_seconds,
        )
        protocols[f"{speed:g}"] = result.pop("protocol")
        per_speed[f"{speed:g}"] = result
    protocol = {
        "speeds_m_per_s": ordered,
        "segment_seconds": segment_seconds,
        "mean": "unweighted mean over speeds",
        "per_speed": protocols,
    }
    return {"per_speed": per_speed, "mean": _mean_over_speeds(per_speed), "protocol": protocol}
