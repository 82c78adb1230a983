"""The velocity-tracking figure: heading-frame forward velocity, smoothing, the png."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.heading import quat_rotate, yaw_quat
from gmpctl.core.motion import Motion
from gmpctl.play.tracking_plot import forward_velocity, moving_average, plot_tracking


def turning_walk(vx: np.ndarray) -> Motion:
    """A base turning through 2 rad while moving at ``vx`` along its heading."""
    n = len(vx)
    quat = yaw_quat(np.linspace(0.3, 2.3, n))
    local = np.column_stack([vx, np.zeros(n), np.zeros(n)])
    return Motion(
        fps=50.0,
        joint_names=("j0",),
        keypoint_names=("k0",),
        foot_names=("left_foot", "right_foot"),
        base_pos=np.zeros((n, 3)),
        base_quat=quat,
        joint_pos=np.zeros((n, 1)),
        base_lin_vel=quat_rotate(quat, local),
        base_ang_vel=np.zeros((n, 3)),
        keypoint_pos=np.zeros((n, 1, 3)),
        foot_contact=np.zeros((n, 2), dtype=bool),
        command=np.column_stack([np.linspace(0, 1.5, n), np.zeros(n), np.zeros(n)]),
    )


def test_forward_velocity_is_along_the_heading() -> None:
    vx = np.linspace(0.0, 1.5, 100)
    np.testing.assert_allclose(forward_velocity(turning_walk(vx)), vx, atol=1e-9)


def test_moving_average_is_centred_and_keeps_the_ends() -> None:
    x = np.array([0.0, 0.0, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(moving_average(x, 3), [0.0, 1.0, 1.0, 1.0, 0.0])
    ramp = np.arange(10.0)
    np.testing.assert_allclose(moving_average(ramp, 5)[2:-2], ramp[2:-2])
    assert moving_average(ramp, 5)[0] == pytest.approx(1.0)  # mean of 0, 1, 2


def test_plot_writes_a_png_and_scores_the_tracking(tmp_path: Path) -> None:
    vx = np.linspace(0.0, 1.5, 200)
    force = np.column_stack([np.full(200, 150.0), np.full(200, 180.0)])
    out = tmp_path / "fig" / "tracking.png"
    summary = plot_tracking(turning_walk(vx + 0.2), force, out, title="t")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["vx_mae_smoothed"] == pytest.approx(0.2, abs=0.01)
    assert summary["peak_foot_force_N"] == 180.0
