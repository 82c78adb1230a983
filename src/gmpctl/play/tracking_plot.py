"""The paper's velocity-tracking figure from a rollout: commanded vs achieved forward
velocity (heading frame, per step and as a 0.5 s moving average) above the feet's
contact normal forces, against time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gmpctl.core.motion import Motion

#: Moving-average window of the achieved velocity, s.
SMOOTH_S = 0.5


def forward_velocity(motion: Motion) -> np.ndarray:
    """``(T,)`` base velocity along the heading, m/s."""
    from gmpctl.core.features import FeatureLayout, motion_to_features

    layout = FeatureLayout.of(motion)
    return np.asarray(motion_to_features(motion)[:, layout.command_index[0]])


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (shorter at the ends)."""
    if n <= 1:
        return x.copy()
    kernel = np.ones(n)
    return np.convolve(x, kernel, "same") / np.convolve(np.ones_like(x), kernel, "same")


def plot_tracking(motion: Motion, foot_force: np.ndarray, path: Path, title: str = "") -> dict:
    """Write the figure to ``path`` (png); returns the plotted series' summary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if motion.command is None:
        raise ValueError("the motion has no command to plot against")
    t = np.arange(motion.n_frames) / motion.fps
    vx = forward_velocity(motion)
    smooth = moving_average(vx, max(1, round(SMOOTH_S * motion.fps)))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True)
    top.plot(t, motion.command[:, 0], color="black", lw=1.5, label="command")
    top.plot(t, vx, color="tab:blue", lw=0.6, alpha=0.45, label="actual (per step)")
    top.plot(t, smooth, color="tab:blue", lw=1.6, label=f"actual ({SMOOTH_S:g} s average)")
    top.set_ylabel("forward velocity (m/s)")
    top.legend(loc="upper left", fontsize=8)
    top.grid(alpha=0.3)
    names = motion.foot_names
    for i, color in enumerate(("tab:red", "tab:green")):
        label = names[i] if i < len(names) else f"foot {i}"
        bottom.plot(t, foot_force[:, i], color=color, lw=0.8, label=label)
    bottom.set_ylabel("contact normal force (N)")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="upper left", fontsize=8)
    bottom.grid(alpha=0.3)
    if title:
        top.set_title(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    err = np.abs(smooth - motion.command[:, 0])
    return {
        "seconds": round(float(t[-1]) if len(t) else 0.0, 2),
        "vx_mae_smoothed": round(float(err.mean()), 4),
        "peak_foot_force_N": round(float(np.max(foot_force)) if foot_force.size else 0.0, 1),
    }
