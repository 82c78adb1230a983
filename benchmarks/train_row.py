"""One row of the locomotion comparison table, trained from scratch and scored.

Usage::

    python benchmarks/train_row.py --store artifacts --guidance gmp|none|clock|amp \\
        [--config configs/g1_none.toml] [--seed 0] [--env-steps 20e6] [--num-envs 1024] \\
        [--threads 2] [--command REF] [--extra "--no-gait"] [--name NAME]
    python benchmarks/train_row.py --store artifacts --score policy:REF   # score only

Trains ``gmpctl train`` for the given environment-step budget (iterations = steps /
(num_envs * 24)) with the shipped settings or those of ``--config`` (a ``gmpctl train``
config file; ``--guidance`` and ``--num-envs`` override it), then prints one JSON
object: the training's env steps and steps/s, the env steps at which the episode length
first reached 5 / 10 / 15 s, ``scripts/walk_check.py``'s figures (does it walk under the
issue's schedule, does it survive 32 randomised episodes, and the spread of its figures
over 8 more deterministic rollouts) and ``gmpctl eval``'s paper-protocol figures (JFID,
KFID, JDTW, KDTW, MELV) against the motion at the root of the policy's lineage (or
``--reference``), the 100STYLE FW clips excluded. ``--score`` skips the training and
scores a stored policy. Every row of the README's table is one run of this script;
rerun it to check a row (``OMP_NUM_THREADS=1``: rollout figures that repeat exactly).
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
    parser.add_argument("--guidance", default=None, choices=["gmp", "none", "clock", "amp"])
    parser.add_argument("--config", default=None, help="a `gmpctl train` config file")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-steps", type=float, default=20e6)
    parser.add_argument("--num-envs", type=int, default=None)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--command", default="command:unitree_g1")
    parser.add_argument("--extra", default="", help="more `gmpctl train` options")
    parser.add_argument("--name", default=None)
    parser.add_argument("--score", default=None, help="score this stored policy, no training")
    parser.add_argument(
        "--reference", default=None, help="eval's reference motion (default: the lineage's)"
    )
    args = parser.parse_args()
    row = _score(args, args.score) if args.score else _train_and_score(args)
    print(json.dumps(row))


def _train_and_score(args: argparse.Namespace) -> dict:
    num_envs = args.num_envs or _config_num_envs(args.config) or 1024
    iterations = math.ceil(args.env_steps / (num_envs * STEPS_PER_ENV))
    guidance = args.guidance or _config_guidance(args.config) or "gmp"
    name = args.name or f"g1-{guidance}-s{args.seed}"
    options = ["--config", args.config] if args.config else []
    options += ["--guidance", args.guidance] if args.guidance else []
    options += ["--num-envs", str(args.num_envs)] if args.num_envs else []
    train = _gmpctl(
        [
            "train",
            args.command,
            *options,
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
    return {"guidance": guidance, "seed": args.seed, **_score(args, train["ref"])}


def _score(args: argparse.Namespace, ref: str) -> dict:
    from gmpctl.core.store import ArtifactStore

    store = ArtifactStore(args.store)
    art = store.resolve(ref, "policy")
    metrics = art.manifest.metrics
    history = metrics["history"]
    reached = {}
    for bar in (5, 10, 15):
        hit = [h["env_steps"] for h in history if h.get("episode_length_s", 0) >= bar]
        reached[f"{bar}s"] = hit[0] if hit else None
    sys.path.insert(0, str(ROOT / "scripts"))
    from walk_check import check

    walk = check(store, art.ref, robust=32, spread=8)
    reference = ["--reference", args.reference] if args.reference else []
    ev = _gmpctl(
        ["eval", art.ref, *reference, "--exclude-reference-clip", "*FW*", "--store", args.store]
    )
    return {
        "ref": art.ref,
        "env_steps": metrics.get("env_steps"),
        "steps_per_s": (metrics.get("final") or {}).get("steps_per_s"),
        "episode_length_reached_at": reached,
        "walk_check": walk,
        "eval": ev,
    }


def _config_table(path: str | None) -> dict:
    if path is None:
        return {}
    import tomllib

    with open(path, "rb") as f:
        return tomllib.load(f)


def _config_num_envs(path: str | None) -> int | None:
    return _config_table(path).get("ppo", {}).get("num_envs")


def _config_guidance(path: str | None) -> str | None:
    return _config_table(path).get("task", {}).get("guidance")


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
