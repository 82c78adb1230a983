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
  the feet swapped (the other foot first);
* ``touchdown_step_late_K``, ``touchdown_step_random_phase``: the same late steppers under
  the touchdown anchor (``task.anchor = "touchdown"``): their reference is re-anchored to
  the late robot's frame whenever one of its feet lands while the reference's foot on that
  side is off the floor or landed more than ``reanchor_phase_tol`` before
  (:func:`touchdown_late`; ``touchdown_anchors_per_s``: how often, mean over the lags).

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


def _air_time(c: torch.Tensor, dt: float) -> torch.Tensor:
    """``(T, 2)`` time each foot of contacts ``c (T, 2)`` had been off the floor before
    each frame (0 at the first frame)."""
    air, run = torch.zeros(c.shape), torch.zeros(c.shape[1])
    for t in range(1, len(c)):
        run = (run + dt) * ~c[t - 1]
        air[t] = run
    return air


@torch.no_grad()
def touchdown_late(env, art, store, frames, cmd, lags, sigma):  # type: ignore[no-untyped-def]
    """Under the touchdown anchor (``task.anchor = "touchdown"``): per lag ``k``, the gait
    terms of a robot that steps as the reference ``frames (T, D)`` does but ``k`` frames
    late, against a reference that rolls out from ``frames[max lag]`` and is re-anchored to
    the robot's frame whenever a robot foot lands (after at least ``reanchor_min_air`` s in
    the air) while the reference's foot on that side is off the floor or has been down for
    more than ``reanchor_phase_tol``, as training does
    (:func:`gmpctl.locomotion.reference.advance_reference`). Also the anchors per second."""
    from gmpctl.locomotion.reference import reference_from_artifact

    layout, dt = env.reference.layout, env.dt
    feet = tuple(layout.keypoint_names.index(n) for n in ("left_foot", "right_foot"))
    ks = torch.tensor(list(lags))
    gen = reference_from_artifact(store, art, len(ks))
    c, h = gait.reference_gait(layout, frames, feet, env.sole, env.toe_key)
    air = _air_time(c, dt)
    t0, ids = len(ks), torch.arange(len(ks))
    gen.anchor(ids, frames[t0].expand(len(ks), -1))
    cm, fh, anchors = torch.zeros(len(ks)), torch.zeros(len(ks)), torch.zeros(len(ks))
    held = torch.zeros(len(ks), 2)  # the reference's time in contact (s), as training's
    task = env.config
    for t in range(t0, len(frames)):
        rc, rh, rt = c[t - ks], h[t - ks], c[t - ks] & ~c[(t - 1 - ks).clamp(min=0)]
        gc, gh = gait.reference_gait(layout, gen.raw(), feet, env.sole, env.toe_key)
        held = (held + dt) * gc
        cm += gait.contact_match(rc, gc)
        fh += gait.foot_height_kernel(rh, gh, sigma)
        in_phase = gc & (held <= task.reanchor_phase_tol)
        landed = (rt & (air[t - ks] >= task.reanchor_min_air) & ~in_phase).any(dim=1)
        anchors += landed.float()
        held[landed] = 0.0
        gen.anchor(ids[landed], frames[t - ks[landed]])
        gen.advance(cmd.expand(len(ks), -1))
    n = len(frames) - t0
    return {
        int(k): {"contact_match": float(cm[i] / n), "foot_height": float(fh[i] / n)}
        for i, k in enumerate(ks)
    }, float(anchors.mean() / (n * dt))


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
        cmd = torch.tensor([[v, 0.0, 0.0]])
        anchored, per_s = touchdown_late(env, art, store, frames, cmd, lags, sigma)
        rows["touchdown_step_random_phase"] = {
            t: sum(x[t] for x in anchored.values()) / len(anchored) for t in weights
        }
        for k in (5, 10, 25):
            rows[f"touchdown_step_late_{k}"] = anchored[k]
        out[f"{v:g}"] = {
            "lift_offs_per_s": [
                round(float(x), 2) for x in (c_ref[:-1] & ~c_ref[1:]).sum(0) / (n / fps)
            ],
            "contact_share": [round(float(x), 3) for x in c_ref.float().mean(0)],
            "double_support_share": round(float(c_ref.all(1).float().mean()), 3),
            "flight_share": round(float((~c_ref).all(1).float().mean()), 3),
            "touchdown_anchors_per_s": round(per_s, 2),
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
