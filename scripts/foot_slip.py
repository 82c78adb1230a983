"""Do a policy's feet slide while they bear load? Each foot's horizontal speed while on the
floor, and how much of its path it covers on the floor against in the air.

Usage: ``python scripts/foot_slip.py REF... [--store artifacts]`` (a policy, or a motion
to measure its clips: the retargeted data's contact flags and foot keypoints).

A policy is rolled out once, deterministically and without randomisation, under the
walking bar's schedule (``0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0``, as
``scripts/walk_check.py``); over the last 3 s of the 0.5 and 1.0 m/s segments, per foot:
the share of frames on the floor (raw contacts), the median and mean horizontal speed of
the foot keypoint over the frames it is on the floor at both ends of (m/s), and the path
it covers on the floor and off it (m). A walking foot's stance is nearly still (the
retargeted data: well under 0.05 m/s; its roll from heel to toe moves the keypoint a
little). Prints one JSON object per reference.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gmpctl.core.commands import parse_schedule, schedule_frames
from gmpctl.core.motion import Motion
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import roll_out
from gmpctl.retarget.quality import FEET, foot_skate

SCHEDULE = "0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0"
SEGMENTS = {"0.5": (4.0, 7.0), "1.0": (9.0, 12.0)}


def _feet(motion: Motion, lo: int, hi: int) -> dict[str, dict[str, float | None]]:
    """Per foot over frames ``lo:hi``: the share on the floor, the median horizontal speed
    between consecutive frames both on the floor (the retargeting gate's ``foot_skate``),
    the mean of those speeds, and the path covered on the floor and off it."""
    keys = [list(motion.keypoint_names).index(f) for f in motion.foot_names]
    points = motion.keypoint_pos[lo:hi][:, keys].astype(np.float64)
    contact = motion.foot_contact[lo:hi]
    median = foot_skate(points, contact, float(motion.fps))
    speed = np.linalg.norm(np.diff(points[..., :2], axis=0), axis=-1) * float(motion.fps)
    on = contact[1:] & contact[:-1]
    out: dict[str, dict[str, float | None]] = {}
    for f, (foot, side) in enumerate(zip(motion.foot_names, FEET, strict=True)):
        s, o = speed[:, f], on[:, f]
        out[foot] = {
            "contact_share": round(float(contact[:, f].mean()), 3),
            "speed_on_floor_median": round(median[side], 3) if o.any() else None,
            "speed_on_floor_mean": round(float(s[o].mean()), 3) if o.any() else None,
            "path_on_floor_m": round(float(s[o].sum() / motion.fps), 3),
            "path_off_floor_m": round(float(s[~o].sum() / motion.fps), 3),
        }
    return out


def policy_slip(store: ArtifactStore, ref: str) -> dict:
    art = store.resolve(ref, "policy")
    fps = 50.0
    commands = schedule_frames(parse_schedule(SCHEDULE), round(20.0 * fps), fps).numpy()
    rec = roll_out(store, art, commands[None].astype(np.float64), seed=0)
    out: dict = {"policy": art.ref, "segments": {}}
    if not rec:
        out["fell"] = True
        return out
    m = rec[0].motion
    for label, (t0, t1) in SEGMENTS.items():
        lo, hi = round(t0 * m.fps), min(round(t1 * m.fps), m.n_frames)
        if hi - lo > 2:
            out["segments"][label] = _feet(m, lo, hi)
    out["fell"] = bool(rec[0].fell)
    return out


def motion_slip(store: ArtifactStore, ref: str) -> dict:
    from gmpctl.core.motion_artifact import load_motions

    art = store.resolve(ref, "motion")
    speeds = []
    for m in load_motions(art).values():
        for foot in _feet(m, 0, m.n_frames).values():
            if foot["speed_on_floor_median"] is not None:
                speeds.append(foot["speed_on_floor_median"])
    return {
        "motion": art.ref,
        "feet": len(speeds),
        "speed_on_floor_median_of_clips": round(float(np.median(speeds)), 3),
        "speed_on_floor_max_of_clips": round(float(np.max(speeds)), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    for ref in args.refs:
        fn = motion_slip if ref.startswith("motion:") else policy_slip
        print(json.dumps(fn(store, ref)))


if __name__ == "__main__":
    main()
