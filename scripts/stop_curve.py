"""How a policy stops: its forward speed (and its reference's) in 0.5 s bins around the
stop of the walking bar's schedule (`0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0`).

Usage: ``python scripts/stop_curve.py policy:REF [policy:REF ...] [--store S]``. One
deterministic rollout per policy (no randomisation); prints one JSON line per policy with
the mean forward speed (heading frame, m/s) of the robot's base and of the GMP reference
in each 0.5 s from 16.5 s to 20 s, and the means over 17-20 s and 18-20 s.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gmpctl.core.features import FeatureLayout
from gmpctl.core.heading import yaw_from_quat
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import roll_out

FPS = 50


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    c = np.zeros((1, 20 * FPS, 3))
    c[0, 2 * FPS : 7 * FPS, 0] = 0.5
    c[0, 7 * FPS : 17 * FPS, 0] = 1.0
    c[0, 12 * FPS : 17 * FPS, 2] = 0.3
    edges = np.arange(16.5, 20.0, 0.5)
    for ref in args.refs:
        (rec,) = roll_out(store, store.resolve(ref), c)
        m = rec.motion
        yaw = np.array([float(yaw_from_quat(q)) for q in m.base_quat])
        v = np.diff(m.base_pos[:, :2], axis=0) * FPS
        vx = v[:, 0] * np.cos(yaw[:-1]) + v[:, 1] * np.sin(yaw[:-1])

        def bins(x: np.ndarray) -> list[float]:
            return [round(float(x[int(t * FPS) : int((t + 0.5) * FPS)].mean()), 3) for t in edges]

        out = {
            "policy": ref,
            "fell": rec.fell,
            "bins_from_s": float(edges[0]),
            "vx": bins(vx),
            "vx_mean_17_20": round(float(vx[17 * FPS :].mean()), 3),
            "vx_mean_18_20": round(float(vx[18 * FPS :].mean()), 3),
        }
        if rec.reference is not None:  # raw features in the rollout's feature layout
            vx_i = FeatureLayout.of(m).command_index[0]
            out["reference_vx"] = bins(rec.reference[:, vx_i])
        print(json.dumps(out))


if __name__ == "__main__":
    main()
