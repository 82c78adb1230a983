"""Commanded against generated base velocity over a schedule, as numbers and a PNG."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gmpctl.command.encoder import CommandEncoder, follow
from gmpctl.command.env import VelocityIndex
from gmpctl.core.commands import DEMO_SCHEDULE, DEMO_SECONDS, schedule_frames
from gmpctl.prior import Prior

Schedule = Sequence[tuple[float, tuple[float, float, float]]]

#: Rollouts averaged in the trace (from different training start frames).
TRACE_ROLLOUTS = 8


@dataclass(frozen=True)
class Trace:
    """Commanded ``(T, 3)`` and generated ``(R, T, 3)`` velocities over a schedule."""

    fps: float
    schedule: tuple[tuple[float, tuple[float, float, float]], ...]
    command: np.ndarray
    achieved: np.ndarray

    @property
    def time(self) -> np.ndarray:
        """``(T,)`` seconds."""
        return np.arange(self.command.shape[0]) / self.fps

    def smoothed(self, window_s: float = 1.0) -> np.ndarray:
        """``(R, T, 3)`` centred moving average of the achieved velocity (edges padded)."""
        w = max(1, round(window_s * self.fps))
        kernel = np.ones(w) / w
        pad = np.pad(self.achieved, ((0, 0), (w // 2, w - 1 - w // 2), (0, 0)), mode="edge")
        return np.apply_along_axis(lambda r: np.convolve(r, kernel, mode="valid"), 1, pad)

    def summary(self) -> list[dict[str, Any]]:
        """Per schedule segment (first second skipped): command and mean achieved velocity."""
        out = []
        ends = [t for t, _ in self.schedule[1:]] + [self.command.shape[0] / self.fps]
        for (start, command), end in zip(self.schedule, ends, strict=True):
            lo, hi = round((start + 1.0) * self.fps), round(end * self.fps)
            seg = self.achieved[:, lo:hi] if hi > lo else self.achieved[:, :0]
            out.append(
                {
                    "from_s": start,
                    "to_s": end,
                    "command": list(command),
                    "achieved_mean": [float(v) for v in seg.mean(axis=(0, 1))]
                    if seg.size
                    else None,
                }
            )
        return out


def schedule_trace(
    prior: Prior,
    encoder: CommandEncoder,
    seed: int,
    schedule: Schedule = DEMO_SCHEDULE,
    seconds: float = DEMO_SECONDS,
    rollouts: int = TRACE_ROLLOUTS,
) -> Trace:
    """Generate ``rollouts`` motions following ``schedule`` and record their velocity."""
    fps = prior.layout.fps
    frames = round(seconds * fps)
    cmd = schedule_frames(schedule, frames, fps)
    gen = torch.Generator().manual_seed(seed + 3)
    pick = torch.randint(0, prior.start_pool.shape[0], (rollouts,), generator=gen)
    start = torch.from_numpy(prior.start_pool[pick.numpy()]).float()
    feats = follow(prior.model, encoder, prior.mean, prior.std, start, cmd).double().cpu().numpy()
    vel = VelocityIndex.of(prior.layout)
    achieved = feats[..., [vel.vx, vel.vy, vel.yaw]]
    return Trace(fps, tuple(schedule), cmd.double().numpy(), achieved)


def tracking_plot(trace: Trace, path: Path, *, title: str = "") -> None:
    """Three panels (vx, vy, yaw rate): command, each rollout's 1 s average, their mean."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    smooth = trace.smoothed()
    t = trace.time
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    labels = ("forward vx (m/s)", "lateral vy (m/s)", "yaw rate (rad/s)")
    for i, (ax, lab) in enumerate(zip(axes, labels, strict=True)):
        ax.plot(t, trace.achieved[:, :, i].mean(axis=0), color="0.75", lw=0.8, label="per frame")
        for r in range(smooth.shape[0]):
            ax.plot(t, smooth[r, :, i], color="tab:blue", alpha=0.25, lw=0.8)
        ax.plot(
            t, smooth[:, :, i].mean(axis=0), color="tab:blue", lw=2, label="generated (1 s avg)"
        )
        ax.plot(t, trace.command[:, i], color="tab:red", lw=2, ls="--", label="command")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(
        title
        or "commanded vs generated base velocity"
        f" ({smooth.shape[0]} rollouts, thin: each rollout's 1 s average)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
