"""Time JFID + KFID + JDTW + KDTW on synthetic walking; prints one line of JSON.

Usage: ``python benchmarks/eval_metrics.py [--minutes 10] [--clips 10] [--clip-seconds 24]
[--repeats 3] [--no-command]``.

Builds an evaluated motion of ``--minutes`` at 50 fps (30000 frames by default; J=21
joints, K=14 keypoints) whose forward command cycles through the paper's speeds
(0.5, 1.0, 1.5 m/s) every 12 s, and ``--clips`` reference clips of ``--clip-seconds``
at speeds spread over 0.3-1.7 m/s. The signals are smooth gait-like sinusoids (stride
frequency rising with speed) plus slow noise, with the base walking forward along a
slowly turning heading. Measures only (no assertions): the median seconds over
``--repeats`` runs of :func:`gmpctl.metrics.suite.evaluate_motion` with
``metrics={"fid", "dtw"}`` and the default protocol (12 s segments, 1 s stride).
``--no-command`` drops the command, so every segment takes the minimum over all
reference windows instead of the velocity-matched one (far more DTWs).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import numpy.typing as npt

from gmpctl.core.heading import quat_rotate, yaw_quat
from gmpctl.core.motion import Motion
from gmpctl.metrics.suite import PAPER_SPEEDS, evaluate_motion

FPS = 50.0
JOINTS = 21
KEYPOINTS = 14
FloatArray = npt.NDArray[np.float64]


def _gait(speed: FloatArray, rng: np.random.Generator, width: int, scale: float) -> FloatArray:
    """Smooth per-frame signals ``(T, width)``: stride-frequency sinusoids plus slow noise."""
    phase = 2.0 * np.pi * np.cumsum(1.2 + 0.6 * speed) / FPS
    offset = rng.uniform(-0.3, 0.3, width)
    amp = rng.uniform(0.1, 0.5, width) * scale
    shift = rng.uniform(0.0, 2.0 * np.pi, width)
    drift = np.cumsum(rng.standard_normal((speed.size, width)), axis=0) * 1e-3
    wave = np.sin(phase[:, None] + shift) * (0.5 + speed[:, None] / 2)
    return offset + amp * wave + drift


def synthetic_walk(speed: FloatArray, seed: int, command: bool) -> Motion:
    """A walking motion whose heading-frame forward speed follows ``speed (T,)``."""
    rng = np.random.default_rng(seed)
    frames = speed.size
    yaw = np.cumsum(rng.standard_normal(frames)) * 2e-3
    quat = yaw_quat(yaw)
    forward = np.stack((np.cos(yaw), np.sin(yaw), np.zeros(frames)), axis=1)
    vel = forward * (speed + 0.05 * np.sin(np.arange(frames) / 7.0))[:, None]
    pos = np.cumsum(vel, axis=0) / FPS + np.array([0.0, 0.0, 0.75])
    local = _gait(speed, rng, 3 * KEYPOINTS, 0.3).reshape(frames, KEYPOINTS, 3)
    keypoints = pos[:, None, :] + quat_rotate(quat[:, None, :], local)
    cmd = np.stack((speed, np.zeros(frames), np.zeros(frames)), axis=1) if command else None
    return Motion(
        fps=FPS,
        joint_names=tuple(f"joint_{i}" for i in range(JOINTS)),
        keypoint_names=tuple(f"keypoint_{i}" for i in range(KEYPOINTS)),
        foot_names=("left_foot", "right_foot"),
        base_pos=pos,
        base_quat=quat,
        joint_pos=_gait(speed, rng, JOINTS, 1.0),
        base_lin_vel=vel,
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=keypoints,
        foot_contact=np.zeros((frames, 2), dtype=bool),
        command=cmd,
        metadata={"profile": "benchmark"},
    )


def build(
    minutes: float, clips: int, clip_seconds: float, command: bool
) -> tuple[Motion, list[Motion]]:
    frames = round(minutes * 60 * FPS)
    episode = round(12 * FPS)
    cycle = np.repeat(np.array(PAPER_SPEEDS), episode)
    evaluated = synthetic_walk(np.resize(cycle, frames), seed=0, command=command)
    clip_frames = round(clip_seconds * FPS)
    reference = [
        synthetic_walk(np.full(clip_frames, v), seed=1 + i, command=False)
        for i, v in enumerate(np.linspace(0.3, 1.7, clips))
    ]
    return evaluated, reference


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--clips", type=int, default=10)
    parser.add_argument("--clip-seconds", type=float, default=24.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-command", action="store_true")
    args = parser.parse_args()
    evaluated, reference = build(args.minutes, args.clips, args.clip_seconds, not args.no_command)
    seconds, result = [], {}
    for _ in range(args.repeats):
        start = time.perf_counter()
        result = evaluate_motion([evaluated], reference, metrics={"fid", "dtw"})
        seconds.append(time.perf_counter() - start)
    dtw_protocol = result["protocol"]["dtw"]
    print(
        json.dumps(
            {
                "benchmark": "eval_metrics",
                "evaluated_frames": evaluated.n_frames,
                "reference_frames": sum(m.n_frames for m in reference),
                "command": not args.no_command,
                "segments": dtw_protocol["segments"],
                "windows_per_segment": _windows(reference, dtw_protocol),
                "median_s": statistics.median(seconds),
                "runs_s": seconds,
                **{k: result[k] for k in ("JFID", "KFID", "JDTW", "KDTW")},
            }
        )
    )


def _windows(reference: list[Motion], protocol: dict[str, int]) -> int:
    seg, stride = protocol["segment_frames"], protocol["stride_frames"]
    return sum(len({*range(0, m.n_frames - seg + 1, stride), m.n_frames - seg}) for m in reference)


if __name__ == "__main__":
    main()
