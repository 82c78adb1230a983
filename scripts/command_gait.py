"""Does the GMP reference walk? The gait of a command artifact's prior and encoder.

Usage: ``python scripts/command_gait.py command:REF [--store artifacts]
[--speeds 0.3,0.5,0.75,1.0,1.5] [--seconds 10]``.

The reference a GMP policy is shown rolls out from the robot's state under a held
forward command. Here the prior and command encoder roll out on their own (no policy, no
physics) for ``--seconds`` under each forward command, from the G1's measured standing
frame (where every episode that starts in the default pose anchors it) and from the
data's mean frame. Per start and speed, over all but the first 2 s: each foot's lift-offs
per second and share of frames in contact (contacts as the gait reward reads them,
:func:`gmpctl.locomotion.gait.reference_gait`), the reference's mean forward speed, and
whether both feet alternate as the walking bar asks of the robot (0.8-2.5 lift-offs per
second each). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.gait import reference_gait

SETTLE_S = 2.0
ALTERNATION = (0.8, 2.5)


def gait_figures(layout, frames: torch.Tensor, sole: torch.Tensor, fps: float, toes=None) -> dict:  # type: ignore[no-untyped-def]
    """Per foot of raw reference frames ``(T, D)``: lift-offs per second, share of frames
    in contact (the gait reward's contacts, with the profile's toes where ``toes``, the
    env's ``toe_key``, names them), the 95th percentile of the sole's height (cm, the
    swing apex the gait reward asks for), and the mean forward speed."""
    feet = tuple(layout.keypoint_names.index(n) for n in ("left_foot", "right_foot"))
    contact, height = reference_gait(layout, frames, feet, sole, toes)
    c = contact.numpy()
    lifts = (c[:-1] & ~c[1:]).sum(0) / (len(c) / fps)
    return {
        "contact_share": [round(float(x), 2) for x in c.mean(0)],
        "liftoffs_per_s": [round(float(x), 2) for x in lifts],
        "swing_p95_cm": [round(float(x) * 100, 1) for x in height.quantile(0.95, dim=0)],
        "vx_mean": round(float(frames[:, layout.command_index[0]].mean()), 3),
    }


def _gait(layout, frames: torch.Tensor, sole: torch.Tensor, fps: float, toes=None) -> dict:  # type: ignore[no-untyped-def]
    """:func:`gait_figures` and whether both feet alternate within :data:`ALTERNATION`."""
    out = gait_figures(layout, frames, sole, fps, toes)
    lo, hi = ALTERNATION
    out["alternates"] = all(lo <= x <= hi for x in out["liftoffs_per_s"])
    return out


def reference_rollouts(store: ArtifactStore, ref: str, speeds: list[float], seconds: float):  # type: ignore[no-untyped-def]
    """The free-running reference of command ``ref`` under each held forward command:
    ``(env, {start: (n, T, D) raw frames after the settling time})`` for the starts
    ``robot_standing`` and ``data_mean`` (see the module docstring)."""
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.config import Randomization, TaskConfig
    from gmpctl.locomotion.env import LocomotionEnv
    from gmpctl.locomotion.reference import reference_from_artifact

    art = store.resolve(ref, "command")
    n = len(speeds)
    reference = reference_from_artifact(store, art, n)
    profile = load_robot_profile(str(reference.layout.profile or "unitree_g1"))
    task = TaskConfig(randomization=Randomization.off(), start_from_motion=0.0)
    env = LocomotionEnv(profile, task, num_envs=n, seed=0, reference=reference, nthread=1)
    fps = float(reference.layout.fps)
    cmd = torch.zeros(n, 3)
    cmd[:, 0] = torch.tensor(speeds)
    rollouts = {}
    standing = env.features()
    for label, state in (("robot_standing", standing), ("data_mean", None)):
        if state is None:
            reference.state[:] = 0.0
        else:
            reference.anchor(torch.arange(n), state)
        frames = []
        with torch.no_grad():
            for _ in range(round(seconds * fps)):
                reference.advance(cmd)
                frames.append(reference.raw().clone())
        rollouts[label] = torch.stack(frames[round(SETTLE_S * fps) :], dim=1)  # (n, T, D)
    return env, art, rollouts


def command_gait(store: ArtifactStore, ref: str, speeds: list[float], seconds: float) -> dict:
    """The figures of every start and speed (see the module docstring)."""
    env, art, rollouts = reference_rollouts(store, ref, speeds, seconds)
    layout, fps = env.reference.layout, float(env.reference.layout.fps)
    out: dict = {"command": art.ref, "seconds": seconds, "starts": {}}
    for label, shown in rollouts.items():
        out["starts"][label] = {
            f"{v:g}": _gait(layout, shown[i], env.sole, fps, env.toe_key)
            for i, v in enumerate(speeds)
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--speeds", default="0.3,0.5,0.75,1.0,1.5")
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    try:
        speeds = [float(s) for s in args.speeds.split(",")]
    except ValueError:
        parser.error(f"--speeds {args.speeds!r}: expected comma-separated numbers in m/s")
    print(json.dumps(command_gait(ArtifactStore(args.store), args.ref, speeds, args.seconds)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
