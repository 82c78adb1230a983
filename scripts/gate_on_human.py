"""What the imitation gate pays the human data: how much of a walk's velocity is its
within-stride swing, and the gate a robot walking exactly like that would earn.

Usage: ``python scripts/gate_on_human.py motion:REF [--store artifacts] [--min-speed 0.3]``.

Per clip (mirrors left out) faster than ``--min-speed`` on average: the 1 s moving average
of the heading-frame velocity stands for the command; printed are the RMS of the
velocity about it (m/s), the mean instantaneous gate exp(-|v_xy - c_xy|^2 / sigma) at
sigma 0.1 and 0.05, the yaw factor exp(-(w_z - c_yaw)^2 / 0.5), and the gate at sigma 0.05
on a 0.4 s exponential moving average of the velocity (``task.imitation_gate_tau``), then
the medians over clips. One JSON object.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gmpctl.core.features import FeatureLayout, motion_to_features
from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.store import ArtifactStore

WINDOW_S, TAU_S = 1.0, 0.4


def _moving_average(x: np.ndarray, k: int) -> np.ndarray:
    return np.stack([np.convolve(x[:, i], np.ones(k) / k, "same") for i in range(x.shape[1])], 1)


def _ema(x: np.ndarray, rate: float) -> np.ndarray:
    out, e = np.empty_like(x), x[0].copy()
    for t in range(len(x)):
        e += rate * (x[t] - e)
        out[t] = e
    return out


def clip_figures(m, min_speed: float) -> dict[str, float] | None:  # type: ignore[no-untyped-def]
    feats, layout = motion_to_features(m), FeatureLayout.of(m)
    vel = feats[:, list(layout.command_index)].astype(np.float64)
    k = round(WINDOW_S * m.fps)
    if len(vel) < 3 * k:
        return None
    mean, v = _moving_average(vel, k)[k:-k], vel[k:-k]
    if mean[:, 0].mean() < min_speed:
        return None
    err = ((v[:, :2] - mean[:, :2]) ** 2).sum(axis=1)
    yaw_err = (v[:, 2] - mean[:, 2]) ** 2
    avg = _ema(v, 1.0 / (TAU_S * m.fps))
    avg_err = ((avg[:, :2] - mean[:, :2]) ** 2).sum(axis=1)[round(TAU_S * m.fps) :]
    return {
        "speed": float(mean[:, 0].mean()),
        "swing_rms": float(np.sqrt(err.mean())),
        "gate_0.1": float(np.exp(-err / 0.1).mean()),
        "gate_0.05": float(np.exp(-err / 0.05).mean()),
        "yaw_factor_0.5": float(np.exp(-yaw_err / 0.5).mean()),
        "gate_0.05_avg_0.4s": float(np.exp(-avg_err / 0.05).mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--min-speed", type=float, default=0.3, help="m/s")
    args = parser.parse_args()
    art = ArtifactStore(args.store).resolve(args.ref, "motion")
    clips = {}
    for name, m in load_motions(art).items():
        if not name.endswith("-mirror") and (fig := clip_figures(m, args.min_speed)):
            clips[name] = {k: round(v, 3) for k, v in fig.items()}
    keys = next(iter(clips.values())).keys() if clips else []
    median = {k: round(float(np.median([c[k] for c in clips.values()])), 3) for k in keys}
    print(json.dumps({"motion": art.ref, "clips": len(clips), "median": median, "per_clip": clips}))


if __name__ == "__main__":
    main()
