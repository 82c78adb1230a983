"""The gait figures of a motion artifact's clips against their human sources (issue 15's
retargeting targets): heel lift-off delay, toe swing height, pelvis path and smoothness.

Usage: ``python scripts/retarget_gait.py motion:REF [--store artifacts] [--exclude GLOB]``.
Reads the per-clip figures the retarget stage recorded (``gmpctl.retarget.gait_quality``)
and prints one JSON object: per clip, and the medians over the clips (and over the clips
with at least one heel lift-off pair for the delay).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
from pathlib import Path
from statistics import median

from gmpctl.core.store import ArtifactStore

KEYS = ("heel_lift_off_delay", "toe_swing_ratio", "base_path_ratio", "base_accel_ratio")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--exclude", action="append", default=[], help="clip name glob")
    args = parser.parse_args()
    art = ArtifactStore(args.store).resolve(args.ref, "motion")
    per_clip = art.manifest.metrics["per_clip"]
    rows = {
        name: {k: q.get(k) for k in (*KEYS, "heel_lift_offs")}
        for name, q in per_clip.items()
        if not any(fnmatch.fnmatch(name, g) for g in args.exclude)
    }
    if not rows or rows[next(iter(rows))]["heel_lift_off_delay"] is None:
        raise SystemExit(f"{art.ref}: no gait figures (retargeted before they were recorded)")
    summary = {}
    for key in KEYS:
        values = [r[key] for r in rows.values() if r[key] is not None and math.isfinite(r[key])]
        summary[key] = round(median(values), 3) if values else None
    summary["heel_lift_offs"] = sum(int(r["heel_lift_offs"] or 0) for r in rows.values())
    print(json.dumps({"motion": art.ref, "clips": len(rows), "median": summary, "per_clip": rows}))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
