"""A policy trained in stages, retrained from scratch stage by stage, then scored.

Usage::

    python benchmarks/train_chain.py --recipe configs/recipes/g1_walk_warp_yawavg.toml \\
        [--store artifacts] [--max-minutes N] [--threads 1] [--suffix -rerun] [--score]
        [--reference motion:unitree_g1]
    python benchmarks/train_chain.py --recipe FILE --check   # the recipe's profiles only

A recipe (TOML, read as data) names the command artifact the chain is guided by
(``command``) and one ``[[stage]]`` per training run, in order: ``name``, ``config`` (a
``gmpctl train`` config file), ``iterations``, ``profile`` (the ``--set`` items of
``scripts/profile_variant.py``: the robot-profile variant it trains under) and
``profile_sha256`` (the first 12 hex digits of the profile hash its policy records,
checked before it trains, so a recipe that no longer gives the profile it names fails
before any training). Each stage after the first starts from the previous stage's policy
(``--init-from``). Every stage runs ``gmpctl train ... --resume`` with the time left of
``--max-minutes``: a stage already trained is reused (the same id), one stopped by the
budget is continued by rerunning the same command (the script exits 3 and says so).
Retraining a chain in a store that holds its policies reuses them: use another store or
``--suffix``, which is appended to every stage's name. ``--score`` scores the last stage
with ``benchmarks/train_row.py --score`` (its walk check and ``gmpctl eval``) and prints
that JSON row with the chain's env steps; otherwise one JSON line per stage is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NoReturn

import tomllib

ROOT = Path(__file__).resolve().parents[1]
STAGE_KEYS = {"name", "config", "iterations", "profile", "profile_sha256"}


def fail(message: str) -> NoReturn:
    """Bad input: one line on stderr, exit 2."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def load_recipe(path: Path) -> dict[str, Any]:
    """The recipe at ``path``, checked: SystemExit(2) naming the file and field if wrong."""
    try:
        with path.open("rb") as fh:
            recipe = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        fail(f"{path}: cannot read the recipe: {exc}")
    stages = recipe.get("stage")
    if not isinstance(recipe.get("command"), str) or not isinstance(stages, list) or not stages:
        fail(f'{path}: expected command = "kind:name" and [[stage]] tables')
    for i, stage in enumerate(stages):
        where = f"{path}: stage {i + 1}"
        if set(stage) != STAGE_KEYS:
            fail(f"{where}: expected the keys {sorted(STAGE_KEYS)}")
        if not isinstance(stage["iterations"], int) or stage["iterations"] < 1:
            fail(f"{where}: iterations: expected a positive integer")
        if not (ROOT / stage["config"]).is_file():
            fail(f"{where}: config: no file {stage['config']}")
    return recipe


def variant(stage: dict[str, Any], out: Path, robot: str = "unitree_g1") -> str:
    """Write the stage's profile variant to ``out``; its profile hash (12 hex digits),
    checked against the recipe's."""
    sets = [a for item in stage["profile"] for a in ("--set", item)]
    script = ROOT / "scripts" / "profile_variant.py"
    cmd = [sys.executable, str(script), "--out", str(out), "--robot", robot, *sets]
    made = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if made.returncode != 0:
        why = (made.stderr.strip().splitlines() or ["failed"])[-1]
        fail(f"stage {stage['name']}: profile: {why}")
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.policy_profile import profile_sha256

    digest = profile_sha256(load_robot_profile(str(out / "robots" / f"{robot}.toml")))[:12]
    if digest != stage["profile_sha256"]:
        fail(
            f"stage {stage['name']}: its profile variant hashes to {digest}, the recipe "
            f"says {stage['profile_sha256']}"
        )
    return digest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", type=Path, required=True)
    parser.add_argument("--store", default="artifacts")
    parser.add_argument("--max-minutes", type=float, default=None)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--suffix", default="")
    parser.add_argument("--check", action="store_true", help="check the profiles only")
    parser.add_argument("--score", action="store_true", help="score the last stage")
    parser.add_argument(
        "--reference", default=None, help="eval's reference motion (default: the lineage's)"
    )
    args = parser.parse_args()
    recipe = load_recipe(args.recipe)
    start, previous, rows = time.monotonic(), None, []
    with tempfile.TemporaryDirectory() as tmp:
        for i, stage in enumerate(recipe["stage"]):
            profiles = Path(tmp) / f"stage{i}"
            variant(stage, profiles)
            if args.check:
                continue
            row = _train(args, recipe["command"], stage, profiles, previous, start)
            rows.append(row)
            print(json.dumps(row), flush=True)
            if row["iterations"] < stage["iterations"]:
                print(
                    f"{stage['name']}: stopped by --max-minutes at {row['iterations']} of "
                    f"{stage['iterations']} iterations; rerun the same command to continue",
                    file=sys.stderr,
                )
                raise SystemExit(3)
            previous = row["ref"]
    if args.check:
        print(json.dumps({"recipe": str(args.recipe), "stages": len(recipe["stage"])}))
    elif args.score:
        _score(args, rows)


def _train(
    args: argparse.Namespace,
    command: str,
    stage: dict[str, Any],
    profiles: Path,
    previous: str | None,
    start: float,
) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "gmpctl", "train", command, "--config", stage["config"]]
    cmd += ["--init-from", previous] if previous else []
    cmd += ["--max-iterations", str(stage["iterations"]), "--resume"]
    cmd += ["--threads", str(args.threads), "--name", stage["name"] + args.suffix]
    cmd += ["--store", args.store, "--json"]
    if args.max_minutes is not None:
        left = args.max_minutes - (time.monotonic() - start) / 60
        cmd += ["--max-minutes", f"{max(left, 0.1):.2f}"]
    env = {**os.environ, "GMPCTL_PROFILES": str(profiles), "OMP_NUM_THREADS": str(args.threads)}
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"{shlex.join(cmd)} failed ({done.returncode}): {done.stderr[-500:]}")
    out = json.loads(done.stdout)
    return {
        "stage": stage["name"],
        "ref": out["ref"],
        "iterations": int(out["iterations"]),
        "env_steps": out["env_steps"],
        "train_seconds": out["train_seconds"],
    }


def _score(args: argparse.Namespace, rows: list[dict[str, Any]]) -> None:
    last = rows[-1]["ref"]
    cmd = [sys.executable, str(ROOT / "benchmarks" / "train_row.py"), "--store", args.store]
    cmd += ["--reference", args.reference] if args.reference else []
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}  # rollouts that repeat exactly
    done = subprocess.run(
        [*cmd, "--score", last], env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"scoring {last} failed ({done.returncode}): {done.stderr[-500:]}")
    row = json.loads(done.stdout)
    steps = sum(float(r["env_steps"]) for r in rows)
    print(json.dumps({"recipe": str(args.recipe), "chain_env_steps": steps, "stages": rows, **row}))


if __name__ == "__main__":
    main()
