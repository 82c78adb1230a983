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
3. ``--spread K``: K more deterministic rollouts, each from other start noise (the
   default pose's joint noise and heading): the share of them meeting each criterion and
   min / median / max of the bar's figures, to tell a met criterion from a lucky one.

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
from gmpctl.locomotion.gait import reference_gait, toe_keys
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


def _feet(  # type: ignore[no-untyped-def]
    r, layout: FeatureLayout, soles: list[float], lo: int, hi: int, fps: float, toes=None
) -> dict:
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
        gait = reference_gait(layout, raw, idx, torch.tensor(soles), toes)
        contact, height = (x.numpy() for x in gait)
        for f, name in enumerate(m.foot_names):
            count, _, _ = _swings(contact[:, f], height[:, f])
            feet[name]["reference_liftoffs_per_s"] = round(count / seconds, 2)
            feet[name]["reference_contact_share"] = round(float(contact[:, f].mean()), 2)
    return feet


def _figures(r, items: list, frames: int, fps: float) -> dict:  # type: ignore[no-untyped-def]
    """One rollout's figures: per segment (last 3 s) forward speed and yaw rate (and the
    reference's), the feet at 1.0 and 0.5 m/s, whether it fell."""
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
            # the segment's final second: at rest after a stop? (the 3 s mean of the stop
            # segment holds the deceleration from 1.0 m/s as well)
            "vx_mean_last_1s": round(float(vx[max(lo, hi - round(fps)) : hi].mean()), 3),
        }
        if r.reference is not None:  # what the GMP reference did, and how far the robot was
            ref = r.reference[lo:hi]
            seg["reference_vx_mean"] = round(float(ref[:, vx_i].mean()), 3)
            gap = np.linalg.norm(m.joint_pos[lo:hi] - ref[:, s["q"]], axis=1)
            seg["joint_distance_to_reference_rad"] = round(float(gap.mean()), 3)
        segments.append(seg)
    profile = load_robot_profile(m.metadata.get("profile", "unitree_g1"))
    soles = [f.sole_height for f in (profile.feet.left, profile.feet.right)]
    toes = toe_keys(layout.keypoint_names, profile.feet)  # the reference's toes, as training's
    return {
        "fell": r.fell,
        "seconds": round(n / fps, 2),
        "segments": segments,
        "feet_at_1_0": _feet(r, layout, soles, round(7 * fps), min(round(12 * fps), n), fps, toes),
        "feet_at_0_5": _feet(r, layout, soles, round(2 * fps), min(round(7 * fps), n), fps, toes),
    }


def _criteria(fig: dict) -> dict[str, bool]:
    """The bar's criteria met by one deterministic rollout's figures."""

    def seg(i: int) -> dict:
        return fig["segments"][i] if i < len(fig["segments"]) else {}

    feet = fig["feet_at_1_0"]
    return {
        "no_fall": not fig["fell"],
        "vx_0_5": abs(seg(1).get("vx_mean", 9) - 0.5) <= 0.1,
        "vx_1_0": abs(seg(2).get("vx_mean", 9) - 1.0) <= 0.1,
        "yaw_0_3": abs(seg(3).get("yaw_rate_mean", 9) - 0.3) <= 0.1,
        "stops": abs(seg(4).get("vx_mean", 9)) <= 0.1,
        "alternates": all(0.8 <= v["liftoffs_per_s"] <= 2.5 for v in feet.values()),
        "swing_3cm": all((v["swing_apex_median_m"] or 0) >= 0.03 for v in feet.values()),
    }


def _spread(figs: list[dict]) -> dict:
    """Over several deterministic rollouts (other start noise): the share of them meeting
    each criterion, and min / median / max of the bar's figures."""
    crit = [_criteria(f) for f in figs]
    share = {k: round(sum(c[k] for c in crit) / len(crit), 2) for k in crit[0]}

    def stats(values: list[float]) -> list[float]:
        return [round(float(q), 3) for q in np.quantile(values, [0.0, 0.5, 1.0])] if values else []

    def seg(key: str, i: int) -> list[float]:
        return stats([f["segments"][i][key] for f in figs if key in f["segments"][i]])

    lift = {
        foot: stats([f["feet_at_1_0"][foot]["liftoffs_per_s"] for f in figs])
        for foot in figs[0]["feet_at_1_0"]
    }
    return {
        "rollouts": len(figs),
        "criteria_share": share,
        "walks_share": round(sum(all(c.values()) for c in crit) / len(crit), 2),
        "vx_at_0_5": seg("vx_mean", 1),
        "vx_at_1_0": seg("vx_mean", 2),
        "yaw_under_0_3": seg("yaw_rate_mean", 3),
        "vx_at_stop": seg("vx_mean", 4),
        "liftoffs_per_s_at_1_0": lift,
    }


def check(store: ArtifactStore, ref: str, robust: int, seed: int = 0, spread: int = 0) -> dict:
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
    fig = _figures(rec[0], items, frames, fps)
    out.update(fig)
    ok = _criteria(fig)
    if robust:
        many = roll_out(
            store, art, np.repeat(commands[None], robust, 0), seed=seed, randomized=True
        )
        falls = sum(x.fell for x in many) + (robust - len(many))
        out["robust"] = {"rollouts": robust, "falls": int(falls)}
        ok["robust_no_fall"] = falls == 0
    if spread:  # the same deterministic rollout from other start noise: is the bar luck?
        more = roll_out(store, art, np.repeat(commands[None], spread, 0), seed=seed + 1)
        figs = [_figures(x, items, frames, fps) for x in more]
        out["spread"] = _spread(figs) | {"lost": spread - len(figs)}
    out["criteria"] = ok
    out["walks"] = all(ok.values())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref")
    parser.add_argument("--store", type=Path, default=Path("artifacts"))
    parser.add_argument("--robust", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--spread", type=int, default=0, help="also N more deterministic rollouts (start noise)"
    )
    args = parser.parse_args()
    store = ArtifactStore(args.store)
    print(json.dumps(check(store, args.ref, args.robust, args.seed, args.spread)))


if __name__ == "__main__":
    from gmpctl.core.errors import run_script

    run_script(main)
