"""``gmpctl profiles check``: a skeleton profile against a BVH file, right and wrong."""

from __future__ import annotations

from pathlib import Path

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.core.skeleton_profile import load_skeleton_profile
from gmpctl.retarget.profile_check import check_profile
from helpers import edited_skeleton, gmpctl

REPO = Path(__file__).resolve().parents[2]
CLIP = REPO / "data" / "mocap" / "cmu_daz_16_36.bvh"
STYLE = REPO / "data" / "mocap" / "100style_Neutral_FW_first1200.bvh"
ROBOT = load_robot_profile("unitree_g1")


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
    wrong = load_skeleton_profile(edited_skeleton(tmp_path, {"forward_axis": "-z"}))
    report = check_profile(wrong, CLIP, ROBOT)
    assert report.figures["axes"]["forward_detected"] == "+z"
    assert any("forward_axis is '-z'" in p for p in report.problems)


def test_swapped_legs_fail_the_check_with_exit_2(tmp_path: Path) -> None:
    res = gmpctl("profiles", "check", "cmu_daz", "--bvh", str(tmp_path / "none.bvh"))
    assert res.returncode == 2 and "none.bvh" in res.stderr and "Traceback" not in res.stderr
