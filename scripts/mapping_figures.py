"""The skeleton-mapping checks of the retarget quality gates, on BVH files, without
retargeting: per file, the side shares (legs, arms), the limb proportions and the
shoulder width against standard human proportions (:mod:`gmpctl.retarget.gates`), and
the gates it misses.

Usage: ``python scripts/mapping_figures.py FILES... [--skeleton NAME_OR_FILE]
[--profile unitree_g1]``. Prints one JSON object per file, then a summary line with the
range of each figure over the files.
"""

from __future__ import annotations

import argparse
import json

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.retarget.gates import flags, mapping_figures
from gmpctl.retarget.preprocess import preprocess_clip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+")
    parser.add_argument("--skeleton", default=None)
    parser.add_argument("--profile", default="unitree_g1")
    args = parser.parse_args()
    robot = load_robot_profile(args.profile)
    ranges: dict[str, list[float]] = {}
    for path in args.files:
        human = preprocess_clip(path, robot, args.skeleton).human
        fig = mapping_figures(human.positions, human.joints)
        flat = {k: v for k, v in fig.items() if not isinstance(v, dict)}
        flat.update({f"proportion_{k}": v for k, v in fig["proportions"].items()})
        for k, v in flat.items():
            lo, hi = ranges.get(k, [v, v])
            ranges[k] = [min(lo, v), max(hi, v)]
        print(json.dumps({"file": path, **fig, "flags": flags(fig)}))
    print(json.dumps({"files": len(args.files), "ranges": ranges}))


if __name__ == "__main__":
    main()
