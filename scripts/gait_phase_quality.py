"""How smoothly the phase a GMP policy observes moves: the reference's estimated gait
phase (``task.gait_phase``) against the clock baseline's, which moves 0.025 a frame.

Usage: ``python scripts/gait_phase_quality.py policy:REF [--vx 1.0] [--envs 16]
[--seconds 10] [--store artifacts]``.

Rolls the policy out deterministically in its own training task (no randomisation or
pushes, episodes from the default pose) under a constant forward command, and after 2 s
prints one JSON object: the per-frame increments of the observed phase (the block
``clock_phase``, wrapped to [-0.5, 0.5)): their mean, standard deviation and 5th / 95th
percentiles, how often a second one exceeds 0.1 in size, the share of frames it does not
move, the clock's increment for comparison, and the robot's lift-offs per second per foot.
"""

from __future__ import annotations

import argparse
import json

import torch

from gmpctl.core.errors import InputError
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.gait import CLOCK_PERIOD
from gmpctl.locomotion.observations import reference_phase
from gmpctl.locomotion.rollout import eval_env
from gmpctl.locomotion.stage import load_policy

WARMUP_S = 2.0


@torch.no_grad()
def phase_quality(store: ArtifactStore, ref: str, vx: float, envs: int, seconds: float) -> dict:
    """The figures of the module docstring."""
    art = store.resolve(ref, "policy")
    env = eval_env(store, art, envs, seed=0)
    if env.gait_phase is None:
        raise InputError(f"{art.ref}: its task observes no reference phase (task.gait_phase)")
    policy = load_policy(art, env)
    command = torch.tensor([vx, 0.0, 0.0])
    phases, contacts = [], []
    for _ in range(round(seconds / env.dt)):
        env.command[:], env.to_resample[:] = command, 10**9
        env.step(policy(env.get_observations()["policy"]))
        phases.append(reference_phase(env).clone())
        contacts.append(env.contact.clone())
    skip = round(WARMUP_S / env.dt)
    phase = torch.stack(phases)[skip:]
    step = torch.remainder(phase[1:] - phase[:-1] + 0.5, 1.0) - 0.5
    contact = torch.stack(contacts)[skip:]
    seconds_seen = len(contact) * env.dt
    lifts = (contact[:-1] & ~contact[1:]).float().sum(0) / seconds_seen
    p05, p95 = step.flatten().quantile(torch.tensor([0.05, 0.95])).tolist()
    return {
        "policy": art.ref,
        "vx": vx,
        "smooth": env.gait_phase.smooth,
        "increment_mean": round(float(step.mean()), 4),
        "increment_std": round(float(step.std()), 4),
        "increment_p05_p95": [round(p05, 4), round(p95, 4)],
        "jumps_over_0_1_per_s": round(
            float((step.abs() > 0.1).float().sum() / envs / seconds_seen), 2
        ),
        "still_share": round(float((step.abs() < 1e-6).float().mean()), 3),
        "clock_increment": round(env.dt / CLOCK_PERIOD, 4),
        "robot_liftoffs_per_s_per_foot": round(float(lifts.mean()), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--vx", type=float, default=1.0)
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--store", default="artifacts")
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    print(json.dumps(phase_quality(store, args.ref, args.vx, args.envs, args.seconds)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
