"""gmpctl play: kinematic replay of a motion clip to mp4 and MCAP."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.motion import Motion
from gmpctl.core.motion_artifact import clip_path
from gmpctl.core.motionlog import read_motion, write_motion
from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore
from helpers import gmpctl as run_gmpctl


def _standing(frames: int = 10) -> Motion:
    profile = load_robot_profile("unitree_g1")
    k = len(profile.keypoints)
    base = np.tile([0.0, 0.0, profile.default_pose.base_height], (frames, 1))
    return Motion(
        fps=50.0,
        joint_names=tuple(profile.joints.active),
        keypoint_names=tuple(profile.keypoints),
        foot_names=("left_foot", "right_foot"),
        base_pos=base,
        base_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        joint_pos=np.tile(profile.default_joint_positions(), (frames, 1)),
        base_lin_vel=np.zeros((frames, 3)),
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=np.zeros((frames, k, 3)),
        foot_contact=np.ones((frames, 2), dtype=bool),
        metadata={"profile": profile.name},
    )


@pytest.fixture
def store(tmp_path: Path) -> ArtifactStore:
    st = ArtifactStore(tmp_path / "store")
    plan = st.plan(kind="motion", name="stand", stage="test", stage_version=1, config={})
    with st.draft(plan) as draft:
        write_motion(draft.file(clip_path("stand")), _standing())
    return st


def gmpctl(*args: str, store: ArtifactStore) -> subprocess.CompletedProcess[str]:
    return run_gmpctl(*args, store=store.root, env={"MUJOCO_GL": "egl"})


def test_play_writes_video_and_mcap(store: ArtifactStore, tmp_path: Path) -> None:
    video, log = tmp_path / "stand.mp4", tmp_path / "stand.mcap"
    res = gmpctl(
        "play",
        "motion:stand",
        "--video",
        str(video),
        "--mcap",
        str(log),
        "--seconds",
        "0.1",
        "--width",
        "64",
        "--height",
        "64",
        "--json",
        store=store,
    )
    assert res.returncode == 0, res.stderr
    body = json.loads(res.stdout)
    assert body["frames"] == 5 and body["clip"] == "stand"
    assert video.stat().st_size > 0 and not (tmp_path / "stand.part.mp4").exists()
    assert read_motion(log).n_frames == 5
    # 25 fps from a 50 Hz clip: frames 0, 2, 4, played in real time
    assert body["video_frames"] == 3 == _video_frames(video)
    assert _video_fps(video) == pytest.approx(25.0)


@pytest.mark.parametrize(("fps", "frames"), [(50.0, 10), (10.0, 2)])
def test_video_fps_sets_the_stride(
    store: ArtifactStore, tmp_path: Path, fps: float, frames: int
) -> None:
    video = tmp_path / "stand.mp4"
    res = gmpctl(
        "play", "motion:stand", "--video", str(video), "--video-fps", str(fps),
        "--width", "32", "--height", "32", "--json", store=store,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["video_frames"] == frames == _video_frames(video)
    assert _video_fps(video) == pytest.approx(50.0 / round(50.0 / fps))


def _video_frames(path: Path) -> int:
    import imageio.v2 as imageio

    with imageio.get_reader(path) as reader:
        return sum(1 for _ in reader)


def _video_fps(path: Path) -> float:
    import imageio.v2 as imageio

    with imageio.get_reader(path) as reader:
        return float(reader.get_meta_data()["fps"])


def test_play_needs_an_output(store: ArtifactStore) -> None:
    res = gmpctl("play", "motion:stand", store=store)
    assert res.returncode == 2 and "--video" in res.stderr


def test_play_unknown_clip_exits_2(store: ArtifactStore, tmp_path: Path) -> None:
    res = gmpctl(
        "play", "motion:stand", "--clip", "walk", "--mcap", str(tmp_path / "x.mcap"), store=store
    )
    assert res.returncode == 2 and "walk" in res.stderr and "stand" in res.stderr


def test_video_needs_mp4_suffix(store: ArtifactStore, tmp_path: Path) -> None:
    res = gmpctl("play", "motion:stand", "--video", str(tmp_path / "x.avi"), store=store)
    assert res.returncode == 2 and ".mp4" in res.stderr


def test_config_file_sets_what_to_play_and_flags_win(store: ArtifactStore, tmp_path: Path) -> None:
    cfg = tmp_path / "play.toml"
    cfg.write_text("seconds = 0.1\nwidth = 32\nheight = 32\nvideo_fps = 50.0\n")
    video = tmp_path / "stand.mp4"
    args = ("play", "motion:stand", "--video", str(video), "--config", str(cfg), "--json")
    res = gmpctl(*args, store=store)
    assert res.returncode == 0, res.stderr
    body = json.loads(res.stdout)
    assert body["frames"] == 5 and body["video_frames"] == 5 == _video_frames(video)
    res = gmpctl(*args, "--seconds", "0.06", store=store)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["frames"] == 3


def test_config_file_with_a_bad_value_exits_2(store: ArtifactStore, tmp_path: Path) -> None:
    cfg = tmp_path / "play.toml"
    cfg.write_text("width = 4\n")
    res = gmpctl("play", "motion:stand", "--mcap", str(tmp_path / "x.mcap"), "--config", str(cfg),
                 store=store)  # fmt: skip
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "width" in lines[0], res.stderr
    assert not (tmp_path / "x.mcap").exists()
