"""The retarget gait figures on hand-computed values, and the rolling feet they measure on
a real clip (heel lift-off timing, toe swing, pelvis path and smoothness)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.robot_profile import load_robot_profile
from gmpctl.retarget.config import SolverConfig
from gmpctl.retarget.gait_quality import (
    accel_rms,
    gait_figures,
    paired_delays,
    path_length,
    rise_above_stance,
    upward_crossings,
)
from gmpctl.retarget.kinematics import load_robot_kinematics
from gmpctl.retarget.preprocess import preprocess_clip
from gmpctl.retarget.preprocess.contacts import raised_in_contact, rolling_phases
from gmpctl.retarget.quality import quality_figures
from gmpctl.retarget.solver import retarget_clip

CLIP = Path(__file__).resolve().parents[2] / "data" / "mocap" / "cmu_daz_07_03.bvh"


def test_rise_crossings_and_pairs() -> None:
    contact = np.array([True, True, True, False, False, False])
    z = np.array([0.10, 0.11, 0.12, 0.15, 0.11, 0.13])
    assert rise_above_stance(z, contact) == pytest.approx(z - 0.11)
    assert np.isnan(rise_above_stance(z, contact & False)).all()
    rise = np.array([0.0, 0.01, 0.03, 0.01, 0.025, 0.02])
    assert upward_crossings(rise, 0.02).tolist() == [2, 4]
    # 10 -> 12 (+2); 50 -> nearest 70 is 20 frames away: unpaired; 90 -> 88 (-2)
    assert paired_delays(np.array([10, 50, 90]), np.array([12, 70, 88]), 15) == [2, -2]
    assert paired_delays(np.array([10]), np.zeros(0, dtype=np.int64), 15) == []


def test_path_length_and_accel_rms() -> None:
    t = np.arange(11) / 10.0
    line = np.stack([t, 0 * t, 0 * t], axis=1)
    assert path_length(line) == pytest.approx(1.0)
    assert accel_rms(line, 10.0) == pytest.approx(0.0, abs=1e-9)
    parabola = np.stack([t**2, 0 * t, 0 * t], axis=1)  # x'' = 2 m/s^2
    assert accel_rms(parabola, 10.0) == pytest.approx(2.0)


def test_raised_in_contact_marks_heel_off_only_in_contact() -> None:
    z = np.full((20, 1), 0.08)
    z[10:, 0] += 0.002 * np.arange(10)  # the heel peels 2 mm a frame from frame 10
    contact = np.zeros((20, 1), dtype=np.bool_)
    contact[:17] = True  # toe-off at 17
    raised = raised_in_contact(z, contact, 0.005)
    # level 0.08 (25th percentile); above 0.085 from frame 13 (0.086); contact ends at 17
    assert np.flatnonzero(raised[:, 0]).tolist() == [13, 14, 15, 16]
    assert not raised_in_contact(z, contact, 0.0).any()


@pytest.fixture(scope="module")
def solved() -> dict[str, dict]:
    profile = load_robot_profile("unitree_g1")
    robot = load_robot_kinematics(profile)
    human = preprocess_clip(CLIP, profile).human
    out = {}
    for name, rise in (("rolling", SolverConfig().rolling_foot_rise), ("flat", 0.0)):
        traj = retarget_clip(human, robot, SolverConfig(rolling_foot_rise=rise))
        rolling = rolling_phases(human.positions, human.joints, human.contacts, rise)
        out[name] = {
            **gait_figures(human, traj),
            "quality": quality_figures(human, traj, profile, rolling),
        }
    return out


def test_rolling_feet_lift_the_heel_with_the_human(solved: dict[str, dict]) -> None:
    rolling, flat = solved["rolling"], solved["flat"]
    # flat feet until toe-off: the heel lifts 5+ frames after the human's
    assert flat["heel_lift_off_delay"] >= 4
    assert abs(rolling["heel_lift_off_delay"]) <= 3
    assert rolling["heel_lift_offs"] >= 4
    assert rolling["toe_swing_ratio"] >= 0.7
    assert 0.9 <= rolling["base_path_ratio"] <= 1.1
    assert rolling["base_accel_ratio"] <= 1.5
    q = rolling["quality"]
    assert q["foot_skate"]["max"] <= 0.005 and q["float"]["max"] <= 0.002
    assert q["penetration"] == 0.0 and q["joint_limit_violations"] == 0
    assert q["bone_cosine"] >= 0.95
