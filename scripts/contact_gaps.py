"""What are a policy's "taps"? Its feet's breaks in floor contact, by length, and how hard
the feet land.

Usage: ``python scripts/contact_gaps.py policy:REF [--store artifacts]``.

One deterministic rollout without randomisation under the walking bar's schedule
(``0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0``, as ``scripts/walk_check.py``). Over the 0.5
and 1.0 m/s segments (2-7 s and 7-12 s), per foot: each break in contact (a lift-off to
the next touch-down) by its length in 20 ms frames, how many of those breaks had the other
foot off the floor the whole time too (both feet off: a hop or a bounce), and the foot's
net contact force while in contact (median and 99th percentile, and the largest, in body
weights of the robot's model). A one-frame break is invisible to the task's
contact-filtered gait and air-time terms (a contact now or at the last step counts).
Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np

from gmpctl.core.commands import parse_schedule, schedule_frames
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import roll_out

SCHEDULE = "0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0"
SEGMENTS = {"0.5": (2.0, 7.0), "1.0": (7.0, 12.0)}
FPS = 50.0


def gaps(contact: np.ndarray, other: np.ndarray) -> tuple[list[int], int]:
    """Lengths (frames) of the completed breaks in ``contact`` and how many of them had
    ``other`` off the floor throughout."""
    lifts = np.flatnonzero(contact[:-1] & ~contact[1:]) + 1
    downs = np.flatnonzero(~contact[:-1] & contact[1:]) + 1
    lengths, both_off = [], 0
    for u in lifts:
        later = downs[downs > u]
        if later.size:
            lengths.append(int(later[0] - u))
            both_off += int(not other[u : later[0]].any())
    return lengths, both_off


def contact_gaps(store: ArtifactStore, ref: str) -> dict:
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.scene import build_scene

    art = store.resolve(ref, "policy")
    frames = round(20.0 * FPS)
    commands = schedule_frames(parse_schedule(SCHEDULE), frames, FPS).numpy()
    rec = roll_out(store, art, commands[None].astype(np.float64), seed=0)
    if not rec:
        return {"policy": art.ref, "fell_at_once": True}
    r = rec[0]
    m = r.motion
    weight = build_scene(load_robot_profile(m.metadata.get("profile", "unitree_g1"))).body_weight
    force = np.asarray(r.foot_force) / weight
    out: dict = {"policy": art.ref, "body_weight_N": round(weight, 1), "segments": {}}
    for label, (t0, t1) in SEGMENTS.items():
        lo, hi = round(t0 * FPS), min(round(t1 * FPS), m.n_frames)
        feet = {}
        for f, name in enumerate(m.foot_names):
            c, other = m.foot_contact[lo:hi, f], m.foot_contact[lo:hi, 1 - f]
            lengths, both = gaps(c, other)
            on = force[lo:hi, f][c]
            feet[name] = {
                "breaks_by_frames": {str(k): v for k, v in sorted(Counter(lengths).items())},
                "breaks": len(lengths),
                "one_frame": sum(1 for n in lengths if n == 1),
                "both_feet_off": both,
                "force_median_bw": round(float(np.median(on)), 2) if on.size else None,
                "force_p99_bw": round(float(np.percentile(on, 99)), 2) if on.size else None,
                "force_max_bw": round(float(on.max()), 2) if on.size else None,
            }
        out["segments"][label] = feet
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    args = parser.parse_args()
    print(json.dumps(contact_gaps(ArtifactStore(args.store), args.ref)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
