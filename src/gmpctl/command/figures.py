"""The tracking and naturalness figures of a command encoder.

Tracking: rollouts from random training frames follow one constant command for
``settle_s + seconds``; after the settling time, the achieved heading-frame base velocity
``(vx, vy, yaw rate)`` is compared with the command in three ways:

* ``mae``: the mean absolute error of the stride-level velocity, a centred
  ``average_window_s`` moving average (the pelvis velocity swings within each stride,
  by about 0.1 m/s in the human data and about 0.5 m/s in the retargeted data, so a
  command is a stride-level quantity); **the target figure**;
* ``mae_frame``: the same per frame, without averaging;
* ``mean_error``: ``|mean over the window - command|`` per rollout, averaged.

Naturalness: JFID (against the prior's training clips) of the command-following rollouts
at the paper's speeds, next to the JFID of the unconditioned prior's rollouts of the same
length from the same start frames; the target is a ratio <= 1.5.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.command.encoder import CommandEncoder, follow
from gmpctl.command.env import VelocityIndex
from gmpctl.core.commands import COMPONENTS
from gmpctl.core.motion import Motion
from gmpctl.prior import Prior, generate, jfid, to_motions

Command = tuple[float, float, float]

#: The issue's tracking protocol: which component each test command is scored on.
TRACKING_TESTS: tuple[tuple[str, Command], ...] = (
    ("vx", (0.0, 0.0, 0.0)),
    ("vx", (0.5, 0.0, 0.0)),
    ("vx", (1.0, 0.0, 0.0)),
    ("vx", (1.5, 0.0, 0.0)),
    ("yaw", (1.0, 0.0, -0.3)),
    ("yaw", (1.0, 0.0, 0.3)),
    ("vy", (0.5, -0.3, 0.0)),
    ("vy", (0.5, 0.3, 0.0)),
)

#: Forward speeds of the paper's naturalness protocol, m/s.
NATURALNESS_SPEEDS = (0.5, 1.0, 1.5)


class TrackingConfig(BaseModel):
    """How the tracking figures are measured (recorded)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    rollouts: int = Field(default=32, ge=1, description="Rollouts per test command.")
    seconds: float = Field(default=10.0, gt=0, description="Scored time per rollout, s.")
    settle_s: float = Field(default=1.0, ge=0, description="Unscored settling time, s.")
    average_window_s: float = Field(
        default=1.0, gt=0, description="Window of the stride-level moving average, s."
    )
    noise: float = Field(
        default=0.0, ge=0, description="Latent noise std added at generation (0: deterministic)."
    )
    naturalness_rollouts: int = Field(
        default=32,
        ge=1,
        description="Start frames per speed of the naturalness figure (the presets: 128; at "
        "32 its JFID ratio to real motion moved by up to 0.6 between seeds).",
    )


