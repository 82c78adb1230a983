"""One row of the locomotion comparison table, trained from scratch and scored.

Usage::

    python benchmarks/train_row.py --store artifacts --guidance gmp|none|clock|amp \\
        [--seed 0] [--env-steps 20e6] [--num-envs 1024] [--threads 2] [--command REF] \\
        [--extra "--no-gait"]

Trains ``gmpctl train`` with the shipped settings for the given environment-step
budget (iterations = steps / (num_envs * 24)), then prints one JSON object: the
training's env steps and steps/s, the env steps at which the episode length first
reached 5 / 10 / 15 s, ``scripts/walk_check.py``'s figures (does it walk under the issue's
schedule, and does it survive 32 randomised episodes) and ``gmpctl eval``'s paper-protocol
figures (JFID, KFID, JDTW, KDTW, MELV). Every row of the README's table is one run of
this script; rerun it to check a row.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STEPS_PER_ENV = 24


def _gmpctl(args: list[str]) -> dict:
    cmd = [sys.executable, "-m", "gmpctl", *args, "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{shlex.join(cmd)} failed ({done.returncode}): {done.stdout[-500:]}")
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default="artifacts")
    parser.add_argument("--guidance", default="gmp", choices=["gmp", "none", "clock", "amp"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-steps", type=float, default=20e6)
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--command", default="command:unitree_g1")
    parser.add_argument("--extra", default="", help="more `gmpctl train` options")
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    iterations = math.ceil(args.env_steps / (args.num_envs * STEPS_PER_ENV))
    name = args.name or f"g1-{args.guidance}-s{args.seed}"
    train = _gmpctl(
        [
            "train",
            args.command,
            "--guidance",
            args.guidance,
            "--num-envs",
            str(args.num_envs),
            "--max-iterations",
            str(iterations),
            "--threads",
            str(args.threads),
            "--seed",
            str(args.seed),
            "--name",
            name,
            "--store",
            args.store,
            *shlex.split(args.extra),
        ]
    )
    ref = train["ref"]
    from gmpctl.core.store import ArtifactStore

    store = ArtifactStore(args.store)
    history = store.resolve(ref).manifest.metrics["history"]
    reached = {}
    for bar in (5, 10, 15):
        hit = [h["env_steps"] for h in history if h.get("episode_length_s", 0) >= bar]
        reached[f"{bar}s"] = hit[0] if hit else None
    sys.path.insert(0, str(ROOT / "scripts"))
    from walk_check import check

    walk = check(store, ref, robust=32)
    ev = _gmpctl(["eval", ref, "--exclude-reference-clip", "*FW*", "--store", args.store])
    print(
        json.dumps(
            {
                "ref": ref,
                "guidance": args.guidance,
                "seed": args.seed,
                "env_steps": train["env_steps"],
                "steps_per_s": train["final"].get("steps_per_s"),
                "episode_length_reached_at": reached,
                "walk_check": walk,
                "eval": ev,
            }
        )
    )


if __name__ == "__main__":
    main()
