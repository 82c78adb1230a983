"""Locomotion environment throughput against raw MuJoCo stepping of the same model.

Usage: ``python benchmarks/locomotion_env_throughput.py --store S [--command REF]
[--envs 64 256] [--threads N] [--steps 200] [--repeats 5] [--guidance gmp]``.

For each environment count, times (median of ``--repeats``) ``--steps`` policy steps of
:class:`gmpctl.locomotion.env.LocomotionEnv` (random actions; GMP guidance with the
command artifact ``REF``, default the store's newest: observations, all reward terms,
terminations, resets, command changes, pushes and the lockstep prior + encoder) and the
same number of ``decimation``-substep calls of the bare ``mujoco.batch.Batch`` of the same
model, number of simulations and threads, driven by the same PD targets (so its robots
stay awake: robots at rest would be put to sleep by MuJoCo and cost almost nothing).
Prints one JSON line per count with both rates in policy steps per second (summed over
environments), their ratio, and
``physics_fraction``: the share of the environment's own step time spent inside its
physics call. The two differ because the bare batch's robots are never reset: they fall and
lie on the floor, a different contact load from the environment's standing, falling and
reset robots; ``physics_fraction`` compares the same simulations.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.backend import MujocoBatchBackend, default_threads
from gmpctl.locomotion.config import TaskConfig
from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.reference import reference_from_artifact
from gmpctl.locomotion.scene import build_scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--command", default=None)
    parser.add_argument("--envs", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--guidance", default="gmp", choices=["gmp", "none"])
    args = parser.parse_args()
    threads = args.threads or default_threads()
    torch.set_num_threads(threads)
    profile = load_robot_profile("unitree_g1")
    scene = build_scene(profile)
    store = ArtifactStore(args.store)
    art = None
    if args.guidance == "gmp":
        arts = (
            [store.resolve(args.command, "command")] if args.command else store.artifacts("command")
        )
        if not arts:
            raise SystemExit(f"{args.store}: no command artifact; run `make demo` first")
        art = max(arts, key=lambda a: a.manifest.created_at)
    for n in args.envs:
        ref = reference_from_artifact(store, art, n) if art is not None else None
        env = LocomotionEnv(
            profile,
            TaskConfig(guidance=args.guidance),
            num_envs=n,
            seed=0,
            reference=ref,
            scene=scene,
            nthread=threads,
        )
        gen = torch.Generator().manual_seed(0)
        acts = [torch.randn(n, env.num_actions, generator=gen) * 0.3 for _ in range(args.steps)]
        raw = MujocoBatchBackend(scene.model, n, threads)
        raw.reset(np.arange(n), np.tile(env.init_qpos, (n, 1)), np.zeros((n, scene.model.nv)))
        default = env.init_qpos[env.q_adr]
        ctrls = [default + env.action_scale * a.double().numpy() for a in acts]
        env_times, raw_times, fractions = [], [], []
        for _ in range(args.repeats):
            env.physics_seconds = 0.0
            began = time.perf_counter()
            for a in acts:
                env.step(a)
            env_times.append(time.perf_counter() - began)
            fractions.append(env.physics_seconds / env_times[-1])
            began = time.perf_counter()
            for ctrl in ctrls:
                raw.set_ctrl(ctrl)
                raw.step(env.decimation)
            raw_times.append(time.perf_counter() - began)
        env_rate = n * args.steps / statistics.median(env_times)
        raw_rate = n * args.steps / statistics.median(raw_times)
        print(
            json.dumps(
                {
                    "envs": n,
                    "threads": threads,
                    "guidance": args.guidance,
                    "decimation": env.decimation,
                    "timestep": profile.physics.timestep,
                    "env_policy_steps_per_s": round(env_rate),
                    "raw_policy_steps_per_s": round(raw_rate),
                    "raw_substeps_per_s": round(raw_rate * env.decimation),
                    "ratio": round(env_rate / raw_rate, 3),
                    "physics_fraction": round(statistics.median(fractions), 3),
                    "command": art.ref if art is not None else None,
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
