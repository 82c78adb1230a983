"""Tests of gmpctl.retarget.preprocess: BVH -> HumanMotion (rate, heading, scale, floor,
contacts, mirror)."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from pydantic import ValidationError

from gmpctl.core.errors import InputError
from gmpctl.core.paths import sample_mocap_dir
from gmpctl.core.robot_profile import RobotProfile, load_robot_profile
from gmpctl.retarget.bvh import parse_bvh
from gmpctl.retarget.human import HumanMotion
from gmpctl.retarget.preprocess import (
    MIRROR_SUFFIX,
    ContactConfig,
    FloorConfig,
    PreprocessConfig,
    Preprocessed,
    clean_runs,
    detect_contacts,
    floor_and_contacts,
    hysteresis,
    initial_yaw,
    leg_length,
    load_human_motion,
    load_human_motions,
    mirror,
    preprocess_clip,
    resample,
    rest_speeds,
    robot_leg_length,
    source_foot_skate,
)

Array = NDArray[np.float64]
SAMPLES = sorted(sample_mocap_dir().glob("*.bvh"))
IDS = [p.stem for p in SAMPLES]
CMU_WALKS = ("cmu_daz_07_03", "cmu_daz_07_06", "cmu_daz_08_08", "cmu_daz_16_15")
FORWARD_WALKS = ("100style_Neutral_FW_first1200", *CMU_WALKS)
WALKS = (
    *FORWARD_WALKS,
    "100style_Neutral_FR_first1200",
    "100style_Neutral_TR1_first1200",
    "cmu_daz_16_31",
)
CONFIG = PreprocessConfig()
Loader = Callable[[Path], Preprocessed]


@pytest.fixture(scope="module")
def robot() -> RobotProfile:
    return load_robot_profile("unitree_g1")


@pytest.fixture(scope="module")
def load(robot: RobotProfile) -> Loader:
    """Preprocess a sample clip once per module."""
    cache: dict[Path, Preprocessed] = {}

    def get(path: Path) -> Preprocessed:
        if path not in cache:
            cache[path] = preprocess_clip(path, robot)
        return cache[path]

    return get


def _runs(mask: NDArray[np.bool_]) -> list[tuple[bool, int]]:
    """(value, length) of each run of a 1-D mask."""
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    bounds = [0, *edges.tolist(), mask.size]
    return [(bool(mask[a]), b - a) for a, b in itertools.pairwise(bounds)]


def _facing(human: HumanMotion) -> Array:
    """(T, 2) unit facing direction from the hips' left-right axis."""
    lateral = (human.joint("left_hip") - human.joint("right_hip"))[:, :2]
    forward = np.stack([lateral[:, 1], -lateral[:, 0]], axis=1)
    unit: Array = forward / np.linalg.norm(forward, axis=1, keepdims=True)
    return unit


# --------------------------------------------------------------------------- sample clips


def test_there_are_ten_samples() -> None:
    assert len(SAMPLES) == 10


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_rate_and_frame_count(path: Path, load: Loader) -> None:
    result = load(path)
    human = result.human
    source = parse_bvh(path)
    assert human.fps == 50.0
    assert human.source_fps == pytest.approx(source.fps)
    kept = source.n_frames - result.dropped_frames
    assert human.n_frames == int(np.floor((kept - 1) * 50 / source.fps + 1e-9)) + 1
    assert abs(human.n_frames - source.n_frames / source.fps * 50) <= 5
    assert human.positions.shape == (human.n_frames, len(human.joints), 3)
    assert human.contacts.shape == (human.n_frames, 2)
    assert np.isfinite(human.positions).all()
    assert not human.mirrored and human.name == path.stem


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_reference_frame_dropped_only_for_cmu(path: Path, load: Loader) -> None:
    dropped = load(path).dropped_frames
    if path.stem.startswith("cmu_"):
        assert 1 <= dropped <= 5  # the T-pose frame and the blend out of it
    else:
        assert dropped == 0


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_initial_heading_and_origin(path: Path, load: Loader) -> None:
    human = load(path).human
    window = round(CONFIG.heading_window_s * human.fps)
    assert initial_yaw(human.positions, human.joints, window) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(human.joint("pelvis")[0, :2], 0.0, atol=1e-12)
    left, right = human.joint("left_hip")[0], human.joint("right_hip")[0]
    assert left[1] > right[1]
    assert abs(np.degrees(np.arctan2(left[0] - right[0], left[1] - right[1]))) < 25.0


