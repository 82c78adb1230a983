"""What the prior's batch size costs: seconds per epoch of the quick preset's training
step at several batch sizes, on the real data.

Usage: ``python benchmarks/prior_batch.py --motion motion:g1-all [--store artifacts]
[--batches 128 256 512] [--steps 40] [--repeats 3] [--threads 2] [--holdout '*FW*']``.

For each batch size: ``--steps`` optimiser steps of the quick preset's loss (16-frame
windows, scheduled sampling at its end value, the KL at its full weight), timed
``--repeats`` times in interleaved rounds (the median is printed; the machine is shared
and noisy, so compare the ratios). The projected epoch is the time per window times the
number of training windows; the quick preset's 60 epochs follow. Prints one line of JSON.
Training quality at another batch size is not measured here: fit the prior with
``--config`` (``[train] batch_size = N``) and compare its figures.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.store import ArtifactStore
from gmpctl.prior.data import prepare
from gmpctl.prior.model import MotionCVAE
from gmpctl.prior.train import Windows, epoch_generator, preset_config, window_loss


def _time_steps(model: MotionCVAE, data: Windows, batch: int, steps: int, seed: int) -> float:
    config = preset_config("quick", batch_size=batch)
    optim = torch.optim.Adam(model.parameters(), lr=1e-4)
    gen = epoch_generator(seed, 0)
    order = torch.randint(int(data.starts.shape[0]), (steps, batch), generator=gen)
    began = time.perf_counter()
    for chunk in order:
        loss, _ = window_loss(model, data.batch(chunk), config, config.beta, 1.0, gen)
        optim.zero_grad(set_to_none=True)
        loss.backward()
        optim.step()
    return time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--motion", required=True)
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--batches", type=int, nargs="+", default=[128, 256, 512])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--holdout", nargs="*", default=["*FW*"])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    store = ArtifactStore(args.store)
    prior_data = prepare(load_motions(store.resolve(args.motion, "motion")), args.holdout)
    config = preset_config("quick")
    windows = Windows.build(prior_data.normalised(), config.window)
    n_windows = int(windows.starts.shape[0])
    model = MotionCVAE(prior_data.layout.dim, config.model)
    times: dict[int, list[float]] = {b: [] for b in args.batches}
    for r in range(args.repeats):
        for b in args.batches:
            times[b].append(_time_steps(model, windows, b, args.steps, r) / (args.steps * b))
    rows = {}
    for b in args.batches:
        per_window = statistics.median(times[b])
        rows[str(b)] = {
            "us_per_window": round(per_window * 1e6, 1),
            "epoch_s": round(per_window * n_windows, 1),
            "quick_training_s": round(per_window * n_windows * config.epochs, 1),
            "ratio_to_first": round(per_window / statistics.median(times[args.batches[0]]), 3),
        }
    print(
        json.dumps(
            {
                "motion": args.motion,
                "training_windows": n_windows,
                "threads": args.threads,
                "steps": args.steps,
                "repeats": args.repeats,
                "batches": rows,
            }
        )
    )


if __name__ == "__main__":
    main()
