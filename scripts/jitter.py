"""How much do a policy's joints and base chatter? The share of their motion's power above
4 Hz (``gmpctl.metrics.jitter``), against the same of the retargeted human data.

Usage: ``python scripts/jitter.py REF [REF ...] [--store artifacts] [--cutoff 4.0]``.

A ``policy:`` ref is rolled out once, deterministically and without randomisation, under
the walking bar's schedule (``0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0``, as
``scripts/walk_check.py``), and measured over 3-7 s (0.5 m/s) and 8-12 s (1.0 m/s); a
``motion:`` ref is measured on each of its clips (median over clips). Per window: each
leg joint's high-frequency share (left and right averaged), the mean over the leg
joints, the base yaw rate's share, its RMS and the RMS of its part below the cutoff.
Prints one JSON line per ref.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gmpctl.core.commands import parse_schedule, schedule_frames
from gmpctl.core.motion import Motion
from gmpctl.core.store import ArtifactStore
from gmpctl.metrics.jitter import DEFAULT_CUTOFF_HZ, high_frequency_share

SCHEDULE = "0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0"
WINDOWS = {"0.5": (3.0, 7.0), "1.0": (8.0, 12.0)}
LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")


def figures(m: Motion, lo: int, hi: int, cutoff: float) -> dict[str, float]:
    """The module docstring's figures over frames ``lo:hi`` of ``m``."""
    names = list(m.joint_names)
    q = m.joint_pos[lo:hi]
    out: dict[str, float] = {}
    for joint in LEG:
        cols = [names.index(f"{s}_{joint}_joint") for s in ("left", "right")]
        out[joint] = float(np.nanmean(high_frequency_share(q[:, cols], m.fps, cutoff)))
    out["legs"] = float(np.mean([out[j] for j in LEG]))
    wz = m.base_ang_vel[lo:hi, 2]
    out["yaw_rate"] = float(high_frequency_share(wz, m.fps, cutoff)[0])
    out["yaw_rate_rms"] = float(np.sqrt(np.mean((wz - wz.mean()) ** 2)))
    out["yaw_rate_rms_below_cutoff"] = out["yaw_rate_rms"] * float(np.sqrt(1 - out["yaw_rate"]))
    return {k: round(v, 3) for k, v in out.items()}


def of_policy(store: ArtifactStore, ref: str, cutoff: float) -> dict:
    from gmpctl.locomotion.rollout import roll_out

    art = store.resolve(ref, "policy")
    fps = 50.0
    commands = schedule_frames(parse_schedule(SCHEDULE), round(20.0 * fps), fps).numpy()
    rec = roll_out(store, art, commands[None].astype(np.float64), seed=0)
    result: dict = {"ref": art.ref, "fell": bool(rec[0].fell) if rec else True}
    if rec:
        m = rec[0].motion
        for name, (t0, t1) in WINDOWS.items():
            lo, hi = round(t0 * m.fps), min(round(t1 * m.fps), m.n_frames)
            if hi - lo >= round(2 * m.fps):
                result[name] = figures(m, lo, hi, cutoff)
    return result


def of_motion(store: ArtifactStore, ref: str, cutoff: float) -> dict:
    from gmpctl.core.motion_artifact import load_motions

    art = store.resolve(ref, "motion")
    per = [figures(m, 0, m.n_frames, cutoff) for m in load_motions(art).values()]
    keys = per[0].keys() if per else []
    return {
        "ref": art.ref,
        "clips": len(per),
        "all": {k: round(float(np.median([p[k] for p in per])), 3) for k in keys},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--cutoff", type=float, default=DEFAULT_CUTOFF_HZ, help="Hz")
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    for ref in args.refs:
        kind = ref.split(":", 1)[0]
        fn = of_policy if kind == "policy" else of_motion
        print(json.dumps(fn(store, ref, args.cutoff)), flush=True)


if __name__ == "__main__":
    main()