@pytest.mark.parametrize("stem", FORWARD_WALKS)
def test_forward_walks_move_the_way_they_face(stem: str, load: Loader) -> None:
    human = load(sample_mocap_dir() / f"{stem}.bvh").human
    velocity = np.gradient(human.joint("pelvis")[:, :2], axis=0) * human.fps
    speed = np.linalg.norm(velocity, axis=1)
    moving = speed > 0.3
    assert moving.mean() > 0.4
    cos = (velocity * _facing(human)).sum(axis=1)[moving] / speed[moving]
    assert np.median(cos) > 0.9


@pytest.mark.parametrize("stem", CMU_WALKS)
def test_cmu_walks_go_along_plus_x(stem: str, load: Loader) -> None:
    pelvis = load(sample_mocap_dir() / f"{stem}.bvh").human.joint("pelvis")
    shift = pelvis[-1, :2] - pelvis[0, :2]
    assert shift[0] > 1.5
    assert abs(shift[1]) < 0.25 * shift[0]


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_scale_matches_the_robot_leg(path: Path, load: Loader, robot: RobotProfile) -> None:
    human = load(path).human
    robot_leg = robot_leg_length(robot)
    assert 0.55 < robot_leg < 0.7  # G1: thigh + shank ~ 0.62 m
    assert leg_length(human.positions, human.joints) == pytest.approx(robot_leg, rel=0.02)
    assert 0.6 < human.scale < 0.85


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_floor_is_zero_at_start_and_end(path: Path, load: Loader) -> None:
    human = load(path).human
    quarter = max(human.n_frames // 4, 1)
    toes = np.stack([human.joint("left_toe")[:, 2], human.joint("right_toe")[:, 2]], axis=1)
    soles = toes - CONFIG.floor.clearance  # the toe joint sits `clearance` above a flat sole
    for part in (slice(0, quarter), slice(-quarter, None)):
        in_contact = human.contacts[part]
        assert in_contact.any()
        assert abs(np.median(soles[part][in_contact])) < 0.01


def test_floor_follows_drift(load: Loader, robot: RobotProfile) -> None:
    """CMU 07_03's floor rises by ~5 cm; a constant floor is off by > 1 cm at an end."""
    path = sample_mocap_dir() / "cmu_daz_07_03.bvh"
    assert load(path).floor_drift > 0.03
    config = PreprocessConfig(floor=FloorConfig(model="constant"))
    human = load_human_motion(path, robot, config=config)
    quarter = human.n_frames // 4
    toes = np.stack([human.joint("left_toe")[:, 2], human.joint("right_toe")[:, 2]], axis=1)
    ends = [
        np.median(toes[part][human.contacts[part]]) - config.floor.clearance
        for part in (slice(0, quarter), slice(-quarter, None))
    ]
    assert max(abs(e) for e in ends) > 0.01


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_sane_heights(path: Path, load: Loader) -> None:
    human = load(path).human
    pelvis = human.joint("pelvis")[:, 2]
    assert 0.45 < np.median(pelvis) < 0.8
    assert human.positions[..., 2].min() > -0.03
    assert (human.joint("head")[:, 2] > pelvis).all()


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_contact_runs_respect_the_minimum(path: Path, load: Loader) -> None:
    contacts = load(path).human.contacts
    for foot in range(2):
        runs = _runs(contacts[:, foot])
        assert all(n >= CONFIG.contact.min_contact_frames for on, n in runs if on)
        interior = runs[1:-1]
        assert all(n >= CONFIG.contact.min_flight_frames for on, n in interior if not on)


@pytest.mark.parametrize("stem", WALKS)
def test_walking_contacts_alternate(stem: str, load: Loader) -> None:
    contacts = load(sample_mocap_dir() / f"{stem}.bvh").human.contacts
    # walking: (almost) never both feet in the air (a few frames in quick turning steps)
    assert (~contacts.any(axis=1)).mean() < 0.03
    fraction = contacts.mean(axis=0)
    assert ((fraction > 0.3) & (fraction < 0.8)).all(), fraction
    swing = ~contacts
    # label each frame with the foot in swing (0 left, 1 right); the sequence alternates
    labels = np.where(swing[:, 0], 0, np.where(swing[:, 1], 1, -1))
    sequence = [v for v, _ in _runs_int(labels[labels >= 0])]
    assert len(sequence) >= 4
    assert all(a != b for a, b in itertools.pairwise(sequence))


def _runs_int(values: NDArray[np.int64]) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(values)) + 1
    bounds = [0, *edges.tolist(), values.size]
    return [(int(values[a]), b - a) for a, b in itertools.pairwise(bounds)]


def test_running_has_flight(load: Loader) -> None:
    contacts = load(sample_mocap_dir() / "cmu_daz_16_36.bvh").human.contacts
    assert (~contacts.any(axis=1)).mean() > 0.1
    assert (contacts.mean(axis=0) > 0.15).all()


