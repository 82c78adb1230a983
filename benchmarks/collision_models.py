"""Physics throughput of the G1 task model with its full collision model against a
feet-only one (the candidate primitive-geometry model of the walking issue).

Usage: ``python benchmarks/collision_models.py [--envs 256] [--threads 1] [--repeats 3]``.

``full``: the task model as trained today (mesh collisions with the floor and between the
robot's bodies, plus the foot spheres). ``feet``: only the foot spheres and the pelvis /
torso (the fall bodies) collide, with the floor only. ``*-it``: the same with the
constraint solver at 10 iterations and 5 line-search iterations instead of 100 and 50.
Each variant steps ``--envs`` robots with PD targets near the default pose (random
offsets, robots reset every 50 policy steps so they stay upright and awake), 100 policy
steps of 4 substeps, interleaved over ``--repeats`` rounds; prints one JSON line per
variant with the median policy steps per second and the ratio to ``full``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.locomotion.backend import MujocoBatchBackend
from gmpctl.locomotion.scene import build_scene

STEPS, DECIMATION, RESET_EVERY = 100, 4, 50


def _variant(name: str) -> object:
    import mujoco

    model = build_scene(load_robot_profile("unitree_g1")).model
    if name.startswith("feet"):
        for i in range(model.ngeom):
            body = model.body(model.geom_bodyid[i]).name
            kind = model.geom_type[i]
            if kind == mujoco.mjtGeom.mjGEOM_PLANE:
                continue
            foot = kind == mujoco.mjtGeom.mjGEOM_SPHERE and "ankle_roll" in body
            keep = foot or body in ("pelvis", "torso_link")
            model.geom_contype[i], model.geom_conaffinity[i] = int(keep), 0
    if name.endswith("-it"):
        model.opt.iterations, model.opt.ls_iterations = 10, 5
    return model


def _rate(model: object, envs: int, threads: int, rng: np.random.Generator) -> float:
    backend = MujocoBatchBackend(model, envs, threads)
    q0 = np.array(model.key_qpos[0])  # type: ignore[attr-defined]
    nv = model.nv  # type: ignore[attr-defined]
    active = np.arange(7, q0.size)
    start = (np.arange(envs), np.tile(q0, (envs, 1)), np.zeros((envs, nv)))
    backend.reset(*start)
    began = time.perf_counter()
    for step in range(STEPS):
        backend.set_ctrl(q0[active][None] + 0.075 * rng.standard_normal((envs, active.size)))
        backend.step(DECIMATION)
        if step % RESET_EVERY == RESET_EVERY - 1:
            backend.reset(*start)
    return STEPS * envs / (time.perf_counter() - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    names = ("full", "feet", "full-it", "feet-it")
    models = {n: _variant(n) for n in names}
    rng = np.random.default_rng(0)
    rates: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(args.repeats):
        for n in names:
            rates[n].append(_rate(models[n], args.envs, args.threads, rng))
    full = statistics.median(rates["full"])
    for n in names:
        median = statistics.median(rates[n])
        print(
            json.dumps(
                {
                    "variant": n,
                    "envs": args.envs,
                    "threads": args.threads,
                    "policy_steps_per_s": round(median),
                    "ratio_to_full": round(median / full, 3),
                }
            )
        )


if __name__ == "__main__":
    main()
