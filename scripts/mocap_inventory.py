"""Seconds of motion capture per motion type in ``data/mocap`` and ``data/mocap/more``.

Usage: ``python scripts/mocap_inventory.py [--json]``. Types are the sources' own
descriptions (``SOURCE.txt`` of each folder: 100STYLE's take codes FW forwards walking,
FR forwards running, ID idling, TR transitions; CMU's clip descriptions); seconds are
``Frames`` x ``Frame Time`` of each file's header.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data" / "mocap"

#: Motion type of each clip, from the SOURCE.txt descriptions.
TYPES: dict[str, str] = {
    "100style_Neutral_FW_first1200": "walk",
    "100style_Neutral_FR_first1200": "run (forward)",
    "100style_Neutral_ID_first1200": "idle",
    "100style_Neutral_TR1_first1200": "transitions",
    **{
        f"cmu_daz_{c}": "walk"
        for c in [
            "07_03",
            "07_06",
            "08_08",
            "16_15",
            "16_31",
            "02_01",
            "02_02",
            "06_01",
            "07_01",
            "07_02",
            "07_07",
            "07_08",
            "07_09",
            "07_10",
            "07_11",
            "08_01",
            "08_02",
            "08_03",
            "08_06",
            "08_09",
            "08_10",
            "10_04",
            "12_01",
            "12_02",
            "12_03",
        ]
    },
    **{f"cmu_daz_{c}": "slow walk" for c in ["07_04", "07_05", "08_04", "08_05", "08_07", "08_11"]},
    **{f"cmu_daz_{c}": "jog" for c in ("16_36", "02_03")},
    **{
        f"cmu_daz_{c}": "run"
        for c in [
            "09_01",
            "09_02",
            "09_03",
            "09_04",
            "09_05",
            "09_06",
            "09_07",
            "09_08",
            "09_09",
            "09_11",
        ]
    },
}


def seconds(path: Path) -> float:
    """Frames x Frame Time from a BVH header."""
    text = path.read_text(errors="replace")
    frames = re.search(r"Frames:\s*(\d+)", text)
    step = re.search(r"Frame Time:\s*([0-9.eE+-]+)", text)
    if frames is None or step is None:
        raise SystemExit(f"{path}: no 'Frames:' / 'Frame Time:' header")
    return int(frames.group(1)) * float(step.group(1))


def inventory() -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for folder in (DATA, DATA / "more"):
        per: dict[str, float] = {}
        for path in sorted(folder.glob("*.bvh")):
            kind = TYPES.get(path.stem, "unknown")
            per[kind] = round(per.get(kind, 0.0) + seconds(path), 1)
        per["total"] = round(sum(per.values()), 1)
        out[str(folder.relative_to(DATA.parents[1]))] = per
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    inv = inventory()
    if args.json:
        print(json.dumps(inv))
        return
    for folder, per in inv.items():
        print(folder + ": " + ", ".join(f"{k} {v} s" for k, v in per.items()))


if __name__ == "__main__":
    main()
