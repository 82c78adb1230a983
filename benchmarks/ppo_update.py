"""Where a PPO iteration's time goes, by network size: collection (physics, observations,
rewards, the lockstep prior) against learning (rsl-rl's update, mirror loss on).

Usage::

    python benchmarks/ppo_update.py [--iterations 8] [--threads 2] \\
        [--hidden 512,256,128 256,128,128]

Imports the shipped bundles (`pretrained/`: the policy's command encoder and prior, and the
scratch run's motion, which training starts episodes from) into a temporary store, trains
``configs/g1_walk.toml`` from scratch for a few iterations with each hidden-layer size,
and prints one JSON object: per size, the median collection and learning time per
iteration (rsl-rl's own log, the first iteration left out) and env steps/s. Run it on an
idle machine; compare sizes within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUNDLES = ("g1-gmp-walk.tar.xz", "g1-walk-scratch.tar.xz")


def _run(args: list[str], env_threads: int) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": str(env_threads)}
    done = subprocess.run(
        [sys.executable, "-m", "gmpctl", *args], capture_output=True, text=True, env=env
    )
    if done.returncode != 0:
        raise SystemExit(f"gmpctl {' '.join(args)} failed: {done.stderr[-500:]}")


def _medians(log: Path) -> dict[str, float]:
    text = log.read_text()
    collect = [float(x) for x in re.findall(r"Collection time: ([\d.]+)s", text)][1:]
    learn = [float(x) for x in re.findall(r"Learning time: ([\d.]+)s", text)][1:]
    fps = [float(x) for x in re.findall(r"Steps per second: (\d+)", text)][1:]
    return {
        "collection_s": round(statistics.median(collect), 3),
        "learning_s": round(statistics.median(learn), 3),
        "env_steps_per_s": round(statistics.median(fps)),
        "iterations_timed": len(learn),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--hidden", nargs="+", default=["512,256,128", "256,128,128"])
    args = parser.parse_args()
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "store"
        for bundle in BUNDLES:
            _run(
                ["artifacts", "import", str(ROOT / "pretrained" / bundle), "--store", str(store)], 1
            )
        base = (ROOT / "configs" / "g1_walk.toml").read_text()
        for hidden in args.hidden:
            sizes = [int(h) for h in hidden.split(",")]
            config = Path(tmp) / f"h{'-'.join(map(str, sizes))}.toml"
            config.write_text(re.sub(r"hidden = \[[^\]]*\]", f"hidden = {sizes}", base))
            name = f"bench-{'-'.join(map(str, sizes))}"
            _run(
                [
                    "train", "command:unitree_g1", "--config", str(config), "--name", name,
                    "--max-iterations", str(args.iterations), "--threads", str(args.threads),
                    "--store", str(store),
                ],
                args.threads,
            )  # fmt: skip
            log = next((store / "runs" / "train").glob(f"{name}-*/rank0/rsl_rl.log"))
            rows[hidden] = _medians(log)
    print(json.dumps({"iterations": args.iterations, "threads": args.threads, "rows": rows}))


if __name__ == "__main__":
    main()
