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

from gmpctl.command.commands import COMPONENTS
from gmpctl.command.encoder import CommandEncoder, follow
from gmpctl.command.env import VelocityIndex
from gmpctl.core.motion import Motion
from gmpctl.prior.figures import Prior, jfid, to_motions
from gmpctl.prior.generate import generate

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

    model_config = ConfigDict(extra="forbid", frozen=True)

    rollouts: int = Field(default=32, ge=1, description="Rollouts per test command.")
    seconds: float = Field(default=10.0, gt=0, description="Scored time per rollout, s.")
    settle_s: float = Field(default=1.0, ge=0, description="Unscored settling time, s.")
    average_window_s: float = Field(
        default=1.0, gt=0, description="Window of the stride-level moving average, s."
    )
    noise: float = Field(
        default=1.0, ge=0, description="Latent noise std of generation (the encoder's)."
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
    command: Command,
    n: int,
    frames: int,
    seed: int,
    noise: float,
) -> np.ndarray:
    """``(n, frames, D)`` raw features following a constant command."""
    start = _starts(prior, n, seed)
    cmd = torch.tensor(command).expand(frames, 3)
    gen = torch.Generator().manual_seed(seed + 5)
    out = follow(
        prior.model, encoder, prior.mean, prior.std, start, cmd, noise=noise, generator=gen
    )
    return out.double().cpu().numpy()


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
    out: dict[str, Any] = {}
    for component, command in tests:
        feats = commanded_rollouts(
            prior, encoder, command, config.rollouts, settle + scored, seed, config.noise
        )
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
    clips, and of unconditioned prior rollouts of the same length from the same starts."""
    fps = prior.layout.fps
    frames = round((config.settle_s + config.seconds) * fps)
    per_speed: dict[str, float | None] = {}
    followed: list[Motion] = []
    for speed in NATURALNESS_SPEEDS:
        feats = commanded_rollouts(
            prior, encoder, (speed, 0.0, 0.0), config.rollouts, frames, seed, config.noise
        )
        motions = to_motions(feats, prior.layout)
        followed += motions
        per_speed[f"{speed:g}"] = jfid(motions, train) if motions else None
    start = _starts(prior, config.rollouts * len(NATURALNESS_SPEEDS), seed)
    gen = torch.Generator().manual_seed(seed + 1)
    free = generate(prior.model, prior.mean, prior.std, start, frames, generator=gen)
    free_motions = to_motions(free.double().cpu().numpy(), prior.layout)
    jfid_cmd = jfid(followed, train) if followed else None
    jfid_free = jfid(free_motions, train) if free_motions else None
    ratio = jfid_cmd / jfid_free if jfid_cmd is not None and jfid_free else None
    return {
        "JFID_command": jfid_cmd,
        "JFID_command_per_speed": per_speed,
        "JFID_prior": jfid_free,
        "ratio_command_to_prior": ratio,
        "seconds": config.settle_s + config.seconds,
        "reference": "training clips of the prior",
    }
