"""``gmpctl profiles check``: a skeleton profile against a BVH file, right and wrong."""

from __future__ import annotations

import json
import re
from pathlib import Path

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.skeleton_profile import load_skeleton_profile
from gmpctl.retarget.profile_check import check_profile
from helpers import gmpctl

REPO = Path(__file__).resolve().parents[2]
CLIP = REPO / "data" / "mocap" / "cmu_daz_16_36.bvh"
STYLE = REPO / "data" / "mocap" / "100style_Neutral_FW_first1200.bvh"
ROBOT = load_robot_profile("unitree_g1")


def _edited(tmp_path: Path, **change: str) -> Path:
    text = (REPO / "profiles" / "skeletons" / "cmu_daz.toml").read_text()
    for key, value in change.items():
        text, n = re.subn(rf'(?m)^{key} = ".*"$', f'{key} = "{value}"', text)
        assert n == 1, key
    path = tmp_path / "edited.toml"
    path.write_text(text)
    return path


def test_shipped_profiles_fit_their_files_and_the_image_is_written(tmp_path: Path) -> None:
    for name, clip in (("cmu_daz", CLIP), ("100style", STYLE)):
        image = tmp_path / f"{name}.png"
        report = check_profile(load_skeleton_profile(name), clip, ROBOT, image).to_dict()
        assert report["ok"], report["problems"]
        axes = report["axes"]
        assert axes["up_detected"].lstrip("+") == axes["up_axis"]
        lengths = report["bone_lengths_m"]
        assert 0.3 < lengths["left_thigh"] < 0.6 and lengths["left_thigh"] == lengths["right_thigh"]
        assert 1.2 < report["rest_height_m"] < 2.0
        assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_wrong_forward_axis_is_named(tmp_path: Path) -> None:
    wrong = load_skeleton_profile(_edited(tmp_path, forward_axis="-z"))
    report = check_profile(wrong, CLIP, ROBOT)
    assert report.figures["axes"]["forward_detected"] == "+z"
    assert any("forward_axis is '-z'" in p for p in report.problems)


def test_swapped_legs_fail_the_check_with_exit_2(tmp_path: Path) -> None:
    text = (REPO / "profiles" / "skeletons" / "cmu_daz.toml").read_text()
    joints = dict(re.findall(r'(?m)^(\w+) = "(.*)"$', text))
    change = {}
    for j in ("hip", "knee", "ankle", "toe"):
        change[f"left_{j}"], change[f"right_{j}"] = joints[f"right_{j}"], joints[f"left_{j}"]
    res = gmpctl(
        "profiles", "check", str(_edited(tmp_path, **change)), "--bvh", str(CLIP), "--json"
    )
    assert res.returncode == 2, res.stderr
    body = json.loads(res.stdout)
    assert body["ok"] is False and body["side_share_legs"] < 0.1
    assert body["rest_left_on_left"] == {
        "hip": False,
        "shoulder": True,
        "ankle": False,
        "wrist": True,
    }
    assert any("left_hip lie on the right" in p for p in body["problems"])


def test_a_missing_bvh_is_one_line_exit_2(tmp_path: Path) -> None:
    res = gmpctl("profiles", "check", "cmu_daz", "--bvh", str(tmp_path / "none.bvh"))
    assert res.returncode == 2 and "none.bvh" in res.stderr and "Traceback" not in res.stderr
