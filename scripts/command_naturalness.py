"""The naturalness figures of a fitted command encoder, computed again with today's code
(`gmpctl.command.figures.naturalness`): the JFID of its command-following motion at 0.5 /
1.0 / 1.5 m/s against the prior's training clips (after the settling time, and with it),
and of real training frames at those speeds, with the ratios issue 15 sets a target on,
and the tracking errors (stride-level MAE per test command) with whether the targets hold.

Usage: ``python scripts/command_naturalness.py command:REF [--store artifacts] [--seed 0]
[--rollouts N]`` (N start frames per speed; default: the encoder's recorded tracking
config's `naturalness_rollouts`).
Prints one JSON object. The encoder's own manifest keeps the figures of the code it was
fitted with.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gmpctl.command import load_command
from gmpctl.command.figures import TrackingConfig, naturalness, targets_met, tracking
from gmpctl.command.stage import training_motions
from gmpctl.core.errors import InputError, run_script
from gmpctl.core.store import ArtifactStore


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rollouts", type=int, default=None)
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    art = store.resolve(args.ref, "command")
    model = load_command(store, art)
    prior_art = store.by_id(art.manifest.inputs[0].id)
    if prior_art is None:
        raise InputError(f"{art.ref}: its prior is not in {store.root}")
    tracking_config = TrackingConfig(**art.manifest.config.get("tracking", {}))
    if args.rollouts is not None:
        tracking_config = tracking_config.model_copy(update={"naturalness_rollouts": args.rollouts})
    nat = naturalness(
        model.prior, model.encoder, training_motions(store, prior_art), tracking_config, args.seed
    )
    track = tracking(model.prior, model.encoder, tracking_config, args.seed)
    real = nat["JFID_real_at_speed"]
    recorded = art.manifest.metrics.get("naturalness")
    recorded = recorded if isinstance(recorded, dict) else {}

    def ratios(per_speed: dict) -> dict:
        return {
            k: round(v / real[k], 3) if v is not None and real.get(k) else None
            for k, v in per_speed.items()
        }

    print(
        json.dumps(
            {
                "command": art.ref,
                "JFID_command_per_speed": nat["JFID_command_per_speed"],
                "ratio_to_real": ratios(nat["JFID_command_per_speed"]),
                "JFID_command_per_speed_with_settle": nat["JFID_command_per_speed_with_settle"],
                "ratio_to_real_with_settle": ratios(nat["JFID_command_per_speed_with_settle"]),
                "JFID_real_at_speed": real,
                "rollouts": tracking_config.naturalness_rollouts,
                "seed": args.seed,
                "settle_s": nat["settle_s"],
                "seconds": nat["seconds"],
                "manifest_JFID_command_per_speed": recorded.get("JFID_command_per_speed"),
                "tracking_mae": {k: round(v["mae"], 4) for k, v in track.items()},
                "tracking_targets_met": targets_met(track),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    run_script(main)
