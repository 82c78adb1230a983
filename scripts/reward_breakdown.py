"""Which reward terms pay a policy at a fixed command, in the task it was trained on.

Usage: ``python scripts/reward_breakdown.py policy:A [policy:B ...] [--vx 0.5 1.0]
[--from-stand] [--imitation-gate SIGMA] [--envs 32] [--seconds 10] [--store artifacts]``.

Rolls each policy out deterministically (its training task without randomisation, pushes
or time-outs; episodes from the default pose, the first 2 s left out) under each constant
forward command (``--from-stand``: command 0 for those first 2 s, as the walk check's
schedule starts), and prints one JSON line per (policy, command): the mean forward speed
and RMS yaw rate of the robot and of the GMP reference's base, the mean joint distance
between them (rad), the per-step mean of every weighted reward term (reward rate, before
the positive clip), the mean total before and after the clip, and the fall count.
``--noise``: the actions drawn as in training (the policy's mean plus its learned Gaussian
noise, ``distribution.std_param`` of its ``model.pt``), to see what the training rollouts
are paid.
Comparing a policy that walks at a command with one that stands there says which terms
make standing pay.
"""

from __future__ import annotations

import argparse
import json

import torch

from gmpctl.core.checkpoint import load_checkpoint
from gmpctl.core.errors import InputError
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.locomotion.rewards import heading_velocity
from gmpctl.locomotion.rollout import eval_env
from gmpctl.locomotion.stage import load_policy

WARMUP_S = 2.0


def breakdown(store: ArtifactStore, ref: str, vx: float, args: argparse.Namespace) -> dict:
    envs, seconds = args.envs, args.seconds
    art = store.resolve(ref, "policy")
    env = eval_env(store, art, envs)
    if args.imitation_gate is not None:  # score under a gate the policy was not trained with
        gate = None if args.imitation_gate == 0 else args.imitation_gate
        env.config = env.config.model_copy(update={"imitation_gate": gate})
    policy = load_policy(art, env)
    std = action_std(art) if args.noise else None
    gen = torch.Generator().manual_seed(0)
    first = 0.0 if args.from_stand else vx
    env.command[:] = torch.tensor([first, 0.0, 0.0])
    env.to_resample[:] = 10**9
    if env.reference is not None:
        env.reference.anchor(torch.arange(envs), env.features())
        env.ref_next = env.reference.advance(env.command)
    steps, warm = int(seconds / env.dt), int(WARMUP_S / env.dt)
    sums: dict[str, float] = {}
    clipped = speed = ref_speed = joint_dist = yaw_sq = ref_yaw_sq = 0.0
    falls = 0
    with torch.no_grad():
        obs = env.get_observations()
        for t in range(steps):
            action = policy(obs["policy"])
            if std is not None:
                action = action + std * torch.randn(action.shape, generator=gen)
            obs, reward, done, extras = env.step(action)
            env.to_resample[:] = 10**9
            falls += int((done & ~extras["time_outs"]).sum())
            if t < warm:
                continue
            env.command[:] = torch.tensor([vx, 0.0, 0.0])
            if env.reference is not None:
                raw = env.reference.raw()
                sl = env.reference.layout.slices
                ref_speed += float(raw[:, sl["v_base"]][:, 0].mean())
                joint_dist += float((raw[:, sl["q"]] - env.dof_pos).norm(dim=1).mean())
                ref_yaw_sq += float((raw[:, sl["w_base"]][:, 2] ** 2).mean())
            yaw_sq += float((env.ang_vel_w[:, 2] ** 2).mean())
            for key, value in extras["log"].items():
                if key.startswith("/reward/") and key != "/reward/clipped_fraction":
                    sums[key[8:]] = sums.get(key[8:], 0.0) + float(value) / env.dt
            clipped += float(reward.mean()) / env.dt  # after the clip, with termination
            speed += float(heading_velocity(env)[:, 0].mean())
    n = steps - warm
    total = sum(v for k, v in sums.items() if k != "termination")
    return {
        "policy": art.ref,
        "vx_command": vx,
        "vx_mean": round(speed / n, 3),
        "from_stand": args.from_stand,
        "imitation_gate": env.config.imitation_gate,
        "noise": bool(args.noise),
        "ref_vx_mean": round(ref_speed / n, 3),
        "ref_joint_distance": round(joint_dist / n, 3),
        "yaw_rate_rms": round((yaw_sq / n) ** 0.5, 3),
        "ref_yaw_rate_rms": round((ref_yaw_sq / n) ** 0.5, 3),
        "falls": falls,
        "total_raw": round(total / n, 3),
        "total_clipped": round(clipped / n, 3),
        "terms": {k: round(v / n, 3) for k, v in sorted(sums.items())},
    }


def action_std(art: Artifact) -> torch.Tensor:
    """The policy's learned action noise (per action), read as tensors only."""
    state = load_checkpoint(art.file("model.pt"), "cpu", f"{art.ref}: model.pt")
    actor = state["actor_state_dict"]
    if "distribution.std_param" not in actor:
        raise InputError(f"{art.ref}: model.pt holds no learned action noise (std_param)")
    return actor["distribution.std_param"].float()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--vx", type=float, nargs="+", default=[0.5, 1.0])
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--store", default="artifacts")
    parser.add_argument(
        "--from-stand", action="store_true", help="command 0 for the first 2 s (left out)"
    )
    parser.add_argument(
        "--noise", action="store_true", help="actions drawn with the policy's training noise"
    )
    parser.add_argument(
        "--imitation-gate", type=float, help="score with this task.imitation_gate (0: none)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    store = ArtifactStore(args.store)
    for ref in args.refs:
        for vx in args.vx:
            print(
                json.dumps(breakdown(store, ref, vx, args)),
                flush=True,
            )


if __name__ == "__main__":
    main()
