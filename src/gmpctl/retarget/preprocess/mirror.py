"""The left-right mirror of a clip, and the preprocessing figures."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.retarget.human import FEET, FloatArray, HumanMotion
from gmpctl.retarget.preprocess.config import _LEFT, _RIGHT, MIRROR_SUFFIX
from gmpctl.retarget.preprocess.contacts import _speeds

# --------------------------------------------------------------------------- mirror


def _swap_side(name: str) -> str:
    if name.startswith(_LEFT):
        return _RIGHT + name[len(_LEFT) :]
    if name.startswith(_RIGHT):
        return _LEFT + name[len(_RIGHT) :]
    return name


def mirror(human: HumanMotion) -> HumanMotion:
    """Left-right mirror: y negated, left_/right_ joints and contact columns swapped.

    Exact and an involution: ``mirror(mirror(h))`` equals ``h`` bit for bit.
    """
    try:
        order = [human.joints.index(_swap_side(n)) for n in human.joints]
    except ValueError:
        raise InputError(
            f"{human.source}: cannot mirror: every left_/right_ joint needs its counterpart "
            f"(joints: {', '.join(human.joints)})"
        ) from None
    positions = human.positions[:, order].copy()
    positions[..., 1] = -positions[..., 1]
    name = human.name
    name = name[: -len(MIRROR_SUFFIX)] if human.mirrored else name + MIRROR_SUFFIX
    return replace(
        human,
        name=name,
        mirrored=not human.mirrored,
        positions=positions,
        contacts=human.contacts[:, ::-1].copy(),
    )


# --------------------------------------------------------------------------- metrics


def source_foot_skate(
    human: HumanMotion, foot_joints: Mapping[str, Sequence[str]] | None = None
) -> FloatArray:
    """(2,) per foot (FEET order) median horizontal speed in m/s while in contact; NaN if never.

    The foot point is the mean of ``foot_joints[side]`` (default: its ankle and toe, those
    present), in the scaled frame, so it compares with the robot's foot skate.
    """
    result = np.full(len(FEET), np.nan)
    for f, side in enumerate(FEET):
        names = foot_joints[side] if foot_joints else (f"{side}_ankle", f"{side}_toe")
        cols = [human.joints.index(n) for n in names if n in human.joints]
        in_contact = human.contacts[:, f]
        if not cols or not in_contact.any():
            continue
        point = human.positions[:, cols, :2].mean(axis=1)
        result[f] = float(np.median(_speeds(point, human.fps)[in_contact]))
    return result
