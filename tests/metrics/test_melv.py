"""MELV: perfect tracking, known errors, episodes, not-applicable cases."""

from __future__ import annotations

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.heading import quat_rotate, yaw_quat
from gmpctl.core.motion import Motion
from gmpctl.metrics.melv import episode_melvs, frame_rewards, melv


def walking(
    command: np.ndarray | None, error: np.ndarray | None = None, yaw0: float = 0.3
) -> Motion:
    """A turning base whose heading-frame velocity is ``command[:, :2] + error``."""
    frames = 40 if command is None else command.shape[0]
    yaw = yaw0 + np.linspace(0.0, 2.0, frames)
    quat = yaw_quat(yaw)
    local = np.zeros((frames, 3))
    if command is not None:
        local[:, :2] = command[:, :2]
    if error is not None:
        local[:, :2] += error
    return Motion(
        fps=50.0,
        joint_names=("j0",),
        keypoint_names=("k0",),
        foot_names=("f0",),
        base_pos=np.zeros((frames, 3)),
        base_quat=quat,
        joint_pos=np.zeros((frames, 1)),
        base_lin_vel=quat_rotate(quat, local),
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=np.zeros((frames, 1, 3)),
        foot_contact=np.zeros((frames, 1), dtype=bool),
        command=command,
    )


def forward(speed: float, frames: int = 40) -> np.ndarray:
    return np.tile([speed, 0.0, 0.3], (frames, 1))


@pytest.mark.parametrize("weight", [3.0, 1.0, 0.5])
def test_perfect_tracking_scores_exactly_the_weight(weight: float) -> None:
    cmd = np.column_stack([np.linspace(0, 1.5, 40), np.linspace(-0.2, 0.2, 40), np.zeros(40)])
    assert melv(walking(cmd), weight) == weight
    assert melv([walking(cmd), walking(forward(1.0, 25))], weight) == weight


def test_default_weight_is_three() -> None:
    assert melv(walking(forward(1.0))) == 3.0


def test_constant_error_gives_the_kernel_value() -> None:
    error = np.tile([0.3, -0.4], (40, 1))  # |error| = 0.5 m/s
    assert melv(walking(forward(1.0), error)) == pytest.approx(3.0 * np.exp(-1.0), rel=1e-12)


def test_is_the_mean_of_episode_means_not_of_frames() -> None:
    perfect = walking(forward(1.0, 10))
    off = walking(forward(1.0, 90), np.tile([0.5, 0.0], (90, 1)))
    expected = (3.0 + 3.0 * np.exp(-1.0)) / 2
    assert melv([perfect, off]) == pytest.approx(expected, rel=1e-12)
    values = episode_melvs([perfect, off])
    assert values is not None and values.shape == (2,)


def test_episode_ids_split_one_motion() -> None:
    error = np.zeros((40, 2))
    error[30:] = [0.5, 0.0]
    motion = walking(forward(1.0), error)
    ids = np.array([0] * 30 + [1] * 10)
    values = episode_melvs(motion, episode_ids=ids)
    assert values is not None
    np.testing.assert_allclose(values, [3.0, 3.0 * np.exp(-1.0)], rtol=1e-12)
    assert melv(motion, episode_ids=ids) == pytest.approx(values.mean(), rel=1e-12)
    with pytest.raises(InputError):
        melv(motion, episode_ids=np.zeros(39, dtype=int))
    with pytest.raises(InputError):
        melv(motion, episode_ids=np.zeros(40))  # float ids


def test_heading_frame_makes_it_yaw_invariant() -> None:
    error = np.tile([0.2, 0.1], (40, 1))
    a, b = walking(forward(1.0), error, yaw0=0.0), walking(forward(1.0), error, yaw0=2.5)
    assert melv(a) == pytest.approx(melv(b), rel=1e-12)


def test_without_command_it_is_not_applicable() -> None:
    assert melv(walking(None)) is None
    assert melv([walking(None), walking(None)]) is None
    assert episode_melvs(walking(None), episode_ids=np.zeros(40, dtype=int)) is None


def test_mixed_commanded_and_uncommanded_episodes_raise() -> None:
    with pytest.raises(InputError, match="episode 1 has no command"):
        melv([walking(forward(1.0)), walking(None)])


def test_bad_arguments_raise_input_error() -> None:
    with pytest.raises(InputError):
        melv([])
    with pytest.raises(InputError):
        melv([walking(forward(1.0))], episode_ids=np.zeros(40, dtype=int))
    with pytest.raises(InputError):
        melv(walking(forward(1.0)), float("nan"))
    with pytest.raises(InputError):
        frame_rewards(walking(None))
