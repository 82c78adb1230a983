"""``gmpctl profiles check``: a skeleton profile against one BVH file, before retargeting.

What it measures (all from the file and the profile; nothing is retargeted):

* **bone lengths** in metres of the mapped segments in the BVH rest pose (offsets times
  ``unit_scale``), and the rest-pose height (head above the lower ankle);
* **axes**: the up axis detected from the rest pose (the BVH axis along head minus ankles)
  and the forward axis (along toe minus ankle, both feet), against ``up_axis`` and
  ``forward_axis`` of the profile;
* **sides**: whether the joints mapped as ``left_*`` lie on the left (up x forward) in the
  rest pose, and over the motion (the quality gates' side shares);
* **proportions**: the quality gates' limb and shoulder-width ratios against standard
  human proportions (:mod:`gmpctl.retarget.gates`);
* optionally a still image of the rest pose, in gmpctl's axes and scaled to the robot's
  leg length, beside the robot's default pose (front and side views).

Any problem makes the check fail (the CLI prints the report and exits 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.robot_profile import RobotProfile
from gmpctl.core.skeleton_profile import SEMANTIC_JOINTS, SkeletonProfile
from gmpctl.retarget.bvh import BvhClip, parse_bvh, to_world
from gmpctl.retarget.gates import flags, mapping_figures

FloatArray = npt.NDArray[np.float64]

#: Segments whose rest-pose lengths are reported, as (name, from, to) semantic joints.
SEGMENTS: tuple[tuple[str, str, str], ...] = (
    ("trunk", "pelvis", "chest"),
    ("neck_head", "chest", "head"),
    *(
        (f"{side}_{name}", f"{side}_{a}", f"{side}_{b}")
        for side in ("left", "right")
        for name, a, b in (
            ("upper_arm", "shoulder", "elbow"),
            ("forearm", "elbow", "wrist"),
            ("thigh", "hip", "knee"),
            ("shank", "knee", "ankle"),
            ("foot", "ankle", "toe"),
        )
    ),
    ("shoulder_width", "left_shoulder", "right_shoulder"),
    ("hip_width", "left_hip", "right_hip"),
)

_AXES = "xyz"


@dataclass
class CheckReport:
    """The figures of one check and its problems (empty: the profile fits the file)."""

    skeleton: str
    bvh: str
    figures: dict[str, Any]
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": not self.problems,
            "skeleton": self.skeleton,
            "bvh": self.bvh,
            **self.figures,
            "problems": self.problems,
        }


def rest_positions(clip: BvhClip) -> FloatArray:
    """(J, 3) joint positions of the BVH rest pose (offsets only), in BVH units and axes."""
    out = np.zeros((clip.n_joints, 3))
    for j in range(clip.n_joints):
        parent = int(clip.parents[j])
        out[j] = np.asarray(clip.offsets[j], dtype=float) + (out[parent] if parent >= 0 else 0.0)
    return out


def _signed_axis(vector: FloatArray, exclude: int | None = None) -> str:
    v = np.array(vector, dtype=float)
    if exclude is not None:
        v[exclude] = 0.0
    i = int(np.argmax(np.abs(v)))
    return ("+" if v[i] >= 0 else "-") + _AXES[i]


def detect_axes(rest: dict[str, FloatArray]) -> tuple[str, str]:
    """(up, forward) BVH axes of a rest pose given as semantic joint -> position."""
    ankles = (rest["left_ankle"] + rest["right_ankle"]) / 2
    up = _signed_axis(rest["head"] - ankles)
    toes = (rest["left_toe"] - rest["left_ankle"]) + (rest["right_toe"] - rest["right_ankle"])
    forward = _signed_axis(toes, exclude=_AXES.index(up[1]))
    return up, forward


def check_profile(
    skeleton: SkeletonProfile, bvh: str | Path, robot: RobotProfile, image: Path | None = None
) -> CheckReport:
    """Check ``skeleton`` against the BVH file ``bvh`` (see the module docstring)."""
    from gmpctl.retarget.preprocess import preprocess_clip

    clip = parse_bvh(bvh)
    index = skeleton.resolve(clip.joint_names, str(bvh))
    raw = rest_positions(clip)
    rest = {name: raw[index[name]] for name in SEMANTIC_JOINTS if name in index}
    problems: list[str] = []
    up, forward = detect_axes(rest)
    if up.lstrip("+") != skeleton.up_axis:
        problems.append(f"up_axis is {skeleton.up_axis!r} but the rest pose stands along {up!r}")
    if forward != _normalised(skeleton.forward_axis):
        problems.append(
            f"forward_axis is {skeleton.forward_axis!r} but the rest pose's feet point {forward!r}"
        )
    world = {
        k: to_world(v, skeleton.up_axis, skeleton.forward_axis, skeleton.unit_scale)
        for k, v in rest.items()
    }
    lengths = {
        name: round(float(np.linalg.norm(world[b] - world[a])), 4)
        for name, a, b in SEGMENTS
        if a in world and b in world
    }
    height = float(world["head"][2] - min(world["left_ankle"][2], world["right_ankle"][2]))
    rest_left = _rest_sides(world)
    for limb, ok in rest_left.items():
        if not ok:
            problems.append(f"in the rest pose the joints mapped as left_{limb} lie on the right")
    human = preprocess_clip(bvh, robot, skeleton).human
    mapping = mapping_figures(human.positions, human.joints)
    problems += flags(mapping)  # the mapping gates (the only figures it holds)
    figures = {
        "bone_lengths_m": lengths,
        "rest_height_m": round(height, 3),
        "axes": {
            "up_detected": up,
            "forward_detected": forward,
            "up_axis": skeleton.up_axis,
            "forward_axis": skeleton.forward_axis,
        },
        "rest_left_on_left": rest_left,
        **mapping,
    }
    if image is not None:
        from gmpctl.retarget.profile_figure import rest_pose_figure

        rest_pose_figure(world, robot, image, title=f"{skeleton.name}: {Path(bvh).name}")
        figures["image"] = str(image)
    return CheckReport(skeleton.name, str(bvh), figures, problems)


def _normalised(axis: str) -> str:
    return axis if axis[0] in "+-" else "+" + axis


def _rest_sides(world: dict[str, FloatArray]) -> dict[str, bool]:
    """Per limb, whether the ``left_`` joint lies at +y (left) of its partner at rest."""
    return {
        joint: bool(world[f"left_{joint}"][1] > world[f"right_{joint}"][1])
        for joint in ("hip", "shoulder", "ankle", "wrist")
    }
