"""Metric features and evaluate_motion / the paper's speed protocol."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.heading import quat_multiply, quat_rotate, yaw_quat
from gmpctl.core.motion import Motion
from gmpctl.metrics.features import (
    check_same_profile,
    joint_features,
    keypoint_features,
)
from gmpctl.metrics.suite import (
    PAPER_SPEEDS,
    evaluate_motion,
    evaluate_speed_protocol,
    paper_commands,
    segment_bounds,
)

FPS = 50.0


def make_motion(
    frames: int = 120, speed: float = 1.0, seed: int = 0, command: bool = True, **changes: Any
) -> Motion:
    """Gait-like motion walking at ``speed`` along a slowly turning heading."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    yaw = 0.4 + 0.1 * np.sin(t)
    tilt = np.column_stack([np.cos(0.05), np.sin(0.05), np.zeros(1), np.zeros(1)])
    quat = quat_multiply(yaw_quat(yaw), np.repeat(tilt, frames, axis=0))
    heading_vel = np.column_stack([np.full(frames, speed), np.zeros(frames), np.zeros(frames)])
    vel = quat_rotate(yaw_quat(yaw), heading_vel)
    phase = 2 * np.pi * (1.0 + 0.5 * speed) * t
    offsets = rng.uniform(-0.5, 0.5, (4, 3))
    local = offsets + 0.1 * np.sin(phase[:, None, None] + rng.uniform(0, 6, (4, 3)))
    base = np.cumsum(vel, axis=0) / FPS + np.array([0.0, 0.0, 0.8])
    fields: dict[str, Any] = dict(
        fps=FPS,
        joint_names=("hip", "knee", "ankle"),
        keypoint_names=("head", "hand_l", "hand_r", "foot_l"),
        foot_names=("left", "right"),
        base_pos=base,
        base_quat=quat,
        joint_pos=0.3 * np.sin(phase[:, None] + rng.uniform(0, 6, 3)),
        base_lin_vel=vel,
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=base[:, None, :] + quat_rotate(yaw_quat(yaw)[:, None, :], local),
        foot_contact=np.zeros((frames, 2), dtype=bool),
        command=np.tile([speed, 0.0, 0.0], (frames, 1)) if command else None,
        metadata={"profile": "test_bot"},
    )
    fields.update(changes)
    return Motion(**fields)


def yaw_and_shift(motion: Motion, angle: float, shift: np.ndarray) -> Motion:
    """The whole motion rotated by ``angle`` about world z and translated by ``shift``."""
    turn = yaw_quat(np.array(angle))
    return dataclasses.replace(
        motion,
        base_pos=quat_rotate(turn, motion.base_pos) + shift,
        base_quat=quat_multiply(turn, motion.base_quat),
        base_lin_vel=quat_rotate(turn, motion.base_lin_vel),
        keypoint_pos=quat_rotate(turn, motion.keypoint_pos) + shift,
    )


def test_joint_features_are_the_joint_angles() -> None:
    motion = make_motion()
    np.testing.assert_array_equal(joint_features(motion), motion.joint_pos)


def test_keypoint_features_layout_in_heading_frame() -> None:
    motion = make_motion(frames=3)
    yaw = np.full(3, 1.0)
    ahead = motion.base_pos + quat_rotate(yaw_quat(yaw), np.array([0.5, 0.0, 0.2]))
    kp = np.repeat(ahead[:, None, :], 4, axis=1)
    kp[:, 1] = motion.base_pos + np.array([0.0, 0.0, -0.7])
    moved = dataclasses.replace(motion, base_quat=yaw_quat(yaw), keypoint_pos=kp)
    feats = keypoint_features(moved)
    assert feats.shape == (3, 12)
    np.testing.assert_allclose(feats[:, :3], [[0.5, 0.0, 0.2]] * 3, atol=1e-12)
    np.testing.assert_allclose(feats[:, 3:6], [[0.0, 0.0, -0.7]] * 3, atol=1e-12)


