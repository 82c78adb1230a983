"""The GMP reference's own gait: free-running, and as a policy is shown it in a rollout.

Usage: ``python scripts/reference_gait.py policy:REF [--store artifacts] [--vx 1.0]``.

1. The policy's prior and command encoder roll out on their own for 8 s under a held
   forward command, from the robot's measured standing frame and from the data's mean
   frame: per foot, the share of frames in contact and lift-offs per second (contacts as
   the gait reward reads them, :func:`gmpctl.locomotion.gait.reference_gait`), and the
   reference's forward speed.
2. The policy rolls out for 10 s under the same command in its evaluation task (its
   anchor mode, no randomisation); per second, the reference's contact shares, its mean
   roll and pitch, and how often it was re-anchored to the robot.

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion import eval_env, load_policy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from command_gait import gait_figures

FPS = 50


def _gait(layout, frames: torch.Tensor, sole: torch.Tensor, toes=None) -> dict:  # type: ignore[no-untyped-def]
    return gait_figures(layout, frames, sole, FPS, toes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--vx", type=float, default=1.0)
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    art = store.resolve(args.ref, "policy")
    n = 2
    env = eval_env(store, art, n, seed=0)
    ref = env.reference
    if ref is None:
        raise SystemExit(f"{art.ref}: not a GMP policy (no reference)")
    lay, sole = ref.layout, env.sole
    cmd = torch.tensor([[args.vx, 0.0, 0.0]]).repeat(n, 1)
    out: dict = {"policy": art.ref, "vx_command": args.vx, "free_running": {}}
    standing = env.features()
    for label, state in (("from_robot_standing", standing), ("from_data_mean", None)):
        if state is None:
            ref.state[:] = 0.0
        else:
            ref.anchor(torch.arange(n), state)
        frames = []
        for _ in range(10 * FPS):
            ref.advance(cmd)
            frames.append(ref.raw()[0].clone())
        out["free_running"][label] = _gait(lay, torch.stack(frames[2 * FPS :]), sole, env.toe_key)
    env = eval_env(store, art, n, seed=0)
    ref = env.reference
    assert ref is not None
    policy = load_policy(art, env)
    env.command[:] = cmd
    ref.anchor(torch.arange(n), env.features())
    env.ref_next = ref.advance(env.command)
    env.to_resample[:] = 10**9
    shown, anchors = [], []
    with torch.no_grad():
        for _ in range(10 * FPS):
            env.step(policy(env.get_observations()["policy"]))
            env.to_resample[:] = 10**9
            env.command[:] = cmd
            shown.append(ref.raw()[0].clone())
            anchors.append(env.pop_log().get("/reference/reanchor_rate", 0.0))
    per_second = []
    rp = lay.slices["roll_pitch"]
    for s in range(10):
        window = torch.stack(shown[s * FPS : (s + 1) * FPS])
        row = _gait(lay, window, sole, env.toe_key)
        row["roll_pitch_mean"] = [round(float(x), 3) for x in window[:, rp].mean(0)]
        row["reanchor_rate"] = round(sum(anchors[s * FPS : (s + 1) * FPS]) / FPS, 3)
        per_second.append(row)
    out["shown_in_rollout"] = per_second
    print(json.dumps(out))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
