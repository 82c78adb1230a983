"""The eval stage: inputs, figures, ordering of good vs broken motion, artifact, reuse, errors.

Motion is a synthetic but kinematically real G1 gait: periodic leg, arm and waist joint
trajectories (with harmonics and per-clip variation), a base walking along a slowly
turning heading, and keypoints from the robot's forward kinematics. A test on real
retargeted mocap runs once ``gmpctl retarget`` works.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.heading import quat_rotate, yaw_quat
from gmpctl.core.motion import Motion, finite_difference_velocities
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.evaluate.plot import _panel_specs
from gmpctl.evaluate.stage import (
    PLOT_FILE,
    REPORT_FILE,
    ClipSelection,
    Protocol,
    run_eval,
)
from helpers import motion_of
from helpers import write_clips as write_artifact

REPO = Path(__file__).resolve().parents[2]
FPS = 50.0
FRAMES = 1200
PROFILE = load_robot_profile("unitree_g1")
JOINTS = list(PROFILE.joints.active)
LEGS = [i for i, j in enumerate(JOINTS) if any(t in j for t in ("hip", "knee", "ankle"))]


@pytest.fixture(scope="module")
def kin() -> Any:
    from gmpctl.retarget.kinematics import load_robot_kinematics

    return load_robot_kinematics(PROFILE)


def gait_joints(kin: Any, seed: int, frames: int = FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (T, 21) of a walking gait and its phase (T,)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * (0.9 + 0.05 * rng.standard_normal()) * t + rng.uniform(0, 2 * np.pi)
    amp = 1 + 0.1 * rng.standard_normal(7)
    q = np.tile(kin.default_joints, (frames, 1))
    for side, offset, sign in (("left", 0.0, 1.0), ("right", np.pi, -1.0)):
        p = phase + offset
        q[:, JOINTS.index(f"{side}_hip_pitch_joint")] -= 0.35 * amp[0] * np.sin(p)
        q[:, JOINTS.index(f"{side}_knee_joint")] += (
            0.6 * amp[1] * (0.5 - 0.5 * np.cos(p + 0.6)) ** 2
        )
        q[:, JOINTS.index(f"{side}_ankle_pitch_joint")] += 0.2 * amp[2] * np.sin(p + 1.2)
        q[:, JOINTS.index(f"{side}_hip_roll_joint")] += sign * 0.05 * amp[3] * np.sin(p)
        q[:, JOINTS.index(f"{side}_shoulder_pitch_joint")] += 0.3 * amp[4] * np.sin(p)
        q[:, JOINTS.index(f"{side}_elbow_joint")] -= 0.15 * amp[5] * np.sin(p + 0.4)
    q[:, JOINTS.index("waist_yaw_joint")] += 0.08 * amp[6] * np.sin(phase)
    return q + 0.01 * rng.standard_normal(q.shape), phase


def gait_motion(
    kin: Any,
    joints: np.ndarray,
    phase: np.ndarray,
    name: str,
    *,
    heading: float = 0.0,
    speed: float = 1.0,
    command: bool = False,
    profile: str = "unitree_g1",
) -> Motion:
    """The G1 performing ``joints`` while its base walks at ``speed``; keypoints by FK."""
    from gmpctl.retarget.kinematics import Pose, point_positions, quat_to_rotation

    frames = joints.shape[0]
    t = np.arange(frames) / FPS
    quat = yaw_quat(heading + 0.1 * np.sin(0.3 * t))
    forward = np.column_stack([np.full(frames, speed), np.zeros((frames, 2))])
    pos = np.cumsum(quat_rotate(quat, forward), axis=0) / FPS
    pos[:, 2] = 0.75 + 0.02 * np.cos(2 * phase)
    keypoints = point_positions(kin.tree, Pose(pos, quat_to_rotation(quat), joints), kin.keypoints)
    feet = [list(PROFILE.keypoints).index(f"{s}_foot") for s in ("left", "right")]
    heights = keypoints[:, feet, 2]
    return motion_of(
        FPS,
        tuple(JOINTS),
        tuple(PROFILE.keypoints),
        pos,
        quat,
        joints,
        keypoints,
        heights < heights.min() + 0.03,
        command=np.tile([speed, 0.0, 0.0], (frames, 1)) if command else None,
        metadata={"profile": profile, "source": f"{name.removesuffix('-mirror')}.bvh"},
    )


def clip(kin: Any, seed: int, name: str, **kw: Any) -> Motion:
    q, phase = gait_joints(kin, seed)
    return gait_motion(kin, q, phase, name, heading=0.7 * seed, **kw)


def frozen_legs(kin: Any, seed: int, name: str) -> Motion:
    q, phase = gait_joints(kin, seed)
    q[:, LEGS] = q[:, LEGS].mean(axis=0)
    return gait_motion(kin, q, phase, name, heading=0.7 * seed)


def time_reversed(kin: Any, seed: int, name: str) -> Motion:
    q, phase = gait_joints(kin, seed)
    return gait_motion(kin, q[::-1].copy(), phase[::-1].copy(), name, heading=0.7 * seed)


@pytest.fixture(scope="module")
def gait_store(tmp_path_factory: pytest.TempPathFactory, kin: Any) -> ArtifactStore:
    """motion:g1 (4 clips + the mirror of walk1), motion:probe (real, frozen, reversed)."""
    store = ArtifactStore(tmp_path_factory.mktemp("eval") / "store")
    clips = {f"walk{s}": clip(kin, s, f"walk{s}") for s in (1, 2, 3, 4)}
    clips["walk1-mirror"] = clip(kin, 9, "walk1-mirror")
    write_artifact(store, "g1", clips)
    probes = {
        "real": clip(kin, 5, "real"),
        "frozen": frozen_legs(kin, 5, "frozen"),
        "reversed": time_reversed(kin, 5, "reversed"),
    }
    write_artifact(store, "probe", probes)
    return store


def figures(art: Artifact) -> dict[str, Any]:
    return dict(art.manifest.metrics)


def test_reference_against_itself_scores_zero(gait_store: ArtifactStore) -> None:
    both = ("walk1", "walk2")  # two clips keep it quick (the DTW minimum tries every window)
    sel = ClipSelection(clips=both, reference_clips=both)
    art, _ = run_eval(gait_store, "motion:g1", "motion:g1", ["fid", "dtw"], sel)
    m = figures(art)
    assert m["JFID"] == pytest.approx(0.0, abs=1e-8)
    assert m["KFID"] == pytest.approx(0.0, abs=1e-8)
    assert m["JDTW"] == 0.0 and m["KDTW"] == 0.0
    assert m["JDTW_per_frame"] == 0.0 and m["KDTW_per_frame"] == 0.0


def test_one_clip_against_the_others_gives_finite_figures(gait_store: ArtifactStore) -> None:
    sel = ClipSelection(clips=("walk1",), holdout=True)
    art, _ = run_eval(gait_store, "motion:g1", "motion:g1", ["fid", "dtw", "melv"], sel)
    m = figures(art)
    for key in ("JFID", "KFID", "JDTW", "KDTW", "JDTW_per_frame", "KDTW_per_frame"):
        assert math.isfinite(m[key]) and m[key] > 0, key
    assert m["MELV"] is None and "not applicable" in m["MELV_note"]
    assert art.manifest.config["evaluated_clips"] == ["walk1"]
    # holdout drops the clip itself and the clip from the same source file (its mirror)
    assert art.manifest.config["reference_clips"] == ["walk2", "walk3", "walk4"]
    report = json.loads(art.file(REPORT_FILE).read_text())
    assert sorted(report["reference"]["excluded"]) == ["walk1", "walk1-mirror"]


def test_frozen_legs_and_time_reversal_score_clearly_worse(gait_store: ArtifactStore) -> None:
    scores = {}
    for probe in ("real", "frozen", "reversed"):
        art, _ = run_eval(
            gait_store, "motion:probe", "motion:g1", ["fid", "dtw"], ClipSelection(clips=(probe,))
        )
        scores[probe] = figures(art)
    real, frozen, rev = scores["real"], scores["frozen"], scores["reversed"]
    for key in ("JFID", "KFID"):
        assert frozen[key] > 10 * real[key], (key, scores)
    for key in ("JDTW", "KDTW"):
        assert frozen[key] > 2 * real[key], (key, scores)
        assert rev[key] > 1.5 * real[key], (key, scores)
    # FID compares frame distributions, blind to time order: reversal leaves JFID alone
    assert rev["JFID"] == pytest.approx(real["JFID"], rel=1e-6)


def test_eval_artifact_records_inputs_config_figures_and_files(gait_store: ArtifactStore) -> None:
    sel = ClipSelection(
        clips=("real",), reference_clips=("walk*",), exclude_reference_clips=("*4",)
    )
    art, _ = run_eval(gait_store, "motion:probe", "motion:g1", ["fid", "dtw", "melv"], sel)
    man = art.manifest
    probe, g1 = gait_store.resolve("motion:probe"), gait_store.resolve("motion:g1")
    assert man.kind == "eval" and man.stage == "eval"
    assert [(i.id, i.role) for i in man.inputs] == [
        (probe.manifest.id, "evaluated"),
        (g1.manifest.id, "reference"),
    ]
    assert man.config["metrics"] == ["dtw", "fid", "melv"]
    assert man.config["protocol"]["segment_seconds"] == 12.0
    assert man.config["protocol"]["stride_seconds"] == 1.0
    assert sorted(man.config["reference_clips"]) == ["walk1", "walk1-mirror", "walk2", "walk3"]
    assert {f.path for f in man.files} == {REPORT_FILE, PLOT_FILE}
    report = json.loads(art.file(REPORT_FILE).read_text())
    for key, value in report["figures"].items():
        assert man.metrics[key] == value
    assert report["reference"]["found_through"] == "--reference"
    assert report["protocol"]["dtw"]["segments"] == 2
    match = report["protocol"]["dtw"]["matches"][0]
    assert match["motion_name"] == "real" and match["J"]["clip_name"].startswith("walk")
    assert art.file(PLOT_FILE).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rerun_reuses_and_force_recomputes(gait_store: ArtifactStore) -> None:
    sel = ClipSelection(clips=("walk2",), holdout=True)
    first, reused_first = run_eval(gait_store, "motion:g1", "motion:g1", ["fid"], sel)
    again, reused = run_eval(gait_store, "motion:g1", "motion:g1", ["fid"], sel)
    assert not reused_first and reused
    assert again.manifest.id == first.manifest.id and again.path == first.path
    forced, reused_forced = run_eval(
        gait_store, "motion:g1", "motion:g1", ["fid"], sel, opts=RunOptions(force=True)
    )
    assert not reused_forced and forced.manifest.id == first.manifest.id
    other, _ = run_eval(gait_store, "motion:g1", "motion:g1", ["fid", "dtw"], sel)
    assert other.manifest.id != first.manifest.id


def test_reference_is_found_through_lineage(tmp_path: Path, kin: Any) -> None:
    store = ArtifactStore(tmp_path / "store")
    mocap = write_artifact(store, "g1", {"walk1": clip(kin, 1, "walk1")})
    policy = write_artifact(store, "policy", {}, kind="policy", inputs=[mocap])
    write_artifact(store, "run", {"ep0": clip(kin, 2, "ep0", command=True)}, "rollout", [policy])
    art, _ = run_eval(store, None, None, ["fid", "dtw", "melv"])  # newest: the rollout
    assert [(i.kind, i.role) for i in art.manifest.inputs] == [
        ("rollout", "evaluated"),
        ("motion", "reference"),
    ]
    report = json.loads(art.file(REPORT_FILE).read_text())
    assert report["reference"]["found_through"] == "lineage"
    # commanded motion: MELV with the profile's weight w = 3.0; good tracking is near w
    assert art.manifest.config["protocol"]["lin_vel_weight"] == 3.0
    assert 2.5 < art.manifest.metrics["MELV"] <= 3.0


def test_plot_panels_pick_joint_angles_and_keypoint_coordinates(kin: Any) -> None:
    titles = [spec[0] for spec in _panel_specs(clip(kin, 1, "walk1"))]
    assert titles[:4] == [
        "left_knee_joint",
        "left_hip_pitch_joint",
        "left_shoulder_pitch_joint",
        "left_elbow_joint",
    ]
    assert titles[4].startswith("left_foot height") and titles[5].startswith("left_hand x")


# --------------------------------------------------------------------------- bad input


@pytest.fixture
def small_store(tmp_path: Path, kin: Any) -> ArtifactStore:
    store = ArtifactStore(tmp_path / "store")
    write_artifact(store, "g1", {"walk1": clip(kin, 1, "walk1"), "walk2": clip(kin, 2, "walk2")})
    return store


def _h1_like(motion: Motion) -> Motion:
    return motion.with_metadata(profile="unitree_h1")


@pytest.mark.parametrize(
    ("call", "needle"),
    [
        (dict(ref="motion:g1", reference_ref=None), "--reference"),
        (dict(ref="motion:g1", reference_ref="motion:g1", metrics=["fid", "speed"]), "--metrics"),
        (dict(ref="motion:g1", reference_ref="motion:g1", metrics=[]), "--metrics"),
        (
            dict(ref="motion:g1", reference_ref="motion:g1", selection=ClipSelection(("run*",))),
            "--clip 'run*'",
        ),
        (
            dict(
                ref="motion:g1",
                reference_ref="motion:g1",
                selection=ClipSelection(exclude_reference_clips=("jog",)),
            ),
            "--exclude-reference-clip",
        ),
        (
            dict(
                ref="motion:g1",
                reference_ref="motion:g1",
                selection=ClipSelection(holdout=True),
            ),
            "every clip is excluded",
        ),
        (dict(ref="motion:nope", reference_ref="motion:g1"), "not found"),
    ],
)
def test_bad_requests_raise_input_error(
    small_store: ArtifactStore, call: dict[str, Any], needle: str
) -> None:
    args = {"metrics": ["fid", "dtw"], "selection": None, **call}
    with pytest.raises(InputError) as err:
        run_eval(
            small_store, args["ref"], args["reference_ref"], args["metrics"], args["selection"]
        )
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_artifact_without_motion_is_refused(small_store: ArtifactStore) -> None:
    art, _ = run_eval(small_store, "motion:g1", "motion:g1", ["fid"])
    with pytest.raises(InputError, match="hold no motion"):
        run_eval(small_store, art.ref, "motion:g1", ["fid"])
    with pytest.raises(InputError, match="holds no motion"):
        run_eval(small_store, "motion:g1", art.ref, ["fid"])
    write_artifact(small_store, "empty", {})
    with pytest.raises(InputError, match="holds no motion"):
        run_eval(small_store, "motion:empty", "motion:g1", ["fid"])


def test_empty_store_has_nothing_to_evaluate(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no artifact"):
        run_eval(ArtifactStore(tmp_path / "store"), None, None, ["fid"])


def test_mismatched_profiles_are_refused(small_store: ArtifactStore, kin: Any) -> None:
    write_artifact(small_store, "h1", {"walk1": _h1_like(clip(kin, 3, "walk1"))})
    with pytest.raises(InputError, match="mismatched robot profiles"):
        run_eval(small_store, "motion:h1", "motion:g1", ["fid"])
    fewer = clip(kin, 3, "walk3")
    fewer = dataclasses.replace(
        fewer, joint_names=fewer.joint_names[:-1], joint_pos=fewer.joint_pos[:, :-1]
    )
    write_artifact(small_store, "cut", {"walk3": fewer})
    with pytest.raises(InputError, match="mismatched robot profiles"):
        run_eval(small_store, "motion:cut", "motion:g1", ["dtw"])


def test_too_few_frames_are_refused(small_store: ArtifactStore, kin: Any) -> None:
    write_artifact(small_store, "blip", {"blip": clip(kin, 3, "blip").slice(0, 1)})
    with pytest.raises(InputError, match="frame"):
        run_eval(small_store, "motion:blip", "motion:g1", ["fid"])
    with pytest.raises(InputError, match="frame"):
        run_eval(small_store, "motion:g1", "motion:blip", ["dtw"])


def test_reference_shorter_than_a_segment_is_refused(small_store: ArtifactStore, kin: Any) -> None:
    write_artifact(small_store, "short", {"short": clip(kin, 3, "short").slice(0, 300)})
    with pytest.raises(InputError, match="--segment-seconds"):
        run_eval(small_store, "motion:g1", "motion:short", ["dtw"])
    art, _ = run_eval(
        small_store, "motion:g1", "motion:short", ["dtw"], protocol=Protocol(segment_seconds=5.0)
    )
    assert math.isfinite(art.manifest.metrics["JDTW"])
    assert art.manifest.metrics["dtw_reference_clips_used"] == 1
    assert art.manifest.metrics["dtw_reference_frames_skipped"] == 0


# --------------------------------------------------------------------------- real data

REAL_CLIP = "100style_Neutral_FW_first1200"


def _refk(kin: Any, motion: Motion, joints: np.ndarray, reverse: bool = False) -> Motion:
    """``motion`` with other joint angles (optionally time-reversed), keypoints by FK."""
    from gmpctl.retarget.kinematics import Pose, point_positions, quat_to_rotation

    pos, quat = motion.base_pos, motion.base_quat
    contact = motion.foot_contact
    if reverse:
        pos, quat, contact = pos[::-1].copy(), quat[::-1].copy(), contact[::-1].copy()
    keypoints = point_positions(kin.tree, Pose(pos, quat_to_rotation(quat), joints), kin.keypoints)
    lin, ang = finite_difference_velocities(pos, quat, motion.fps)
    return dataclasses.replace(
        motion,
        base_pos=pos,
        base_quat=quat,
        joint_pos=joints,
        keypoint_pos=keypoints,
        base_lin_vel=lin,
        base_ang_vel=ang,
        foot_contact=contact,
    )


@pytest.fixture(scope="module")
def retargeted(tmp_path_factory: pytest.TempPathFactory, kin: Any) -> ArtifactStore:
    """The FW walk of 100STYLE and its mirror retargeted to the G1 (motion:g1), and
    motion:probe with that walk as is, with frozen legs and time-reversed."""
    from gmpctl.retarget.stage import RetargetConfig, retarget_file

    store = ArtifactStore(tmp_path_factory.mktemp("real") / "store")
    bvh = REPO / "data" / "mocap" / f"{REAL_CLIP}.bvh"
    results = retarget_file(str(bvh), RetargetConfig())
    g1 = write_artifact(store, "g1", {r.name: r.motion for r in results})
    walk = results[0].motion
    frozen = walk.joint_pos.copy()
    frozen[:, LEGS] = frozen[:, LEGS].mean(axis=0)
    probes = {
        "real": walk,
        "frozen": _refk(kin, walk, frozen),
        "reversed": _refk(kin, walk, walk.joint_pos[::-1].copy(), reverse=True),
    }
    write_artifact(store, "probe", probes, inputs=[g1])
    return store


def test_real_retargeted_walk_against_itself_and_its_mirror(retargeted: ArtifactStore) -> None:
    self_art, _ = run_eval(retargeted, "motion:g1", "motion:g1", ["fid", "dtw"])
    assert self_art.manifest.metrics["JFID"] == pytest.approx(0.0, abs=1e-8)
    assert self_art.manifest.metrics["KFID"] == pytest.approx(0.0, abs=1e-8)
    assert self_art.manifest.metrics["JDTW"] == 0.0 and self_art.manifest.metrics["KDTW"] == 0.0
    scores = {}
    for probe in ("real", "frozen", "reversed"):
        sel = ClipSelection(clips=(probe,), reference_clips=(f"{REAL_CLIP}-mirror",))
        art, _ = run_eval(retargeted, "motion:probe", None, ["fid", "dtw"], sel)
        scores[probe] = figures(art)
    real, frozen, rev = scores["real"], scores["frozen"], scores["reversed"]
    for key in ("JFID", "KFID", "JDTW", "KDTW"):
        assert math.isfinite(real[key]) and real[key] > 0, key
    # legs frozen: clearly off the walk's joint and keypoint distributions
    assert frozen["JFID"] > 1.5 * real["JFID"] and frozen["KFID"] > 1.5 * real["KFID"], scores
    # reversal keeps the frame distribution (FID is order-blind) but not the time course
    assert rev["JFID"] == pytest.approx(real["JFID"], rel=1e-6)
    assert rev["JDTW"] > real["JDTW"], scores