@pytest.mark.parametrize("angle", [0.7, -2.0, np.pi])
def test_keypoint_features_invariant_to_global_yaw_and_translation(angle: float) -> None:
    motion = make_motion()
    moved = yaw_and_shift(motion, angle, np.array([3.0, -4.0, 0.5]))
    np.testing.assert_allclose(keypoint_features(moved), keypoint_features(motion), atol=1e-10)
    np.testing.assert_array_equal(joint_features(moved), joint_features(motion))


def test_metrics_invariant_to_global_yaw_and_translation() -> None:
    ev, ref = make_motion(700, 1.0, seed=1), make_motion(900, 1.1, seed=2)
    moved = yaw_and_shift(ev, 1.3, np.array([1.0, 2.0, 0.0]))
    a = evaluate_motion([ev], [ref])
    b = evaluate_motion([moved], [ref])
    for key in ("JFID", "KFID", "JDTW", "KDTW", "MELV"):
        assert b[key] == pytest.approx(a[key], rel=1e-8, abs=1e-9)


@pytest.mark.parametrize(
    "changes",
    [
        {"joint_names": ("hip", "knee", "toe")},
        {"keypoint_names": ("head", "hand_l", "hand_r", "foot_r")},
        {"metadata": {"profile": "other_bot"}},
    ],
)
def test_mismatched_profiles_raise_input_error(changes: dict[str, Any]) -> None:
    other = make_motion(**changes)
    with pytest.raises(InputError, match="mismatched robot profiles"):
        check_same_profile([make_motion(), other])
    with pytest.raises(InputError, match="mismatched robot profiles"):
        evaluate_motion([make_motion()], [other], metrics={"fid"})
    with pytest.raises(InputError, match="mismatched robot profiles"):
        evaluate_motion([make_motion(), other], [make_motion()], metrics={"fid"})


def test_profile_metadata_only_compared_when_both_have_it() -> None:
    check_same_profile([make_motion(), make_motion(metadata={})])


def test_identical_motions_score_zero() -> None:
    motion = make_motion(600)
    result = evaluate_motion([motion], [motion])
    assert result["JFID"] == pytest.approx(0.0, abs=1e-8)
    assert result["KFID"] == pytest.approx(0.0, abs=1e-8)
    assert result["JDTW"] == 0.0 and result["KDTW"] == 0.0
    assert result["MELV"] == 3.0


def test_result_keys_and_json_ready_protocol() -> None:
    result = evaluate_motion([make_motion(1500)], [make_motion(900, seed=3)])
    assert set(result) == {
        "JFID",
        "KFID",
        "JDTW",
        "KDTW",
        "JDTW_per_frame",
        "KDTW_per_frame",
        "MELV",
        "protocol",
    }
    protocol = json.loads(json.dumps(result["protocol"]))
    dtw = protocol["dtw"]
    assert (dtw["segment_frames"], dtw["stride_frames"]) == (600, 50)
    assert (dtw["segments"], dtw["dropped_frames"]) == (2, 300)
    assert [(m["start"], m["stop"], m["selection"]) for m in dtw["matches"]] == [
        (0, 600, "velocity"),
        (600, 1200, "velocity"),
    ]
    assert result["JDTW_per_frame"] == pytest.approx(result["JDTW"] / 600)
    assert protocol["melv"]["lin_vel_weight"] == 3.0


def test_uncommanded_motion_takes_minimum_and_has_no_melv() -> None:
    result = evaluate_motion([make_motion(300, command=False)], [make_motion(500, seed=4)])
    assert result["MELV"] is None
    assert result["protocol"]["melv"]["applicable"] is False
    match = result["protocol"]["dtw"]["matches"][0]
    assert match["selection"] == "minimum" and match["stop"] == 300  # shorter than a segment


def test_metric_subset_and_lin_vel_weight() -> None:
    result = evaluate_motion([make_motion()], [make_motion(seed=5)], {"melv"}, lin_vel_weight=2.0)
    assert set(result) == {"MELV", "protocol"} and result["MELV"] == 2.0
    assert set(evaluate_motion([make_motion()], [make_motion()], "fid")) == {
        "JFID",
        "KFID",
        "protocol",
    }
    with pytest.raises(InputError):
        evaluate_motion([make_motion()], [make_motion()], {"fid", "speed"})


