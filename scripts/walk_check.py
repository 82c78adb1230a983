"""Does a policy walk? The locomotion issue's bar, measured on one policy artifact.

Usage: ``python scripts/walk_check.py policy:REF [--store artifacts] [--robust 32]``.

1. One deterministic rollout without randomisation under the schedule
   ``0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0`` (20 s). Per segment, over its last 3 s: mean
   forward speed (heading frame) and yaw rate against the command; in the 1.0 m/s
   segment (``feet_at_1_0``, the bar's) and the 0.5 m/s one (``feet_at_0_5``): lift-offs
   per second of each foot and the median swing apex (sole height above the floor, m);
   as a diagnostic the same split into steps (swings of at least 0.2 s) and taps;
   and with GMP guidance the same of the reference's feet (its contacts as the gait
   reward reads them); whether it fell. With GMP guidance, per segment also the
   reference's mean forward speed and the robot's mean joint distance (L2, rad) to it.
2. ``--robust N`` rollouts of the same schedule *with* the training's domain
   randomisation, pushes and observation noise: how many fell.

Prints one JSON object with the figures and, per criterion, whether it is met.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from gmpctl.core.commands import parse_schedule, schedule_frames
from gmpctl.core.features import FeatureLayout, motion_to_features
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore
from gmpctl.locomotion.gait import reference_gait
from gmpctl.locomotion.rollout import roll_out

SCHEDULE = "0:0; 2:0.5; 7:1.0; 12:1.0,0,0.3; 17:0"
SECONDS = 20.0
LAST_S = 3.0


#: A swing at least this long (s) counts as a step in the diagnostic split of the
#: lift-offs (``steps_per_s`` / ``taps_per_s``); a G1 step on the retargeted data lasts
#: 0.30-0.46 s (10th-90th percentile, ``scripts/gait_stats.py``).
STEP_S = 0.2


def _swings(contact: np.ndarray, height: np.ndarray) -> tuple[int, list[float], list[int]]:
    """Lift-offs, and per completed swing its apex and its length in frames."""
    lifts = np.flatnonzero(contact[:-1] & ~contact[1:]) + 1
    downs = np.flatnonzero(~contact[:-1] & contact[1:]) + 1
    ends = [int(downs[downs > u][0]) for u in lifts if (downs > u).any()]
    apexes = [float(height[u:e].max()) for u, e in zip(lifts, ends, strict=False)]
    return len(lifts), apexes, [e - int(u) for u, e in zip(lifts, ends, strict=False)]


def _feet(r, layout: FeatureLayout, soles: list[float], lo: int, hi: int, fps: float) -> dict:  # type: ignore[no-untyped-def]
    """Per foot over frames ``lo:hi`` of rollout ``r``: lift-offs per second and the median
    swing apex, and with GMP guidance the same of the reference's feet."""
    m, feet = r.motion, {}
    seconds = max((hi - lo) / fps, 1e-9)
    for f, name in enumerate(m.foot_names):
        k = m.keypoint_names.index(name)
        height = m.keypoint_pos[lo:hi, k, 2] - soles[f]
        count, apexes, lengths = _swings(m.foot_contact[lo:hi, f], height)
        steps = [a for a, n in zip(apexes, lengths, strict=True) if n >= STEP_S * fps]
        feet[name] = {
            "liftoffs_per_s": round(count / seconds, 2),
            "swing_apex_median_m": round(float(np.median(apexes)), 3) if apexes else None,
            # diagnostic: the lift-offs split into steps (swings >= STEP_S) and taps
            "steps_per_s": round(len(steps) / seconds, 2),
            "taps_per_s": round((len(apexes) - len(steps)) / seconds, 2),
            "step_apex_median_m": round(float(np.median(steps)), 3) if steps else None,
        }
    if r.reference is not None:  # the reference's own stepping over the same window
        idx = tuple(layout.keypoint_names.index(name) for name in m.foot_names)
        raw = torch.as_tensor(r.reference[lo:hi], dtype=torch.float32)
        contact, height = (x.numpy() for x in reference_gait(layout, raw, idx, torch.tensor(soles)))
        for f, name in enumerate(m.foot_names):
            count, _, _ = _swings(contact[:, f], height[:, f])
            feet[name]["reference_liftoffs_per_s"] = round(count / seconds, 2)
            feet[name]["reference_contact_share"] = round(float(contact[:, f].mean()), 2)
    return feet


