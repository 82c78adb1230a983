"""DTW: hand-worked values, an O(nm) reference, dtaidistance's default, windows."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest
from dtaidistance import dtw_ndim

from gmpctl.core.errors import InputError
from gmpctl.metrics import dtw as dtw_module
from gmpctl.metrics.dtw import (
    Window,
    best_window_dtw,
    candidate_windows,
    dtw_distance,
    dtw_distance_numpy,
    window_mean_velocities,
)


def reference_dtw(a: np.ndarray, b: np.ndarray) -> float:
    """Plain O(nm) DTW: sum of Euclidean frame distances along the best path."""
    a, b = np.atleast_2d(a.T).T, np.atleast_2d(b.T).T
    n, m = len(a), len(b)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i, j in itertools.product(range(1, n + 1), range(1, m + 1)):
        cost = float(np.linalg.norm(a[i - 1] - b[j - 1]))
        acc[i, j] = cost + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    return float(acc[n, m])


DtwFn = Callable[..., float]
IMPLEMENTATIONS: list[DtwFn] = [dtw_distance, dtw_distance_numpy]


@pytest.mark.parametrize("dtw", IMPLEMENTATIONS)
def test_hand_worked_one_dimensional(dtw: DtwFn) -> None:
    # |a_i - b_j| = [[0, 2], [1, 1], [2, 0]]; best path (0,0) (1,0) (2,1): 0 + 1 + 0.
    assert dtw(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0])) == 1.0


@pytest.mark.parametrize("dtw", IMPLEMENTATIONS)
def test_hand_worked_multi_dimensional(dtw: DtwFn) -> None:
    a = np.array([[0.0, 0.0]])
    b = np.array([[3.0, 4.0], [6.0, 8.0]])
    assert dtw(a, b) == pytest.approx(15.0)  # 5 + 10
    repeated = np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 4.0]])
    assert dtw(np.array([[0.0, 0.0], [3.0, 4.0]]), repeated) == 0.0
    shifted = np.array([[1.0, 0.0], [1.0, 0.0], [4.0, 4.0]])  # every frame 1 m off
    assert dtw(repeated, shifted) == pytest.approx(3.0)


def test_dtaidistance_default_is_a_different_quantity() -> None:
    a, b = np.array([[0.0, 0.0]]), np.array([[3.0, 4.0], [6.0, 8.0]])
    assert dtw_ndim.distance(a, b, use_c=True) == pytest.approx(np.sqrt(25.0 + 100.0))
    assert dtw_distance(a, b) == pytest.approx(15.0)


@pytest.mark.parametrize(
    ("n", "m", "d"),
    [(1, 1, 1), (1, 9, 2), (9, 1, 2), (5, 7, 1), (7, 5, 3), (20, 20, 42), (33, 17, 4), (2, 40, 1)],
)
@pytest.mark.parametrize("dtw", IMPLEMENTATIONS)
def test_agrees_with_plain_reference(n: int, m: int, d: int, dtw: DtwFn) -> None:
    rng = np.random.default_rng(n * 100 + m * 10 + d)
    a, b = rng.standard_normal((n, d)), rng.standard_normal((m, d))
    expected = reference_dtw(a, b)
    assert dtw(a, b) == pytest.approx(expected, rel=1e-12)
    assert dtw(b, a) == pytest.approx(expected, rel=1e-12)


def test_one_dimensional_arrays_are_single_feature_sequences() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal(12), rng.standard_normal(15)
    assert dtw_distance(a, b) == pytest.approx(dtw_distance(a[:, None], b[:, None]), rel=1e-12)


def test_max_dist_abandons_only_above_the_bound() -> None:
    rng = np.random.default_rng(4)
    a, b = rng.standard_normal((30, 3)), rng.standard_normal((25, 3))
    exact = dtw_distance(a, b)
    assert dtw_distance(a, b, max_dist=exact * 1.01) == pytest.approx(exact, rel=1e-12)
    assert dtw_distance(a, b, max_dist=exact * 0.5) == np.inf


@pytest.mark.parametrize(
    ("a_shape", "b_shape"), [((0, 2), (3, 2)), ((3, 2), (3, 3)), ((3, 2, 1), (3, 2))]
)
def test_bad_shapes_raise_input_error(a_shape: tuple[int, ...], b_shape: tuple[int, ...]) -> None:
    with pytest.raises(InputError):
        dtw_distance(np.zeros(a_shape), np.zeros(b_shape))


def test_non_finite_raises_input_error() -> None:
    with pytest.raises(InputError):
        dtw_distance(np.array([[np.nan]]), np.array([[0.0]]))


def test_candidate_windows_cover_each_long_clip_to_its_end() -> None:
    windows = candidate_windows([10, 3, 7], window_frames=4, stride=3)
    assert windows == [
        Window(0, 0, 4),
        Window(0, 3, 7),
        Window(0, 6, 10),
        Window(2, 0, 4),
        Window(2, 3, 7),
    ]
    with pytest.raises(InputError, match="at least one clip"):
        candidate_windows([3, 2], window_frames=4, stride=1)
    with pytest.raises(InputError):
        candidate_windows([10], window_frames=4, stride=0)


def test_window_mean_velocities() -> None:
    vel = np.column_stack([np.arange(6.0), np.zeros(6)])
    means = window_mean_velocities([Window(0, 0, 2), Window(0, 3, 6)], [vel])
    np.testing.assert_allclose(means, [[0.5, 0.0], [4.0, 0.0]])


def test_minimum_over_windows_matches_brute_force() -> None:
    rng = np.random.default_rng(5)
    clips = [np.cumsum(rng.standard_normal((m, 3)), axis=0) for m in (40, 25, 12)]
    seq = np.cumsum(rng.standard_normal((15, 3)), axis=0)
    match = best_window_dtw(seq, clips, stride=4)
    windows = candidate_windows([40, 25, 12], 15, 4)
    brute = [reference_dtw(seq, clips[w.clip][w.start : w.stop]) for w in windows]
    assert match.selection == "minimum" and match.candidates == len(windows)
    assert match.distance == pytest.approx(min(brute), rel=1e-12)
    assert match.window == windows[int(np.argmin(brute))]
    assert match.per_frame == pytest.approx(match.distance / 15)


def test_exact_copy_of_a_window_is_found_with_zero_distance() -> None:
    rng = np.random.default_rng(6)
    clips = [rng.standard_normal((50, 2)), rng.standard_normal((60, 2))]
    match = best_window_dtw(clips[1][20:30], clips, stride=5)
    assert match.distance == 0.0 and match.window == Window(1, 20, 30)


def test_velocity_selection_picks_the_closest_mean_velocity() -> None:
    rng = np.random.default_rng(7)
    clips = [rng.standard_normal((40, 3)), rng.standard_normal((40, 3))]
    speeds = [np.linspace(0.0, 2.0, 40), np.full(40, 0.9)]
    vels = [np.column_stack([s, np.zeros(40)]) for s in speeds]
    seq = rng.standard_normal((10, 3))
    match = best_window_dtw(seq, clips, stride=10, target_velocity=[1.7, 0.0], ref_velocities=vels)
    assert match.selection == "velocity"
    assert match.window == Window(0, 30, 40)  # mean speeds 1.77 (closest), 1.26, 0.9
    assert match.distance == pytest.approx(reference_dtw(seq, clips[0][30:40]), rel=1e-12)
    slow = best_window_dtw(seq, clips, stride=10, target_velocity=[0.9, 0.0], ref_velocities=vels)
    assert slow.window.clip == 1


def test_velocity_selection_needs_matching_velocities() -> None:
    clips = [np.zeros((20, 2))]
    with pytest.raises(InputError):
        best_window_dtw(np.zeros((5, 2)), clips, target_velocity=[1.0, 0.0])
    with pytest.raises(InputError):
        best_window_dtw(
            np.zeros((5, 2)), clips, target_velocity=[1.0, 0.0], ref_velocities=[np.zeros((19, 2))]
        )


def test_window_frames_and_single_clip_input() -> None:
    clip = np.arange(30.0)[:, None]
    match = best_window_dtw(clip[:5], clip, window_frames=8, stride=1)
    assert match.window.stop - match.window.start == 8
    with pytest.raises(InputError):
        best_window_dtw(np.zeros((5, 2)), [np.zeros((20, 3))])


def test_identical_sequences_give_exactly_zero() -> None:
    a = np.random.default_rng(8).standard_normal((25, 42))
    assert dtw_distance(a, a.copy()) == 0.0
    assert dtw_distance_numpy(a, a.copy()) == 0.0


def test_numpy_fallback_when_compiled_dtw_is_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(9)
    a, b = rng.standard_normal((12, 3)), rng.standard_normal((9, 3))
    expected = reference_dtw(a, b)
    monkeypatch.setattr(dtw_module, "HAVE_C_DTW", False)
    assert dtw_distance(a, b) == pytest.approx(expected, rel=1e-12)
    assert dtw_distance(a, b, max_dist=expected / 2) == np.inf
