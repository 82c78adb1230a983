"""Make the README's retargeting pictures from a motion artifact in the store.

    python scripts/readme_figures.py [--store artifacts] [--ref motion:unitree_g1]

Writes docs/images/retarget_frames.png (robot frames of a retargeted CMU walk),
docs/images/retarget_joints.png (its leg joint angles and foot contacts over time) and
docs/images/eval_distributions.png (that clip's feature distributions against the other
clips, from `gmpctl eval --holdout`) and, when the store holds a command encoder,
docs/images/command_tracking.png (its commanded against generated base velocity over
the stand / start / speed-up / turn / stop schedule, made by `gmpctl fit-command`).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore
from gmpctl.evaluate.stage import ClipSelection, run_eval
from gmpctl.play.render import render_frames

OUT = Path(__file__).resolve().parents[1] / "docs" / "images"
JOINTS = ("left_hip_pitch_joint", "left_knee_joint", "left_ankle_pitch_joint")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--store", default="artifacts")
    parser.add_argument("--ref", default="motion:unitree_g1")
    parser.add_argument("--clip", default="cmu_daz_07_03")
    args = parser.parse_args()
    art = ArtifactStore(args.store).resolve(args.ref, "motion")
    motion = load_motions(art, [args.clip])[args.clip]
    profile = load_robot_profile(motion.metadata.get("profile", "unitree_g1"))
    OUT.mkdir(parents=True, exist_ok=True)
    frames = list(range(20, min(motion.n_frames, 100), 16))
    iio.imwrite(OUT / "retarget_frames.png", render_frames(motion, profile, frames, width=320))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    for name in JOINTS:
        top.plot(motion.time, motion.joint_pos[:, motion.joint_names.index(name)], label=name)
    top.set_ylabel("angle (rad)")
    top.legend(fontsize=7, loc="upper right")
    for f, foot in enumerate(motion.foot_names):
        bottom.fill_between(motion.time, f, f + 0.8 * motion.foot_contact[:, f], step="mid")
        bottom.text(0.0, f + 0.3, foot, fontsize=7)
    bottom.set_yticks([])
    bottom.set_xlabel("time (s)")
    bottom.set_title("foot contact (from the source)", fontsize=8)
    top.set_title(f"{args.clip} retargeted to {profile.name} ({art.ref})", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "retarget_joints.png", dpi=110)
    selection = ClipSelection(clips=(args.clip,), holdout=True)
    ev, _ = run_eval(ArtifactStore(args.store), args.ref, args.ref, ["fid", "dtw"], selection)
    shutil.copyfile(ev.file("distributions.png"), OUT / "eval_distributions.png")
    print(f"wrote retarget_frames.png, retarget_joints.png, eval_distributions.png in {OUT}")
    print({k: ev.manifest.metrics[k] for k in ("JFID", "KFID", "JDTW", "KDTW")})
    commands = ArtifactStore(args.store).artifacts("command")
    if commands:
        newest = max(commands, key=lambda a: a.manifest.created_at)
        shutil.copyfile(newest.file("tracking.png"), OUT / "command_tracking.png")
        print(f"wrote command_tracking.png from {newest.ref}")


if __name__ == "__main__":
    main()