@pytest.mark.parametrize("path", SAMPLES, ids=IDS)
def test_source_foot_skate(path: Path, load: Loader) -> None:
    skate = source_foot_skate(load(path).human)
    assert skate.shape == (2,)
    assert np.isfinite(skate).all()
    assert ((skate >= 0) & (skate < 0.6)).all()
    if path.stem in CMU_WALKS:  # the CMU Daz feet slide through contact
        assert (skate > 0.1).all()


# --------------------------------------------------------------------------- mirror


@pytest.mark.parametrize("path", SAMPLES[::3], ids=IDS[::3])
def test_mirror_is_an_exact_involution(path: Path, load: Loader) -> None:
    human = load(path).human
    twice = mirror(mirror(human))
    assert np.array_equal(twice.positions, human.positions)
    assert np.array_equal(twice.contacts, human.contacts)
    assert twice.name == human.name and not twice.mirrored
    assert twice.joints == human.joints


def test_mirror_swaps_sides(load: Loader) -> None:
    human = load(SAMPLES[0]).human
    mirrored = mirror(human)
    assert mirrored.mirrored and mirrored.name == human.name + MIRROR_SUFFIX
    assert np.array_equal(mirrored.contacts[:, 0], human.contacts[:, 1])
    assert np.array_equal(mirrored.contacts[:, 1], human.contacts[:, 0])
    left, right = mirrored.joint("left_hip"), human.joint("right_hip")
    np.testing.assert_array_equal(left[:, [0, 2]], right[:, [0, 2]])
    np.testing.assert_array_equal(left[:, 1], -right[:, 1])
    assert mirrored.joint("left_hip")[0, 1] > mirrored.joint("right_hip")[0, 1]
    np.testing.assert_array_equal(mirrored.joint("pelvis")[:, 1], -human.joint("pelvis")[:, 1])


def test_mirror_needs_paired_joints(load: Loader) -> None:
    human = load(SAMPLES[0]).human
    keep = [i for i, n in enumerate(human.joints) if n != "right_toe"]
    lopsided = replace(
        human, joints=tuple(human.joints[i] for i in keep), positions=human.positions[:, keep]
    )
    with pytest.raises(InputError, match="counterpart"):
        mirror(lopsided)


def test_load_human_motions_adds_the_mirror(robot: RobotProfile) -> None:
    path = sample_mocap_dir() / "cmu_daz_16_36.bvh"
    single = load_human_motions(path, robot)
    both = load_human_motions(path, robot, config=PreprocessConfig(mirror=True))
    assert len(single) == 1 and len(both) == 2
    assert both[1].mirrored and np.array_equal(mirror(both[1]).positions, both[0].positions)


# --------------------------------------------------------------------------- synthetic


def test_resampling_a_linear_trajectory_is_exact() -> None:
    t = np.arange(121) / 120.0
    velocity = np.array([[1.5, -0.25, 0.1], [0.0, 2.0, -1.0]])
    positions = 0.3 + t[:, None, None] * velocity
    out = resample(positions, 120.0, 50.0)
    assert out.shape == (51, 2, 3)
    expected = 0.3 + (np.arange(51) / 50.0)[:, None, None] * velocity
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)
    assert resample(positions[:61], 120.0, 50.0).shape[0] == 26
    np.testing.assert_array_equal(resample(positions, 50.0, 50.0), positions)


def _synthetic_feet(n: int = 200, fps: float = 50.0) -> tuple[Array, NDArray[np.bool_], Array]:
    """(T, 2, 2, 3) toe/ankle of two feet walking on a rising floor, contacts, floor."""
    t = np.arange(n) / fps
    floor = 0.01 + 0.02 * t
    phase = (np.arange(n)[:, None] + np.array([0, 25])) % 50  # 1 s cycles, half apart
    contacts = phase < 30
    swing = np.clip((phase - 30) / 20.0, 0.0, 1.0)
    lift = np.where(contacts, 0.0, 0.05 + 0.05 * np.sin(np.pi * swing))
    strides = np.floor((np.arange(n)[:, None] + np.array([0, 25])) / 50.0)
    x = 0.6 * (strides + np.where(contacts, 0.0, swing))
    toe = np.stack([x, np.array([0.1, -0.1]) + 0 * x, floor[:, None] + 0.02 + lift], axis=-1)
    ankle = toe + np.array([-0.12, 0.0, 0.07])
    return np.stack([toe, ankle], axis=2), contacts, floor


def test_synthetic_contacts_and_floor_are_exact() -> None:
    feet, truth, floor_truth = _synthetic_feet()
    floor, contacts, heights = floor_and_contacts(feet, 50.0, CONFIG)
    assert np.array_equal(contacts, truth)
    np.testing.assert_allclose(floor, floor_truth, atol=1e-9)
    np.testing.assert_allclose(heights[truth], 0.0, atol=1e-9)


