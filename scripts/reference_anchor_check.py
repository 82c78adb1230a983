"""How far the prior's first frame lands from the robot when anchored on a measured frame.

Usage: ``python scripts/reference_anchor_check.py policy:REF [--store artifacts]``.

Rolls the policy out 100 steps at 1.0 m/s (16 environments, no randomisation), then
anchors the GMP reference on the robots' measured frames and prints, per case (the rolled
out robots with their keypoint velocities; the default pose with zero velocities), the
largest |z| of the features constant in the training motion and the mean L2 joint
distance (rad) between the robot and the prior's next frame: once with those features
held at their constant (what gmpctl does) and once normalised as measured (before the fix).
"""

from __future__ import annotations

import argparse
import json

import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.rollout import eval_env
from gmpctl.locomotion.stage import load_policy


def _first_frame(env, feats: torch.Tensor, hold: bool) -> float:  # type: ignore[no-untyped-def]
    ref = env.reference
    z = ref.normalise(feats) if hold else (feats - ref.mean) / ref.std
    nxt = ref.model.decode(ref.encoder(env.command, z), z) * ref.std + ref.mean
    q = nxt[:, ref.layout.slices["q"]]
    return float((q - env.dof_pos).norm(dim=1).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", default="artifacts")
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    art = store.resolve(args.ref, "policy")
    env = eval_env(store, art, 16)
    policy = load_policy(art, env)
    env.command[:] = torch.tensor([1.0, 0.0, 0.0])
    env.to_resample[:] = 10**9
    out = {"policy": art.ref}
    with torch.no_grad():
        out["default_pose"] = _case(env, env.features())
        obs = env.get_observations()
        for _ in range(100):
            obs, _, _, _ = env.step(policy(obs["policy"]))
        before = env.keypoints.clone()
        obs, _, _, _ = env.step(policy(obs["policy"]))
        out["after_100_steps"] = _case(env, env.features((env.keypoints - before) / env.dt))
    print(json.dumps(out))


def _case(env, feats: torch.Tensor) -> dict:  # type: ignore[no-untyped-def]
    ref = env.reference
    z = ((feats - ref.mean) / ref.std)[:, ref.constant]
    return {
        "constant_features_max_abs_z": round(float(z.abs().max()), 2),
        "first_frame_joint_distance_rad_held": round(_first_frame(env, feats, True), 3),
        "first_frame_joint_distance_rad_as_measured": round(_first_frame(env, feats, False), 3),
    }


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
