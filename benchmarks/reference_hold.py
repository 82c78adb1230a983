"""The online reference's cost per policy step with standing environments: held at one
cached standing frame and preview (``ReferenceGenerator.hold``, what
``task.stand_reference`` does) against anchoring them every step (their preview then
regenerated every step), and with no standing environment.

Usage: ``python benchmarks/reference_hold.py --store S [--command REF] [--envs 512]
[--standing 128] [--preview 16] [--steps 50] [--repeats 5]``. One torch thread; prints one
JSON line with the medians of ``--repeats`` rounds, in ms per policy step.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.reference import reference_from_artifact


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--command", default="command:fb075-post10")
    parser.add_argument("--envs", type=int, default=512)
    parser.add_argument("--standing", type=int, default=128)
    parser.add_argument("--preview", type=int, default=16)
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    store = ArtifactStore(args.store)
    ref = reference_from_artifact(store, store.resolve(args.command, "command"), args.envs)
    ref.set_horizon(args.preview)
    ids, still = torch.arange(args.envs), torch.arange(args.standing)
    command = torch.zeros(args.envs, 3)
    command[args.standing :, 0] = 1.0  # the others walk at 1 m/s
    ref.advance_some(ids, command)
    frame = ref.raw()[0].clone()

    def anchored() -> None:
        ref.anchor(still, frame.expand(args.standing, -1))
        ref.advance_some(ids, command)

    def held() -> None:
        ref.hold(still, frame)
        ref.advance_some(ids, command)

    def no_standing() -> None:
        ref.advance_some(ids, command)

    cases: dict[str, Callable[[], None]] = {
        "no_standing": no_standing,
        "anchored_every_step": anchored,
        "held": held,
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeats):  # interleaved rounds: a noisy machine hits every case alike
        for name, step in cases.items():
            began = time.perf_counter()
            for _ in range(args.steps):
                step()
            times[name].append((time.perf_counter() - began) / args.steps * 1e3)
    medians = {f"{k}_ms": round(statistics.median(v), 2) for k, v in times.items()}
    print(json.dumps({"envs": args.envs, "standing": args.standing, "preview": args.preview,
                      **medians}))  # fmt: skip


if __name__ == "__main__":
    main()
