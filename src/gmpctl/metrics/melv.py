"""MELV: the paper's mean episode linear-velocity tracking reward.

Per episode of ``T`` frames at ``fps`` (``dt = 1 / fps``, length ``T * dt`` seconds)::

    MELV_episode = sum_t w * exp(-4 * ||v_xy(t) - c_xy(t)||^2) * dt / (T * dt)

with ``v_xy`` the base linear velocity expressed in the heading frame (its x, y
components; :func:`gmpctl.core.heading.rotate_into_heading` of the world-frame
``Motion.base_lin_vel``), ``c_xy`` the commanded ``(vx, vy)`` (``Motion.command[:, :2]``)
and ``w`` the linear-velocity reward weight (``lin_vel_weight``, default 3.0). The
``dt`` cancels, so it is computed as ``w * mean_t exp(...)``: an episode that tracks
perfectly scores exactly ``w``. MELV is the unweighted mean over episodes.

Episodes are a list of motions, or one motion with an ``episode_ids (T,)`` array
(frames sharing an id form one episode, in any order). Without a command MELV is not
applicable: the result is ``None``, never a number; a mix of commanded and
uncommanded episodes is an ``InputError``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.heading import rotate_into_heading
from gmpctl.core.motion import Motion

FloatArray = npt.NDArray[np.float64]

#: The paper's default linear-velocity tracking weight.
DEFAULT_LIN_VEL_WEIGHT = 3.0

#: Sharpness of the tracking kernel: ``exp(-4 ||v - c||^2)`` (sigma^2 = 0.25 (m/s)^2).
TRACKING_SHARPNESS = 4.0


def frame_rewards(motion: Motion, lin_vel_weight: float = DEFAULT_LIN_VEL_WEIGHT) -> FloatArray:
    """Per-frame ``w * exp(-4 ||v_xy - c_xy||^2)`` of a commanded motion, ``(T,)``."""
    if motion.command is None:
        raise InputError("MELV: motion has no command; expected Motion.command (T, 3)")
    weight = _check_weight(lin_vel_weight)
    v_xy = rotate_into_heading(motion.base_lin_vel, motion.base_quat)[:, :2]
    error = np.sum((v_xy - motion.command[:, :2]) ** 2, axis=1)
    rewards: FloatArray = weight * np.exp(-TRACKING_SHARPNESS * error)
    return rewards


def _check_weight(lin_vel_weight: float) -> float:
    weight = float(lin_vel_weight)
    if not math.isfinite(weight):
        raise InputError(f"lin_vel_weight: {lin_vel_weight!r}; expected a finite number")
    return weight


def _has_command(episodes: Sequence[Motion]) -> bool:
    flags = [m.command is not None for m in episodes]
    if any(flags) and not all(flags):
        missing = flags.index(False)
        raise InputError(
            f"MELV: episode {missing} has no command but others do; "
            "expected all episodes commanded or none"
        )
    return all(flags)


def _episode_means(rewards: FloatArray, episode_ids: npt.ArrayLike) -> FloatArray:
    ids = np.asarray(episode_ids)
    if ids.shape != rewards.shape or ids.dtype.kind not in "iub":
        raise InputError(
            f"episode_ids: shape {ids.shape}, dtype {ids.dtype}; "
            f"expected integer ids of shape ({rewards.shape[0]},)"
        )
    _, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    means: FloatArray = np.bincount(inverse, weights=rewards) / counts
    return means


def episode_melvs(
    episodes: Motion | Sequence[Motion],
    lin_vel_weight: float = DEFAULT_LIN_VEL_WEIGHT,
    episode_ids: npt.ArrayLike | None = None,
) -> FloatArray | None:
    """MELV of each episode (sorted by id for one motion), or ``None`` without a command."""
    if isinstance(episodes, Motion):
        if episodes.command is None:
            return None
        rewards = frame_rewards(episodes, lin_vel_weight)
        if episode_ids is None:
            return np.array([rewards.mean()])
        return _episode_means(rewards, episode_ids)
    if episode_ids is not None:
        raise InputError("MELV: episode_ids given with a list of motions; expected one Motion")
    if not episodes:
        raise InputError("MELV: no episodes given; expected at least one Motion")
    if not _has_command(episodes):
        return None
    return np.array([frame_rewards(m, lin_vel_weight).mean() for m in episodes])


def melv(
    episodes: Motion | Sequence[Motion],
    lin_vel_weight: float = DEFAULT_LIN_VEL_WEIGHT,
    episode_ids: npt.ArrayLike | None = None,
) -> float | None:
    """Mean over episodes of the per-episode MELV; ``None`` when there is no command."""
    values = episode_melvs(episodes, lin_vel_weight, episode_ids)
    return None if values is None else float(values.mean())