def label(command: Command) -> str:
    """``vx=1.0,vy=0.0,yaw=0.3``."""
    return ",".join(f"{n}={v:g}" for n, v in zip(COMPONENTS, command, strict=True))


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 1 (valid part only)."""
    kernel = np.ones(window) / window
    return np.apply_along_axis(lambda r: np.convolve(r, kernel, mode="valid"), 1, x)


def _starts(prior: Prior, n: int, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    pick = torch.randint(0, prior.start_pool.shape[0], (n,), generator=gen)
    return torch.from_numpy(prior.start_pool[pick.numpy()]).float()


def commanded_rollouts(
    prior: Prior,
    encoder: CommandEncoder,
    commands: Sequence[Command],
    n: int,
    frames: int,
    seed: int,
    noise: float,
) -> np.ndarray:
    """``(len(commands), n, frames, D)`` raw features, each group following one constant
    command from the same ``n`` start frames; all groups run as one batch."""
    start = _starts(prior, n, seed).repeat(len(commands), 1)
    cmd = torch.tensor(commands, dtype=torch.float32).repeat_interleave(n, dim=0)
    gen = torch.Generator().manual_seed(seed + 5)
    out = follow(
        prior.model,
        encoder,
        prior.mean,
        prior.std,
        start,
        cmd[:, None].expand(-1, frames, -1),
        noise=noise,
        generator=gen,
    )
    return out.double().cpu().numpy().reshape(len(commands), n, frames, -1)


def tracking(
    prior: Prior,
    encoder: CommandEncoder,
    config: TrackingConfig,
    seed: int,
    tests: Sequence[tuple[str, Command]] = TRACKING_TESTS,
) -> dict[str, Any]:
    """Tracking errors per test command (see the module docstring)."""
    fps = prior.layout.fps
    settle, scored = round(config.settle_s * fps), round(config.seconds * fps)
    window = max(1, round(config.average_window_s * fps))
    index = VelocityIndex.of(prior.layout)
    groups = commanded_rollouts(
        prior, encoder, [c for _, c in tests], config.rollouts, settle + scored, seed, config.noise
    )
    out: dict[str, Any] = {}
    for (component, command), feats in zip(tests, groups, strict=True):
        c = COMPONENTS.index(component)
        v = feats[:, settle:, [index.vx, index.vy, index.yaw][c]]
        target = command[c]
        finite = np.isfinite(v).all(axis=1)
        v = v[finite]
        smooth = moving_average(v, min(window, v.shape[1])) if len(v) else v
        out[label(command)] = {
            "component": component,
            "command": list(command),
            "mae": float(np.abs(smooth - target).mean()) if len(v) else None,
            "mae_frame": float(np.abs(v - target).mean()) if len(v) else None,
            "mean_error": float(np.abs(v.mean(axis=1) - target).mean()) if len(v) else None,
            "achieved_mean": float(v.mean()) if len(v) else None,
            "achieved_std_between_rollouts": float(v.mean(axis=1).std()) if len(v) else None,
            "finite_rollouts": int(finite.sum()),
        }
    return out


def targets_met(result: dict[str, Any], vx_max: float = 0.10, yaw_max: float = 0.10) -> bool:
    """Whether every vx test's and every yaw test's ``mae`` meets its target."""
    limits = {"vx": vx_max, "yaw": yaw_max}
    return all(
        r["mae"] is not None and r["mae"] <= limits[r["component"]]
        for r in result.values()
        if r["component"] in limits
    )


def naturalness(
    prior: Prior,
    encoder: CommandEncoder,
    train: Sequence[Motion],
    config: TrackingConfig,
    seed: int,
) -> dict[str, Any]:
    """JFID of command-following rollouts at the paper's speeds against the training
    clips, and of unconditioned prior rollouts of the same length from the same starts.
    As the tracking figures, the frames after ``config.settle_s`` are scored: the rollouts
    start from random training frames (a run, a turn), and their first second is the
    transition to the command, not motion that follows it (also reported, with the
    settling frames, as ``JFID_command_per_speed_with_settle``)."""
    fps = prior.layout.fps
    settle = round(config.settle_s * fps)
    frames = settle + round(config.seconds * fps)
    per_speed: dict[str, float | None] = {}
    with_settle: dict[str, float | None] = {}
    followed: list[Motion] = []
    commands = [(speed, 0.0, 0.0) for speed in NATURALNESS_SPEEDS]
    n = config.naturalness_rollouts
    groups = commanded_rollouts(prior, encoder, commands, n, frames, seed, config.noise)
    for speed, feats in zip(NATURALNESS_SPEEDS, groups, strict=True):
        motions = to_motions(feats[:, settle:], prior.layout)
        followed += motions
        per_speed[f"{speed:g}"] = jfid(motions, train) if motions else None
        whole = to_motions(feats, prior.layout)
        with_settle[f"{speed:g}"] = jfid(whole, train) if whole else None
    start = _starts(prior, n * len(NATURALNESS_SPEEDS), seed)
    gen = torch.Generator().manual_seed(seed + 1)
    free = generate(prior.model, prior.mean, prior.std, start, frames, generator=gen)
    free_motions = to_motions(free[:, settle:].double().cpu().numpy(), prior.layout)
    jfid_cmd = jfid(followed, train) if followed else None
    jfid_free = jfid(free_motions, train) if free_motions else None
    ratio = jfid_cmd / jfid_free if jfid_cmd is not None and jfid_free else None
    return {
        "JFID_command": jfid_cmd,
        "JFID_command_per_speed": per_speed,
        "JFID_command_per_speed_with_settle": with_settle,
        "JFID_prior": jfid_free,
        "ratio_command_to_prior": ratio,
        "JFID_real_at_speed": real_at_speed(train, config.average_window_s),
        "seconds": config.seconds,
        "settle_s": config.settle_s,
        "rollouts": n,
        "reference": "training clips of the prior",
        "note": "JFID_real_at_speed: the training frames whose stride-level forward speed is "
        f"within {SPEED_BAND} m/s of each speed (and |yaw rate| < {YAW_BAND} rad/s), against "
        "all training clips: the JFID real motion at one speed gets",
    }


#: Half-width of the speed band (m/s) and the yaw-rate bound (rad/s) of real frames
#: counted as walking at a speed.
SPEED_BAND = 0.2
YAW_BAND = 0.3


def real_at_speed(train: Sequence[Motion], window_s: float) -> dict[str, float | None]:
    """JFID of the training frames walking at each paper speed (their stride-level
    velocity, :func:`~gmpctl.core.features.stride_velocity` over a ``window_s`` window)
    against all of them."""
    from gmpctl.core.features import FeatureLayout, motion_to_features, stride_velocity
    from gmpctl.metrics.features import joint_features
    from gmpctl.metrics.fid import MIN_FRAMES, frechet_distance

    layout = FeatureLayout.of(train[0])
    q, vel = [], []
    for motion in train:
        q.append(joint_features(motion))
        vel.append(stride_velocity(motion_to_features(motion), layout, window_s / 2))
    allq, v = np.concatenate(q), np.concatenate(vel)
    out: dict[str, float | None] = {}
    for target in NATURALNESS_SPEEDS:
        pick = (np.abs(v[:, 0] - target) < SPEED_BAND) & (np.abs(v[:, 2]) < YAW_BAND)
        enough = pick.sum() >= max(MIN_FRAMES, allq.shape[1] + 1)
        out[f"{target:g}"] = frechet_distance(allq[pick], allq) if enough else None
    return out


def speed_response(
    prior: Prior,
    encoder: CommandEncoder,
    speeds: Sequence[float],
    *,
    rollouts: int = 8,
    seconds: float = 4.0,
    settle_s: float = 1.0,
    seed: int = 0,
) -> list[float]:
    """Mean achieved forward speed (after ``settle_s``) under each forward command, from
    the same start frames: a command-following encoder gives clearly different speeds,
    one that ignores the command gives the same speed for all."""
    fps = prior.layout.fps
    settle = round(settle_s * fps)
    frames = settle + round(seconds * fps)
    commands = [(float(v), 0.0, 0.0) for v in speeds]
    groups = commanded_rollouts(prior, encoder, commands, rollouts, frames, seed, 0.0)
    vx = VelocityIndex.of(prior.layout).vx
    return [float(np.nanmean(g[:, settle:, vx])) for g in groups]
