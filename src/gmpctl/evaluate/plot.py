"""The eval stage's figure: per-feature distributions of the evaluated motion against the
reference (kernel density estimates of a few joint angles and keypoint heights)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core.heading import rotate_into_heading
from gmpctl.core.motion import Motion

FloatArray = npt.NDArray[np.float64]


# --------------------------------------------------------------------------- plot


_JOINT_TOKENS = ("knee", "hip_pitch", "shoulder_pitch", "elbow")


def _pick(names: Sequence[str], token: str) -> str | None:
    hits = [n for n in names if token in n]
    left = [n for n in hits if n.startswith("left")]
    return next(iter(left or hits), None)


def _heading_local(motion: Motion, index: int) -> FloatArray:
    rel = motion.keypoint_pos[:, index] - motion.base_pos
    local: FloatArray = rotate_into_heading(rel, motion.base_quat)
    return local


def _panel_specs(motion: Motion) -> list[tuple[str, str, int, str]]:
    """(title, source, index, unit) of each panel: joints, then two keypoint coordinates."""
    joints = [j for j in (_pick(motion.joint_names, t) for t in _JOINT_TOKENS) if j]
    joints = joints or list(motion.joint_names[:4])
    specs = [(j, "joint", motion.joint_names.index(j), "rad") for j in joints]
    kp = list(motion.keypoint_names)
    foot = next((f for f in motion.foot_names if f in kp), None) or _pick(kp, "foot")
    if foot:
        specs.append((f"{foot} height (world z)", "height", kp.index(foot), "m"))
    hand = _pick(kp, "hand") or _pick(kp, "wrist")
    if hand:
        specs.append((f"{hand} x (heading frame, from base)", "local_x", kp.index(hand), "m"))
    return specs


def _values(motions: Sequence[Motion], source: str, index: int) -> FloatArray:
    parts = []
    for m in motions:
        if source == "joint":
            parts.append(m.joint_pos[:, index])
        elif source == "height":
            parts.append(m.keypoint_pos[:, index, 2])
        else:
            parts.append(_heading_local(m, index)[:, 0])
    return np.concatenate(parts)


def gaussian_kde(values: FloatArray, grid: FloatArray, min_bandwidth: float) -> FloatArray:
    """Gaussian KDE (Scott's bandwidth, at least ``min_bandwidth``) of ``values`` on ``grid``."""
    sample = values[:: max(1, values.size // 4000)]
    bandwidth = max(float(sample.std()) * sample.size ** (-1 / 5), min_bandwidth)
    z = (grid[:, None] - sample[None, :]) / bandwidth
    density: FloatArray = np.exp(-0.5 * z**2).sum(axis=1) / (
        sample.size * bandwidth * np.sqrt(2 * np.pi)
    )
    return density


def _draw_panel(ax: Any, title: str, unit: str, ev: FloatArray, ref: FloatArray) -> None:
    edges = np.histogram_bin_edges(np.concatenate([ev, ref]), bins=40)
    grid = np.linspace(edges[0], edges[-1], 200)
    width = float(edges[1] - edges[0])
    for values, label, color in ((ref, "reference", "tab:blue"), (ev, "evaluated", "tab:orange")):
        ax.hist(values, bins=edges, density=True, alpha=0.35, color=color, label=label)
        ax.plot(grid, gaussian_kde(values, grid, width / 2), color=color, linewidth=1.5)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(unit)
    ax.set_yticks([])


def plot_distributions(
    path: Path, evaluated: Sequence[Motion], reference: Sequence[Motion], title: str
) -> None:
    """Histograms and KDEs of evaluated vs reference joint angles and keypoint coordinates."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    specs = _panel_specs(evaluated[0])
    cols = 3
    rows = max(1, -(-len(specs) // cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (name, source, index, unit) in zip(axes, specs, strict=False):
        ev, ref = _values(evaluated, source, index), _values(reference, source, index)
        _draw_panel(ax, name, unit, ev, ref)
    for ax in axes[len(specs) :]:
        ax.set_axis_off()
    if specs:
        axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=100)