def test_velocity_selection_prefers_reference_at_the_commanded_speed() -> None:
    refs = [make_motion(800, v, seed=10 + i) for i, v in enumerate((0.5, 1.0, 1.5))]
    result = evaluate_motion([make_motion(600, 1.5, seed=1)], refs, {"dtw"})
    match = result["protocol"]["dtw"]["matches"][0]
    assert match["J"]["clip"] == 2 and match["K"]["clip"] == 2


def test_bad_inputs_raise_input_error() -> None:
    motion = make_motion()
    with pytest.raises(InputError):
        evaluate_motion([], [motion])
    with pytest.raises(InputError):
        evaluate_motion([motion], [make_motion(fps=25.0)], {"dtw"})
    with pytest.raises(InputError):
        evaluate_motion([motion], [make_motion(frames=1)], {"fid"})
    with pytest.raises(InputError):
        evaluate_motion([make_motion(700)], [make_motion(100)], {"dtw"})  # no 600-frame window
    with pytest.raises(InputError):
        evaluate_motion([motion], [motion], {"dtw"}, segment_seconds=0.0)


def test_short_reference_clips_are_skipped_by_rule_and_counted() -> None:
    out = evaluate_motion(
        [make_motion(600)], [make_motion(700), make_motion(300), make_motion(650)], {"dtw"}
    )
    protocol = out["protocol"]["dtw"]
    assert protocol["reference_clips"] == 3 and protocol["reference_clips_used"] == 2
    assert protocol["reference_frames_used"] == 1350
    assert protocol["reference_frames_skipped"] == 300
    with pytest.raises(InputError, match="--segment-seconds"):
        evaluate_motion([make_motion(700)], [make_motion(100)], {"dtw"})


def test_segment_bounds() -> None:
    assert segment_bounds(1300, 600) == [(0, 600), (600, 1200)]
    assert segment_bounds(599, 600) == [(0, 599)]


def test_paper_commands() -> None:
    commands = paper_commands()
    assert sorted(commands) == list(PAPER_SPEEDS)
    for speed, cmd in commands.items():
        assert cmd.shape == (600, 3)
        np.testing.assert_array_equal(cmd, np.tile([speed, 0.0, 0.0], (600, 1)))


def test_speed_protocol_reports_each_speed_and_the_mean() -> None:
    reference = [make_motion(900, v, seed=20 + i) for i, v in enumerate((0.4, 1.0, 1.6))]
    by_speed = {v: [make_motion(600, v, seed=30 + i)] for i, v in enumerate(PAPER_SPEEDS)}
    report = evaluate_speed_protocol(by_speed, reference)
    assert list(report["per_speed"]) == ["0.5", "1", "1.5"]
    for key in ("JFID", "KFID", "JDTW", "KDTW", "MELV"):
        values = [r[key] for r in report["per_speed"].values()]
        assert report["mean"][key] == pytest.approx(np.mean(values))
    assert report["mean"]["MELV"] == 3.0
    json.dumps(report["protocol"])


def test_speed_protocol_mean_is_none_when_melv_not_applicable() -> None:
    reference = [make_motion(700, 1.0, seed=40)]
    by_speed = {v: [make_motion(600, v, command=False)] for v in PAPER_SPEEDS}
    report = evaluate_speed_protocol(by_speed, reference, {"melv", "fid"})
    assert report["mean"]["MELV"] is None and report["mean"]["JFID"] is not None


def test_speed_protocol_needs_exactly_the_paper_speeds() -> None:
    reference = [make_motion(700)]
    with pytest.raises(InputError, match="speeds"):
        evaluate_speed_protocol({0.5: [make_motion()], 1.0: [make_motion()]}, reference)
    extra = {v: [make_motion()] for v in (*PAPER_SPEEDS, 2.0)}
    with pytest.raises(InputError, match="speeds"):
        evaluate_speed_protocol(extra, reference)
