"""Which joints make a JFID: the Frechet distance on joint angles, taken apart.

Usage: ``python scripts/fid_breakdown.py REF [--reference motion:unitree_g1]
[--exclude-reference-clip '*FW*'] [--store artifacts] [--top 10]``. REF is anything
``gmpctl eval`` takes (a policy is rolled out as eval rolls it out: the paper's protocol).

Prints one JSON object: the JFID (``distance``), its mean term ``|mu_e - mu_r|^2`` and
covariance term (the rest), and per joint, sorted by what leaving that joint out of both
sides takes off the JFID (``drop``): the mean angles (rad), the standard deviations and
the joint's own mean term (``gmpctl.metrics.fid.frechet_breakdown``). The joints at the
top are where the evaluated motion is least like the reference's.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from gmpctl.core.evaluable import EvalOptions
from gmpctl.core.store import ArtifactStore
from gmpctl.evaluate.stage import ClipSelection, _resolve
from gmpctl.metrics.features import joint_features
from gmpctl.metrics.fid import frechet_breakdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--reference", default=None)
    parser.add_argument("--exclude-reference-clip", action="append", default=None)
    parser.add_argument("--store", default="artifacts")
    parser.add_argument("--top", type=int, default=10)
    args = parser.parse_args()
    excluded = tuple(args.exclude_reference_clip or ["*FW*"])
    selection = ClipSelection(exclude_reference_clips=excluded)
    inputs = _resolve(ArtifactStore(args.store), args.ref, args.reference, selection, EvalOptions())
    evaluated = list(inputs.evaluated.values())
    reference = list(inputs.reference.values())
    ev = np.concatenate([joint_features(m) for m in evaluated])
    ref = np.concatenate([joint_features(m) for m in reference])
    out = frechet_breakdown(ev, ref, list(evaluated[0].joint_names))
    joints = [_rounded(r) for r in out["features"][: args.top]]
    figures = {k: round(out[k], 4) for k in ("distance", "mean_term", "covariance_term")}
    print(
        json.dumps(
            {"ref": inputs.art.ref, "reference": inputs.ref_art.ref, **figures, "joints": joints}
        )
    )


def _rounded(row: dict) -> dict:
    return {
        k: round(v, 4)
        if isinstance(v, float)
        else [round(x, 3) for x in v]
        if isinstance(v, list)
        else v
        for k, v in row.items()
    }


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
