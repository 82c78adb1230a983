"""PPO (rsl-rl) against back-propagation for the command encoder, side by side.

Usage: ``python benchmarks/command_methods.py --store S [--prior REF] [--methods ppo
backprop] [--ppo-iterations N] [--backprop-iterations N] [--seed 0]``.

Trains the encoder of the prior ``REF`` (default: the newest prior in the store; make
one with ``make demo`` or ``gmpctl fit-prior --holdout '*FW*'``) once per method with the
``quick`` preset (iterations overridable) through the fit-command stage itself, into
artifacts named ``bench-<method>`` in that store, and prints one JSON line per method
and a table: training seconds, the stride-level forward-speed MAE per test command,
the yaw-rate MAE, the vy MAE, and the naturalness figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from gmpctl.command.stage import preset_config, run_fit_command, training_profile
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import ArtifactStore


def run(
    store: ArtifactStore, prior: str | None, method: str, iterations: int | None, seed: int
) -> dict[str, Any]:
    overrides: dict[str, Any] = {method: {"iterations": iterations}} if iterations else {}
    config = preset_config("quick", method, training_profile(store, prior), **overrides)  # type: ignore[arg-type]
    art, _ = run_fit_command(
        prior, config, store, opts=RunOptions(seed=seed, name=f"bench-{method}", force=True)
    )
    m = art.manifest.metrics
    nat = m["naturalness"]
    return {
        "method": method,
        "ref": art.ref,
        "iterations": m["iterations"],
        "train_seconds": m["train_seconds"],
        "mae": {k: round(v["mae"], 4) for k, v in m["tracking"].items()},
        "mae_frame": {k: round(v["mae_frame"], 4) for k, v in m["tracking"].items()},
        "targets_met": m["tracking_targets_met"],
        "JFID_command": nat["JFID_command"],
        "JFID_command_per_speed": nat["JFID_command_per_speed"],
        "JFID_prior": nat["JFID_prior"],
        "ratio_command_to_prior": nat["ratio_command_to_prior"],
        "JFID_real_at_speed": nat["JFID_real_at_speed"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, required=True)
    parser.add_argument("--prior", default=None)
    parser.add_argument("--methods", nargs="+", default=["backprop", "ppo"])
    parser.add_argument("--ppo-iterations", type=int, default=None)
    parser.add_argument("--backprop-iterations", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    rows = []
    for method in args.methods:
        its = args.ppo_iterations if method == "ppo" else args.backprop_iterations
        row = run(store, args.prior, method, its, args.seed)
        print(json.dumps(row), flush=True)
        rows.append(row)
    labels = list(rows[0]["mae"])
    print("\n| figure | " + " | ".join(r["method"] for r in rows) + " |")
    print("|---|" + "---|" * len(rows))
    print("| train s | " + " | ".join(f"{r['train_seconds']:.0f}" for r in rows) + " |")
    for label in labels:
        cells = " | ".join(f"{r['mae'][label]:.3f} ({r['mae_frame'][label]:.3f})" for r in rows)
        print(f"| MAE {label} | {cells} |")
    print(
        "| JFID command / prior | "
        + " | ".join(f"{r['JFID_command']:.3f} / {r['JFID_prior']:.3f}" for r in rows)
        + " |"
    )


if __name__ == "__main__":
    main()
