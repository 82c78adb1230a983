"""What the gait reward pays a standing robot, against one that steps: the landscape a
policy explores from standing.

Usage: ``python scripts/gait_reward_landscape.py command:REF [--store artifacts]
[--speeds 0.5,1.0] [--seconds 12]``.

The GMP reference of command ``REF`` rolls out on its own under each held forward command
(from the G1's measured standing frame, as ``scripts/command_gait.py`` does). Its feet's
contacts and sole heights are the gait terms' targets
(:func:`gmpctl.locomotion.gait.contact_match`, :func:`~gmpctl.locomotion.gait.foot_height_kernel`
with the robot profile's sigma). Per speed, the mean per-frame value of each term (1 is the
most) for robots whose feet do:

* ``reference``: exactly what the reference's feet do (1 and 1);
* ``stand``: both feet flat on the floor throughout. A foot that taps for one frame at a
  time looks the same to both terms: they read contacts through legged_gym's filter (contact
  now or at the last step), and a tap's sole is a few mm up;
* ``step_late_K``: the reference's own steps, K frames late (a robot that steps as the
  reference does but out of its phase); ``step_random_phase``: the mean over every lag
  within 1.2 s (stepping at a random phase); ``step_mirrored``: the reference's steps with
  the feet swapped (the other foot first).

With them, the reference's own contact share per foot, and the shares of its frames in
double support and with both feet off the floor. The profile weights turn them into
reward per second (``weight * value``); both come from the robot profile (the
``GMPCTL_PROFILES`` variant's, when set), and so does the reference's contact rule: with
``feet.*.toe`` set, a foot whose toe is on the floor is in contact. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion import gait

sys.path.insert(0, str(Path(__file__).resolve().parent))
from command_gait import reference_rollouts

#: Lags (s) up to which stepping out of phase is averaged (a G1 stride lasts 1.0-1.2 s).
MAX_LAG_S = 1.2


def _terms(contact: torch.Tensor, height: torch.Tensor, ref_c, ref_h, sigma: float) -> dict:  # type: ignore[no-untyped-def]
    """Mean per-frame contact_match and foot_height kernel of feet ``(T, 2)``."""
    return {
        "contact_match": float(gait.contact_match(contact, ref_c).mean()),
        "foot_height": float(gait.foot_height_kernel(height, ref_h, sigma).mean()),
    }


def landscape(store: ArtifactStore, ref: str, speeds: list[float], seconds: float) -> dict:
    """The figures of every speed (see the module docstring)."""
    env, art, rollouts = reference_rollouts(store, ref, speeds, seconds)
    layout, fps = env.reference.layout, float(env.reference.layout.fps)
    g = env.profile.rewards.gait
    sigma = float(g.foot_height.sigma or 1.0)
    weights = {"contact_match": g.contact_match.weight, "foot_height": g.foot_height.weight}
    feet = tuple(layout.keypoint_names.index(n) for n in ("left_foot", "right_foot"))
    out: dict = {"command": art.ref, "profile": env.profile.name, "weights": weights}
    lags = range(1, round(MAX_LAG_S * fps))
    for i, v in enumerate(speeds):
        frames = rollouts["robot_standing"][i]
        c, h = gait.reference_gait(layout, frames, feet, env.sole, env.toe_key)
        c_ref, h_ref = c[len(lags) :], h[len(lags) :]  # targets where every lag is defined
        n = len(c_ref)
        late = {
            k: _terms(c[len(lags) - k :][:n], h[len(lags) - k :][:n], c_ref, h_ref, sigma)
            for k in lags
        }
        rows = {
            "reference": _terms(c_ref, h_ref, c_ref, h_ref, sigma),
            "stand": _terms(torch.ones_like(c_ref), torch.zeros_like(h_ref), c_ref, h_ref, sigma),
            "step_random_phase": {t: sum(x[t] for x in late.values()) / len(late) for t in weights},
            "step_mirrored": _terms(c_ref.flip(1), h_ref.flip(1), c_ref, h_ref, sigma),
        }
        for k in (5, 10, 25):
            rows[f"step_late_{k}"] = late[k]
        out[f"{v:g}"] = {
            "lift_offs_per_s": [
                round(float(x), 2) for x in (c_ref[:-1] & ~c_ref[1:]).sum(0) / (n / fps)
            ],
            "contact_share": [round(float(x), 3) for x in c_ref.float().mean(0)],
            "double_support_share": round(float(c_ref.all(1).float().mean()), 3),
            "flight_share": round(float((~c_ref).all(1).float().mean()), 3),
            "values": {r: {t: round(x, 3) for t, x in val.items()} for r, val in rows.items()},
            "reward_per_s": {
                r: round(sum(weights[t] * x for t, x in val.items()), 2) for r, val in rows.items()
            },
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--speeds", default="0.5,1.0")
    parser.add_argument("--seconds", type=float, default=12.0)
    args = parser.parse_args()
    try:
        speeds = [float(s) for s in args.speeds.split(",")]
    except ValueError:
        parser.error(f"--speeds {args.speeds!r}: expected comma-separated numbers in m/s")
    print(json.dumps(landscape(ArtifactStore(args.store), args.ref, speeds, args.seconds)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