def test_synthetic_skate() -> None:
    n, fps = 100, 50.0
    t = np.arange(n) / fps
    joints = ("left_ankle", "left_toe", "right_ankle", "right_toe")
    positions = np.zeros((n, 4, 3))
    positions[:, :2, 0] = 0.3 * t[:, None]  # left foot slides at 0.3 m/s
    positions[:, 2:, 1] = -0.1
    contacts = np.ones((n, 2), dtype=np.bool_)
    contacts[:, 1] = False
    human = HumanMotion(
        name="synthetic",
        source="synthetic",
        skeleton="none",
        mirrored=False,
        fps=fps,
        joints=joints,
        positions=positions,
        contacts=contacts,
        scale=1.0,
        source_fps=fps,
    )
    skate = source_foot_skate(human)
    assert skate[0] == pytest.approx(0.3)
    assert np.isnan(skate[1])


def test_detect_contacts_hysteresis_and_durations() -> None:
    config = ContactConfig(min_contact_frames=3, min_flight_frames=2)
    heights = np.array([0.0, 0.0, 0.02, 0.02, 0.04, 0.02, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0])
    speeds = np.zeros_like(heights)
    got = detect_contacts(heights[:, None], speeds[:, None], config)[:, 0]
    # 0.02 is between on (0.015) and off (0.03): held while in contact, not entered
    expected = [1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1]  # frame 9: a 1-frame gap, filled
    assert got.astype(int).tolist() == expected


def test_hysteresis_and_clean_runs() -> None:
    strict = np.array([0, 1, 0, 0, 0, 1, 0], dtype=bool)
    loose = np.array([1, 1, 1, 0, 1, 1, 1], dtype=bool)
    assert hysteresis(strict, loose).astype(int).tolist() == [0, 1, 1, 0, 0, 1, 1]
    mask = np.array([1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 1, 1], dtype=bool)
    cleaned = clean_runs(mask, min_on=3, min_off=2)
    assert cleaned.astype(int).tolist() == [1, 1, 1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 1]
    assert clean_runs(np.array([0, 1, 0], dtype=bool), 2, 2).tolist() == [False] * 3


def test_rest_speeds_do_not_blur_stops() -> None:
    x = np.array([0.0, 0.0, 0.0, 0.1, 0.2, 0.2, 0.2])
    points = np.stack([x, 0 * x, 0 * x], axis=1)
    speeds = rest_speeds(points, 10.0)
    np.testing.assert_allclose(speeds, [0, 0, 0, 1, 0, 0, 0])


def test_fixed_scale(robot: RobotProfile) -> None:
    path = sample_mocap_dir() / "cmu_daz_16_36.bvh"
    human = load_human_motion(path, robot, config=PreprocessConfig(scale=1.0, fps=30.0))
    assert human.scale == 1.0 and human.fps == 30.0
    assert leg_length(human.positions, human.joints) == pytest.approx(0.822, abs=0.005)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "data",
    [
        {"bogus": 1},
        {"scale": "arm"},
        {"scale": -1.0},
        {"fps": 0},
        {"contact": {"height_on": 0.05, "height_off": 0.03}},
        {"contact": {"speed_on": 1.0, "speed_off": 0.5}},
        {"contact": {"extra": True}},
        {"floor": {"model": "spline"}},
    ],
)
def test_config_validation(data: dict[str, object]) -> None:
    with pytest.raises(ValidationError):
        PreprocessConfig.model_validate(data)


def test_every_config_field_is_described() -> None:
    for model in (PreprocessConfig, ContactConfig, FloorConfig):
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name}"


def test_missing_file_is_an_input_error(robot: RobotProfile, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_human_motion(tmp_path / "nope.bvh", robot)


def test_zero_bones_and_too_few_frames_name_the_file(tmp_path: Path) -> None:
    import re

    text = next(p for p in SAMPLES if "07_03" in p.name).read_text()
    zero = tmp_path / "zero.bvh"
    zero.write_text(re.sub(r"OFFSET[^\n]*", "OFFSET 0 0 0", text))
    with pytest.raises(InputError, match=r"zero\.bvh: the human legs .* zero length"):
        preprocess_clip(zero, "unitree_g1")
    header, _, body = text.partition("Frame Time:")
    rows = body.strip().split("\n")[1:3]
    short = tmp_path / "short.bvh"
    header = re.sub(r"Frames:\s*\d+", "Frames: 2", header)
    short.write_text(header + "Frame Time: " + body.strip().split("\n")[0] + "\n" + "\n".join(rows))
    with pytest.raises(InputError, match=r"short\.bvh: 2 frame\(s\); retargeting needs at least 3"):
        preprocess_clip(short, "unitree_g1")
