"""Quality gates of a retargeted clip: documented thresholds on its quality figures, and
two checks of the skeleton mapping read off the human data itself.

A clip that misses a gate is *flagged* (the retarget table, its JSON and the motion
artifact's manifest list why); ``gmpctl retarget --strict`` exits 2 on any flag and
commits nothing.

Mapping checks (a wrong skeleton profile retargets without an error otherwise: a profile
with the legs swapped gave a mean bone cosine of 0.665 and exit 0):

* **sides**: share of frames in which the joints mapped as ``left_hip`` / ``left_shoulder``
  lie on the human's left of their ``right_`` partners. The human's forward direction is
  read from the feet (toe minus ankle, which points forward whichever side a foot is
  mapped to), so a left/right swap cannot hide itself. On the 10 shipped clips and the 37
  of ``mocap/more`` (walks, jogs, runs) every share is 0.985-1.00; a swap gives about 0.
* **proportions**: each limb segment's length over the leg length (hip-knee-ankle), and
  the shoulder width over the hip width, against standard adult proportions: Drillis and
  Contini's segment lengths as fractions of height (upper arm 0.186, forearm 0.146, thigh
  0.245, shank 0.246, shoulder width 0.259, hip width 0.191; as drawn in D. A. Winter,
  *Biomechanics and Motor Control of Human Movement*, 4th ed., 2009, fig. 4.1). On the
  same 47 clips the limb ratios lie within 10.3% of these (0.90-1.10x); the shoulder
  width, between joint origins and not the skin's, is 0.96-1.29x. Mapping the collar as
  the shoulder gives 0.23x (and an upper arm only 12% longer: the arm hangs down).

``python scripts/mapping_figures.py FILES...`` prints these figures for any BVH files.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Limb segments checked for proportion, as (name, from joint, to joint, fraction of the
#: leg length hip-knee + knee-ankle = 0.491 of height; Drillis and Contini via Winter).
PROPORTIONS: tuple[tuple[str, str, str, float], ...] = (
    ("upper_arm", "shoulder", "elbow", 0.186 / 0.491),
    ("forearm", "elbow", "wrist", 0.146 / 0.491),
    ("thigh", "hip", "knee", 0.245 / 0.491),
    ("shank", "knee", "ankle", 0.246 / 0.491),
)
#: Shoulder width over hip width (0.259 / 0.191 of height; Drillis and Contini via Winter).
SHOULDER_OVER_HIP = 0.259 / 0.191


@dataclass(frozen=True)
class Gate:
    """One threshold on a quality figure (per-foot figures: the worse foot)."""

    figure: str
    limit: float
    upper: bool
    """True: the figure must not exceed ``limit``; False: it must reach it."""
    unit: str
    why: str


#: The documented thresholds (README, "Quality gates"). The mapping checks come first: a
#: wrong mapping is the cause of the other figures' misses, so its flag is named first.
GATES: tuple[Gate, ...] = (
    Gate("side_share_legs", 0.75, False, "", "left and right legs look swapped"),
    Gate("side_share_arms", 0.75, False, "", "left and right arms look swapped"),
    Gate("proportion_error", 0.30, True, "", "a limb's length is far from human proportions"),
    Gate("shoulder_width", 0.6, False, "", "the shoulders are too close: a collar mapped?"),
    Gate("shoulder_width", 1.6, True, "", "the shoulders are too far apart"),
    Gate("foot_skate", 0.005, True, "m/s", "contact feet slide"),
    Gate("float", 0.002, True, "m", "contact feet float above the floor"),
    Gate("penetration", 0.001, True, "m", "feet go through the floor"),
    Gate("joint_limit_violations", 0, True, "", "joints outside their limits"),
    Gate("bone_cosine", 0.95, False, "", "robot segments point away from the human's"),
)


def _unit_xy(v: FloatArray) -> FloatArray:
    xy = v[..., :2]
    return xy / np.maximum(np.linalg.norm(xy, axis=-1, keepdims=True), 1e-9)


def side_shares(positions: FloatArray, joints: tuple[str, ...]) -> dict[str, float]:
    """Share of frames with the ``left_`` hip / shoulder on the human's left (z up);
    ``positions (T, S, 3)`` in the order of ``joints``."""
    col = {name: i for i, name in enumerate(joints)}

    def at(name: str) -> FloatArray:
        return positions[:, col[name]]

    # unnormalised sum: a foot pointing down (a swing toe) adds little to the direction
    forward = _unit_xy((at("left_toe") - at("left_ankle")) + (at("right_toe") - at("right_ankle")))
    left = np.stack((-forward[:, 1], forward[:, 0]), axis=-1)
    out = {}
    for limb, joint in (("legs", "hip"), ("arms", "shoulder")):
        lateral = (at(f"left_{joint}") - at(f"right_{joint}"))[:, :2]
        out[limb] = round(float(((lateral * left).sum(axis=-1) > 0).mean()), 3)
    return out


def proportions(positions: FloatArray, joints: tuple[str, ...]) -> dict[str, float]:
    """Each :data:`PROPORTIONS` segment's median length over the leg length, divided by the
    standard ratio (1.0: human proportions), mean of both sides."""
    col = {name: i for i, name in enumerate(joints)}

    def length(side: str, a: str, b: str) -> float:
        d = positions[:, col[f"{side}_{b}"]] - positions[:, col[f"{side}_{a}"]]
        return float(np.median(np.linalg.norm(d, axis=-1)))

    sides = ("left", "right")
    leg = float(np.mean([length(s, "hip", "knee") + length(s, "knee", "ankle") for s in sides]))
    out = {}
    for name, a, b, ratio in PROPORTIONS:
        mean = float(np.mean([length(s, a, b) for s in sides]))
        out[name] = round(float(mean / max(leg, 1e-9) / ratio), 3)
    return out


def shoulder_width(positions: FloatArray, joints: tuple[str, ...]) -> float:
    """Shoulder width over hip width (medians), divided by the standard ratio."""
    col = {name: i for i, name in enumerate(joints)}

    def width(joint: str) -> float:
        d = positions[:, col[f"left_{joint}"]] - positions[:, col[f"right_{joint}"]]
        return float(np.median(np.linalg.norm(d, axis=-1)))

    return round(width("shoulder") / max(width("hip"), 1e-9) / SHOULDER_OVER_HIP, 3)


def mapping_figures(positions: FloatArray, joints: tuple[str, ...]) -> dict[str, Any]:
    """The mapping checks' figures of one human clip (quality figures)."""
    sides = side_shares(positions, joints)
    props = proportions(positions, joints)
    return {
        "side_share_legs": sides["legs"],
        "side_share_arms": sides["arms"],
        "proportions": props,
        "proportion_error": round(max(abs(v - 1.0) for v in props.values()), 3),
        "shoulder_width": shoulder_width(positions, joints),
    }


def _value(quality: dict[str, Any], figure: str) -> float | None:
    value = quality.get(figure)
    if isinstance(value, dict):
        value = value.get("max")
    return None if value is None else float(value)


def flags(quality: dict[str, Any]) -> list[str]:
    """One message per gate the clip misses (figures it lacks are not judged)."""
    out = []
    for g in GATES:
        value = _value(quality, g.figure)
        if value is None or np.isnan(value):
            continue
        if (value > g.limit) if g.upper else (value < g.limit):
            bound = "<=" if g.upper else ">="
            unit = f" {g.unit}" if g.unit else ""
            out.append(f"{g.figure} {value:.4g}{unit} (expected {bound} {g.limit:g}): {g.why}")
    return out
