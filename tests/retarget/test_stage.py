"""The retarget stage end to end: artifact layout, JSON contract, determinism, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.store import TMP_DIR, ArtifactStore
from gmpctl.retarget.stage import RetargetConfig, run_retarget
from helpers import gmpctl

REPO = Path(__file__).resolve().parents[2]
SHORT_CLIP = REPO / "data" / "mocap" / "cmu_daz_16_36.bvh"  # the shortest sample (a jog)


@pytest.fixture(scope="module")
def retargeted(tmp_path_factory: pytest.TempPathFactory):
    store = ArtifactStore(tmp_path_factory.mktemp("store"))
    art, reused = run_retarget([str(SHORT_CLIP)], RetargetConfig(), store)
    return store, art, reused


def test_artifact_holds_clip_and_mirror(retargeted) -> None:
    _, art, reused = retargeted
    assert not reused
    motions = load_motions(art)
    assert sorted(motions) == ["cmu_daz_16_36", "cmu_daz_16_36-mirror"]
    clip = motions["cmu_daz_16_36"]
    assert clip.fps == 50.0 and clip.joint_pos.shape[1] == 21
    assert clip.metadata["profile"] == "unitree_g1"
    m = art.manifest.metrics
    assert m["clips"] == 2 and m["frames"] == sum(x.n_frames for x in motions.values())
    assert m["worst"]["joint_limit_violations"] == 0
    assert set(m["per_clip"]) == set(motions)
    source = art.manifest.config["sources"][0]
    assert source["file"] == SHORT_CLIP.name and source["skeleton"] == "cmu_daz"
    assert len(source["sha256"]) == 64 and len(source["skeleton_sha256"]) == 64


def test_rerun_is_reused(retargeted) -> None:
    store, art, _ = retargeted
    again, reused = run_retarget([str(SHORT_CLIP)], RetargetConfig(), store)
    assert reused and again.manifest.id == art.manifest.id


def test_joint_trajectories_are_byte_identical_across_runs(retargeted, tmp_path: Path) -> None:
    _, art, _ = retargeted
    other, _ = run_retarget([str(SHORT_CLIP)], RetargetConfig(), ArtifactStore(tmp_path))
    a, b = load_motions(art), load_motions(other)
    for clip in a:
        assert a[clip].joint_pos.tobytes() == b[clip].joint_pos.tobytes()
        assert a[clip].base_pos.tobytes() == b[clip].base_pos.tobytes()


def test_one_task_per_file_gives_the_clips_of_one_task_per_clip(retargeted, tmp_path: Path) -> None:
    # two files on one worker: one task per file (clip and mirror from one preprocessing);
    # the fixture's single file: one task per output clip. Same clips, in input order.
    from gmpctl.retarget.stage import _tasks

    _, art, _ = retargeted
    copy = tmp_path / "copy_16_36.bvh"
    copy.write_bytes(SHORT_CLIP.read_bytes())
    paths = [SHORT_CLIP, copy]
    assert [t[2] for t in _tasks(paths, RetargetConfig(), tmp_path, workers=1)] == ["both"] * 2
    assert [t[2] for t in _tasks(paths, RetargetConfig(), tmp_path, workers=2)] == [
        "original",
        "mirror",
    ] * 2
    both, _ = run_retarget([str(p) for p in paths], RetargetConfig(), ArtifactStore(tmp_path / "s"))
    assert list(both.manifest.metrics["per_clip"]) == [
        "cmu_daz_16_36",
        "cmu_daz_16_36-mirror",
        "copy_16_36",
        "copy_16_36-mirror",
    ]
    a, b = load_motions(art), load_motions(both)
    for clip in a:
        assert a[clip].joint_pos.tobytes() == b[clip].joint_pos.tobytes()
        assert b[clip.replace("cmu_daz", "copy")].joint_pos.tobytes() == a[clip].joint_pos.tobytes()


def test_config_change_changes_id(retargeted, tmp_path: Path) -> None:
    _, art, _ = retargeted
    cfg = RetargetConfig(mirror=False)
    other, _ = run_retarget([str(SHORT_CLIP)], cfg, ArtifactStore(tmp_path))
    assert other.manifest.id != art.manifest.id
    assert list(load_motions(other)) == ["cmu_daz_16_36"]


def test_mirror_is_left_right_symmetric(retargeted) -> None:
    _, art, _ = retargeted
    motions = load_motions(art)
    clip, mir = motions["cmu_daz_16_36"], motions["cmu_daz_16_36-mirror"]
    # the mirror walks the same way forward, on the other side of the x axis
    assert np.allclose(clip.base_pos[:, 0], mir.base_pos[:, 0], atol=0.05)
    assert np.allclose(clip.base_pos[:, 1], -mir.base_pos[:, 1], atol=0.05)
    assert np.array_equal(clip.foot_contact[:, ::-1], mir.foot_contact)


def test_cli_json_contract(tmp_path: Path) -> None:
    res = gmpctl("retarget", str(SHORT_CLIP), "--no-mirror", "--json", store=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == 1
    body = json.loads(lines[0])
    for key in ("ref", "id", "frames", "wall_seconds", "frames_per_second", "per_clip", "worst"):
        assert key in body
    assert body["ref"] == "motion:unitree_g1@v1" and body["clips"] == 1
    assert body["per_clip"]["cmu_daz_16_36"]["joint_limit_violations"] == 0


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda d: str(d / "missing.bvh"), "no such file"),
        (lambda d: _write(d / "notes.bvh", "just some text\n"), "notes.bvh"),
        (lambda d: _write(d / "image.bvh", "\x89PNG\r\n\x1a\n"), "image.bvh"),
    ],
)
def test_bad_input_exits_2_and_leaves_nothing(tmp_path: Path, make, needle: str) -> None:
    bad = make(tmp_path)
    store = tmp_path / "store"
    res = gmpctl("retarget", str(SHORT_CLIP), bad, "--workers", "1", store=store)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.stderr
    assert ArtifactStore(store).artifacts() == []
    assert not (store / TMP_DIR).exists() or not any((store / TMP_DIR).iterdir())


def test_unknown_profile_exits_2(tmp_path: Path) -> None:
    res = gmpctl("retarget", str(SHORT_CLIP), "--profile", "nao", store=tmp_path)
    assert res.returncode == 2 and "nao" in res.stderr


def test_bad_config_file_exits_2(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[solver]\nalfa = 2.0\n")
    res = gmpctl("retarget", str(SHORT_CLIP), "--config", str(cfg), store=tmp_path)
    assert res.returncode == 2 and "alfa" in res.stderr


def _write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


def test_unknown_skeleton_exits_2_and_says_how_to_fix(tmp_path: Path) -> None:
    bvh = tmp_path / "robot_arm.bvh"
    bvh.write_text(
        "HIERARCHY\nROOT Base\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "  JOINT Link\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\n"
        "MOTION\nFrames: 2\nFrame Time: 0.02\n0 0 0 0 0 0\n0 0 0 0 0 0\n"
    )
    res = gmpctl("retarget", str(bvh), store=tmp_path / "store")
    assert res.returncode == 2
    line = res.stderr.strip()
    assert "Base" in line and "Link" in line and "--skeleton" in line and "\n" not in line


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_killing_retarget_kills_its_workers(tmp_path: Path) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    from conftest import SAMPLE_MOCAP

    clips = [str(p) for p in sorted(SAMPLE_MOCAP.glob("*.bvh"))]
    env = {**os.environ, "GMPCTL_STORE": str(tmp_path / "store")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "gmpctl", "retarget", *clips, "--workers", "2"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    deadline = time.monotonic() + 60
    while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
        workers = _children(proc.pid)
    assert len(workers) >= 2, "the pool never started"
    time.sleep(0.5)  # the workers' start-up (and its death signal request) has run
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    alive = workers
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [w for w in workers if Path(f"/proc/{w}").exists() and "Z" not in _state(w)]
    assert not alive, f"workers {alive} outlived their parent"


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1].split()[0]
    except (OSError, IndexError):
        return "Z"
