"""``gmpctl play --viewer``: without a display it is a one-line input error (exit 2) that
writes nothing; it runs policies only and excludes the writing options."""

from __future__ import annotations

from pathlib import Path

import pytest

from gmpctl.core.store import Artifact, ArtifactStore
from helpers import gmpctl, one_json

TINY = ("--max-iterations", "2", "--num-envs", "8", "--threads", "1")
HEADLESS = {"DISPLAY": "", "WAYLAND_DISPLAY": ""}


@pytest.fixture(scope="module")
def store(command_store: tuple[ArtifactStore, Artifact]) -> Path:
    return command_store[0].root


@pytest.fixture(scope="module")
def policy_ref(store: Path) -> str:
    res = gmpctl("train", *TINY, "--json", store=store)
    assert res.returncode == 0, res.stderr
    return str(one_json(res.stdout)["ref"])


def _artifacts(store: Path) -> set[str]:
    return {a.manifest.id for a in ArtifactStore(store).artifacts()}


def test_no_display_exits_2_with_one_line(store: Path, policy_ref: str) -> None:
    before = _artifacts(store)
    res = gmpctl("play", policy_ref, "--viewer", "--json", store=store, env=HEADLESS)
    assert res.returncode == 2, res.stderr
    body = one_json(res.stdout)
    assert body["ok"] is False
    error = body["error"]
    assert error.startswith("gmpctl play --viewer: no display") and "--video" in error
    assert "\n" not in error and "Traceback" not in res.stderr
    assert _artifacts(store) == before  # no rollout artifact, nothing half-written
    human = gmpctl("play", policy_ref, "--viewer", "--command", "0.5", store=store, env=HEADLESS)
    assert human.returncode == 2 and "no display" in human.stderr
    assert len(human.stderr.strip().splitlines()) == 1


def test_viewer_needs_a_policy(store: Path) -> None:
    command_ref = ArtifactStore(store).artifacts("command")[0].ref
    res = gmpctl("play", command_ref, "--viewer", "--json", store=store, env=HEADLESS)
    assert res.returncode == 2
    assert "--viewer runs a policy artifact" in one_json(res.stdout)["error"]


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (("--video", "x.mp4"), "--video"),
        (("--mcap", "x.mcap", "--seconds", "2"), "--mcap, --seconds"),
        (("--schedule", "0:0,0,0; 2:1,0,0"), "--schedule"),
    ],
)
def test_viewer_excludes_the_writing_options(
    store: Path, policy_ref: str, tmp_path: Path, args: tuple[str, ...], named: str
) -> None:
    res = gmpctl("play", policy_ref, "--viewer", *args, "--json", store=store, cwd=tmp_path)
    assert res.returncode == 2
    assert named in one_json(res.stdout)["error"]
    assert list(tmp_path.iterdir()) == []
