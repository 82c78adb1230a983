"""Quality gates: thresholds on the figures, and the skeleton-mapping checks on real clips
and on deliberately wrong skeleton profiles (legs swapped, collar mapped as shoulder)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.store import ArtifactStore
from gmpctl.retarget.gates import GATES, flags, mapping_figures
from gmpctl.retarget.preprocess import preprocess_clip
from helpers import edited_skeleton, gmpctl, swapped_legs

REPO = Path(__file__).resolve().parents[2]
SHORT_CLIP = REPO / "data" / "mocap" / "cmu_daz_16_36.bvh"
STYLE_CLIP = REPO / "data" / "mocap" / "100style_Neutral_FW_first1200.bvh"
PROFILE = load_robot_profile("unitree_g1")


def _mapping(path: Path, skeleton: Path | None = None) -> dict:
    human = preprocess_clip(path, PROFILE, skeleton).human
    return mapping_figures(human.positions, human.joints)


@pytest.mark.parametrize("clip", [SHORT_CLIP, STYLE_CLIP])
def test_real_clips_pass_the_mapping_checks(clip: Path) -> None:
    fig = _mapping(clip)
    assert fig["side_share_legs"] >= 0.95 and fig["side_share_arms"] >= 0.95
    assert fig["proportion_error"] < 0.2, fig["proportions"]
    assert flags(fig) == []


def test_swapped_legs_are_detected_from_the_data(tmp_path: Path) -> None:
    fig = _mapping(SHORT_CLIP, swapped_legs(tmp_path))
    assert fig["side_share_legs"] < 0.1 and fig["side_share_arms"] >= 0.95
    assert [f.split(" ", 1)[0] for f in flags(fig)] == ["side_share_legs"]


def test_collar_mapped_as_shoulder_is_flagged(tmp_path: Path) -> None:
    wrong = edited_skeleton(tmp_path, {"left_shoulder": "lCollar", "right_shoulder": "rCollar"})
    fig = _mapping(SHORT_CLIP, wrong)
    assert fig["shoulder_width"] < 0.4 and fig["side_share_arms"] >= 0.95
    assert [f.split(" ", 1)[0] for f in flags(fig)] == ["shoulder_width"]


def test_flags_name_the_figure_its_value_and_the_threshold() -> None:
    good = {g.figure: (g.limit * 0.5 if g.upper else 1.0) for g in GATES}
    assert flags(good) == []
    bad = {**good, "foot_skate": {"left": 0.001, "right": 0.02, "max": 0.02}}
    (only,) = flags(bad)
    assert only.startswith("foot_skate 0.02 m/s (expected <= 0.005)")
    assert flags({**good, "float": {"left": math.nan, "right": 0.0, "max": math.nan}}) == []
    assert flags({"bone_cosine": 0.665})[0].startswith("bone_cosine 0.665 (expected >= 0.95)")


def test_strict_exits_2_and_commits_nothing_while_a_plain_run_flags(tmp_path: Path) -> None:
    wrong = str(swapped_legs(tmp_path))
    args = ("retarget", str(SHORT_CLIP), "--no-mirror", "--workers", "1", "--skeleton", wrong)
    strict = gmpctl(*args, "--strict", store=tmp_path / "strict")
    assert strict.returncode == 2, strict.stderr
    line = strict.stderr.strip()
    assert "\n" not in line and "legs look swapped" in line and "nothing was committed" in line
    assert ArtifactStore(tmp_path / "strict").artifacts() == []
    plain = gmpctl(*args, "--json", store=tmp_path / "plain")
    assert plain.returncode == 0, plain.stderr
    body = json.loads(plain.stdout)
    assert any("side_share_legs" in f for f in body["flagged"]["cmu_daz_16_36"])
    assert "warning: cmu_daz_16_36 misses the quality gates" in plain.stderr
    again = gmpctl(*args, "--strict", store=tmp_path / "plain")  # the existing artifact
    assert again.returncode == 2 and "in the existing motion:" in again.stderr
