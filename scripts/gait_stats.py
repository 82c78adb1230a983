"""Swing and stance durations, and sole heights, of a robot's retargeted motion.

Usage: ``python scripts/gait_stats.py --store artifacts [motion:REF]``. Prints one JSON
object: the number of swings and stances (between a lift-off and the next touchdown of
the same foot, from the clips' foot contacts), their 10th / 25th / 50th / 75th / 90th
percentiles in s, the share of contact frames, and the percentiles of the sole height
above the floor (m) and of the horizontal foot speed (m/s) in contact and in swing. The
G1 profile's feet-air-time target and cap and the gait module's reference-contact
thresholds come from these figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore

PERCENTILES = [10, 25, 50, 75, 90]


def _durations(contact: np.ndarray, fps: float) -> tuple[list[float], list[float]]:
    step = np.diff(contact.astype(int))
    lifts, downs = np.flatnonzero(step == -1), np.flatnonzero(step == 1)
    swings = [(downs[downs > u][0] - u) / fps for u in lifts if (downs > u).any()]
    stances = [(lifts[lifts > d][0] - d) / fps for d in downs if (lifts > d).any()]
    return swings, stances


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref", nargs="?", default=None, help="motion artifact (default: newest)")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    art = store.named_or_newest(args.ref, "motion", "run `gmpctl retarget` first")
    motions = load_motions(art, None)
    first = next(iter(motions.values()))
    profile = load_robot_profile(first.metadata.get("profile", "unitree_g1"))
    soles = {f.keypoint: f.sole_height for f in (profile.feet.left, profile.feet.right)}
    swings: list[float] = []
    stances: list[float] = []
    h = {"contact": [], "swing": []}  # type: dict[str, list[float]]
    v = {"contact": [], "swing": []}  # type: dict[str, list[float]]
    for m in motions.values():
        for f, name in enumerate(m.foot_names):
            c = np.asarray(m.foot_contact[:, f])
            sw, st = _durations(c, m.fps)
            swings += sw
            stances += st
            k = m.keypoint_names.index(name)
            height = m.keypoint_pos[:, k, 2] - soles[name]
            speed = np.linalg.norm(np.gradient(m.keypoint_pos[:, k, :2], axis=0) * m.fps, axis=1)
            h["contact"] += height[c].tolist()
            h["swing"] += height[~c].tolist()
            v["contact"] += speed[c].tolist()
            v["swing"] += speed[~c].tolist()

    def pct(values: list[float]) -> list[float]:
        return [round(float(x), 4) for x in np.percentile(values, PERCENTILES)] if values else []

    contact_share = float(np.mean([m.foot_contact.mean() for m in motions.values()]))
    print(
        json.dumps(
            {
                "motion": art.ref,
                "percentiles": PERCENTILES,
                "swings": len(swings),
                "swing_s": pct(swings),
                "stances": len(stances),
                "stance_s": pct(stances),
                "contact_share": round(contact_share, 3),
                "sole_height_m": {k: pct(x) for k, x in h.items()},
                "foot_speed_m_s": {k: pct(x) for k, x in v.items()},
            }
        )
    )


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