def check(store: ArtifactStore, ref: str, robust: int, seed: int = 0) -> dict:
    art = store.resolve(ref, "policy")
    items = parse_schedule(SCHEDULE)
    fps = 50.0
    frames = round(SECONDS * fps)
    commands = schedule_frames(items, frames, fps).numpy()
    rec = roll_out(store, art, commands[None].astype(np.float64), seed=seed)
    out: dict = {
        "policy": art.ref,
        "schedule": SCHEDULE,
        "env_steps": art.manifest.metrics.get("env_steps"),
    }
    if not rec:
        return {**out, "fell_at_once": True, "walks": False}
    r = rec[0]
    m = r.motion
    layout = FeatureLayout.of(m)
    feats = motion_to_features(m)
    s = layout.slices
    vx_i, _, yaw_i = layout.command_index
    vx, wz = feats[:, vx_i], feats[:, yaw_i]
    n = m.n_frames
    starts = [round(t * fps) for t, _ in items] + [frames]
    segments = []
    for (t0, cmd), end in zip(items, starts[1:], strict=True):
        lo, hi = max(round(t0 * fps), end - round(LAST_S * fps)), min(end, n)
        if hi <= lo:
            segments.append({"start_s": t0, "command": list(cmd), "reached": False})
            continue
        seg = {
            "start_s": t0,
            "command": list(cmd),
            "vx_mean": round(float(vx[lo:hi].mean()), 3),
            "yaw_rate_mean": round(float(wz[lo:hi].mean()), 3),
        }
        if r.reference is not None:  # what the GMP reference did, and how far the robot was
            ref = r.reference[lo:hi]
            seg["reference_vx_mean"] = round(float(ref[:, vx_i].mean()), 3)
            gap = np.linalg.norm(m.joint_pos[lo:hi] - ref[:, s["q"]], axis=1)
            seg["joint_distance_to_reference_rad"] = round(float(gap.mean()), 3)
        segments.append(seg)
    profile = load_robot_profile(m.metadata.get("profile", "unitree_g1"))
    soles = [f.sole_height for f in (profile.feet.left, profile.feet.right)]
    feet = _feet(r, layout, soles, round(7 * fps), min(round(12 * fps), n), fps)
    feet_slow = _feet(r, layout, soles, round(2 * fps), min(round(7 * fps), n), fps)
    out.update(
        {
            "fell": r.fell,
            "seconds": round(n / fps, 2),
            "segments": segments,
            "feet_at_1_0": feet,
            "feet_at_0_5": feet_slow,
        }
    )
    if robust:
        many = roll_out(
            store, art, np.repeat(commands[None], robust, 0), seed=seed, randomized=True
        )
        falls = sum(x.fell for x in many) + (robust - len(many))
        out["robust"] = {"rollouts": robust, "falls": int(falls)}

    def seg(i: int) -> dict:
        return segments[i] if i < len(segments) else {}

    ok = {
        "no_fall": not r.fell,
        "vx_0_5": abs(seg(1).get("vx_mean", 9) - 0.5) <= 0.1,
        "vx_1_0": abs(seg(2).get("vx_mean", 9) - 1.0) <= 0.1,
        "yaw_0_3": abs(seg(3).get("yaw_rate_mean", 9) - 0.3) <= 0.1,
        "stops": abs(seg(4).get("vx_mean", 9)) <= 0.1,
        "alternates": all(0.8 <= v["liftoffs_per_s"] <= 2.5 for v in feet.values()),
        "swing_3cm": all((v["swing_apex_median_m"] or 0) >= 0.03 for v in feet.values()),
    }
    if robust:
        ok["robust_no_fall"] = out["robust"]["falls"] == 0
    out["criteria"] = ok
    out["walks"] = all(ok.values())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--robust", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(json.dumps(check(ArtifactStore(args.store), args.ref, args.robust, args.seed)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
