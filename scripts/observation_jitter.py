"""Where a policy's chatter shows: the share of power above 4 Hz (``gmpctl.metrics.jitter``)
of each block of its observation, of its actions, of its gait source's targets (contacts,
sole heights) and of its own sole heights, in one deterministic rollout at a constant
forward command.

Usage: ``python scripts/observation_jitter.py policy:A [policy:B ...] [--vx 1.0]
[--seconds 10] [--envs 4] [--store artifacts]``.

Each policy runs in its training task without randomisation (``eval_env``), from the
default pose, its reference (if any) anchored there; the first 2 s are left out, and so is
every environment that fell (a reset's jump would read as chatter, and the command block of
a reset environment as varying); the figures are means over the block's columns and the
environments kept (``envs_kept``). Smooth inputs with
chattering actions say the chatter is the closed loop's, not the gait source's. Prints one
JSON line per policy.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import eval_env
from gmpctl.locomotion.stage import load_policy
from gmpctl.metrics.jitter import high_frequency_share

WARMUP_S = 2.0


def share(x: np.ndarray, fps: float) -> float:
    """Mean high-frequency share over the columns of every environment's ``(T, B, K)``."""
    values = [high_frequency_share(x[:, b], fps) for b in range(x.shape[1])]
    return round(float(np.nanmean(np.concatenate(values))), 3)


def probe(store: ArtifactStore, ref: str, args: argparse.Namespace) -> dict[str, object]:
    art = store.resolve(ref, "policy")
    env = eval_env(store, art, args.envs)
    policy = load_policy(art, env)
    command = torch.tensor([args.vx, 0.0, 0.0])
    env.command[:] = command
    env.to_resample[:] = 10**9
    if env.reference is not None:
        env.reference.anchor(torch.arange(args.envs), env.features())
        env.ref_next = env.reference.advance(env.command)
    steps, warm = int(args.seconds / env.dt), int(WARMUP_S / env.dt)
    rec: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "action", "target", "robot")}
    fell = torch.zeros(args.envs, dtype=torch.bool)
    with torch.no_grad():
        obs = env.get_observations()
        for t in range(steps):
            action = policy(obs["policy"])
            obs, _, done, extras = env.step(action)
            env.command[:] = command
            env.to_resample[:] = 10**9
            fell |= done & ~extras["time_outs"]
            if t < warm:
                continue
            rec["obs"].append(obs["policy"].numpy().copy())
            rec["action"].append(action.numpy().copy())
            if env.gait_source is not None:
                raw = env.reference.raw() if env.reference is not None else None
                contact, height = env.gait_targets(raw)
                rec["target"].append(torch.cat((contact.float(), height), dim=1).numpy())
            rec["robot"].append(env.foot_heights().numpy().copy())
    fps = 1.0 / env.dt
    keep = (~fell).numpy()
    out: dict[str, object] = {
        "policy": art.ref,
        "vx_command": args.vx,
        "envs_fell": int(fell.sum()),
        "envs_kept": int(keep.sum()),
    }
    if not keep.any():
        return out
    rec = {k: [a[keep] for a in v] for k, v in rec.items()}
    out["actions"] = share(np.array(rec["action"]), fps)
    out["robot_sole_heights"] = share(np.array(rec["robot"]), fps)
    if rec["target"]:
        out["gait_targets"] = share(np.array(rec["target"]), fps)
    x = np.array(rec["obs"])
    blocks: dict[str, float] = {}
    start = 0
    for block, size in env.obs_layout.policy:
        cols = x[:, :, start : start + size]
        start += size
        if np.ptp(cols, axis=0).max() > 0:  # a constant block (the command) has no power
            blocks[block] = share(cols, fps)
    out["observation"] = blocks
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("refs", nargs="+")
    parser.add_argument("--vx", type=float, default=1.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--store", default="artifacts")
    args = parser.parse_args()
    torch.set_num_threads(1)
    store = ArtifactStore(args.store)
    for ref in args.refs:
        print(json.dumps(probe(store, ref, args)), flush=True)


if __name__ == "__main__":
    main()
