"""The gait sources against hand-computed values."""

from __future__ import annotations

import math

import pytest
import torch

from gmpctl.core.features import FeatureLayout
from gmpctl.locomotion import gait

LAYOUT = FeatureLayout(
    joint_names=("j0",),
    keypoint_names=("pelvis", "left_foot", "right_foot"),
    foot_names=("left_foot", "right_foot"),
    fps=50.0,
)
SOLE = torch.tensor([0.035, 0.035])


def frame(height: float, left_z: float, right_z: float, right_vx: float) -> torch.Tensor:
    raw = torch.zeros(1, LAYOUT.dim)
    s = LAYOUT.slices
    raw[0, s["height"]] = height
    raw[0, s["v_base"]] = torch.tensor([1.0, 0.0, 0.0])
    p = raw[0, s["p_key"]].view(3, 3)
    p[1, 2], p[2, 2] = left_z - height, right_z - height
    v = raw[0, s["v_key"]].view(3, 3)
    v[1, 0] = -1.0  # left foot still in the world (keypoint minus base velocity)
    v[2, 0] = right_vx - 1.0
    return raw


def test_reference_gait_reads_contacts_and_heights_off_the_keypoints() -> None:
    # left foot: sole 5 mm up and still -> contact; right: 10 cm up, moving 2 m/s -> swing
    raw = frame(0.75, 0.035 + 0.005, 0.035 + 0.10, 2.0)
    contact, height = gait.reference_gait(LAYOUT, raw, (1, 2), SOLE)
    assert contact.tolist() == [[True, False]]
    torch.testing.assert_close(height, torch.tensor([[0.005, 0.10]]), atol=1e-6, rtol=0)
    # a low foot that moves fast (sliding into a touchdown) is not in contact
    raw = frame(0.75, 0.04, 0.04, 2.0)
    contact, _ = gait.reference_gait(LAYOUT, raw, (1, 2), SOLE)
    assert contact.tolist() == [[True, False]]


def test_reference_gait_counts_a_foot_on_its_toe_as_in_contact_with_toes() -> None:
    layout = FeatureLayout(
        joint_names=("j0",),
        keypoint_names=("pelvis", "left_foot", "right_foot", "left_toe", "right_toe"),
        foot_names=("left_foot", "right_foot"),
        fps=50.0,
    )
    raw = torch.zeros(1, layout.dim)
    s = layout.slices
    raw[0, s["height"]] = 0.75
    p = raw[0, s["p_key"]].view(5, 3)
    # heel-off: both ankles 6 cm above their flat-foot height, still; the left toe on the
    # floor and still, the right toe 4 cm up (the foot has left the floor)
    p[1, 2] = p[2, 2] = 0.035 + 0.06 - 0.75
    p[3, 2], p[4, 2] = 0.002 - 0.75, 0.04 - 0.75
    raw[0, s["v_key"]].view(5, 3)[:, 0] = -raw[0, s["v_base"]][0]  # everything still
    ankle_only, height = gait.reference_gait(layout, raw, (1, 2), SOLE)
    assert ankle_only.tolist() == [[False, False]]
    with_toes, height_toes = gait.reference_gait(layout, raw, (1, 2), SOLE, (3, 4))
    assert with_toes.tolist() == [[True, False]]
    torch.testing.assert_close(height_toes, height)  # the height target stays the foot's
    # a toe on the floor that moves fast (the foot sliding) is not a contact
    raw[0, s["v_key"]].view(5, 3)[3, 0] = 2.0
    assert gait.reference_gait(layout, raw, (1, 2), SOLE, (3, 4))[0].tolist() == [[False, False]]


def test_clock_gait_alternates_with_a_sine_swing() -> None:
    t = torch.tensor([0.0, 0.44, 0.6, 0.6])
    moving = torch.tensor([True, True, True, False])
    contact, height = gait.clock_gait(t, moving)
    # phase 0: left stance, right at 0.5 (stance); 0.55: left lifts; 0.75: left mid-swing
    assert contact.tolist() == [[True, True], [False, True], [False, True], [True, True]]
    apex = 0.08 * math.sin(math.pi * 0.2 / 0.45)
    assert height[2, 0].item() == pytest.approx(apex, rel=1e-5)
    assert height[3].tolist() == [0.0, 0.0]  # standing command: both feet down
    assert height[0].tolist() == [0.0, 0.0]


def test_match_and_height_kernels() -> None:
    c = torch.tensor([[True, False], [True, True]])
    r = torch.tensor([[True, True], [True, True]])
    assert gait.contact_match(c, r).tolist() == [0.5, 1.0]
    h = torch.tensor([[0.05, 0.0]])
    k = gait.foot_height_kernel(h, torch.zeros(1, 2), 0.0025)
    assert k.item() == pytest.approx(math.exp(-1.0), rel=1e-5)


def test_timing_mismatch_counts_out_of_phase_events_only() -> None:
    # per environment (rows): left foot, right foot
    last = torch.tensor([[True, True], [True, False], [False, False], [False, True]])
    now = torch.tensor([[False, True], [False, True], [True, True], [True, True]])
    target = torch.tensor([[True, True], [False, False], [True, False], [True, True]])
    seen = torch.tensor([[True, True], [True, True], [True, False], [True, True]])
    m = gait.timing_mismatch(now, last, target, seen)
    # 0: left lifts off while its gait foot stands (1); right stays down (0)
    # 1: left lifts off while the gait's swings (0); right touches down while it swings (1)
    # 2: left touches down in stance (0); right's first landing since reset (not seen: 0)
    # 3: left touches down in stance (0), right stays down (0)
    assert m.tolist() == [1.0, 1.0, 0.0, 0.0]


def test_gait_phase_follows_touch_downs_and_lift_offs() -> None:
    dt = 0.02
    tracker = gait.GaitPhase(2, dt)  # defaults: 0.8 s clock, 22 stance and 18 swing frames
    ids = torch.arange(2)
    tracker.reset(ids, torch.tensor([True, False]))
    torch.testing.assert_close(tracker.phase(), torch.tensor([0.0, 0.55]))
    for _ in range(11):  # half the default stance, the same frames into the swing
        tracker.update(ids, torch.tensor([True, False]))
    expected = torch.tensor([0.55 * 11 / 22, 0.55 + 0.45 * 11 / 18])
    torch.testing.assert_close(tracker.phase(), expected)
    # env 0 lifts off after 12 stance frames: phase 0.55, and its stance estimate is 12
    tracker.update(ids, torch.tensor([False, False]))
    assert tracker.phase()[0] == pytest.approx(0.55)
    assert tracker.length[0].tolist() == [18.0, 12.0]
    # past its expected end a phase approaches, never reaches, the next event's phase
    for _ in range(40):
        tracker.update(ids, torch.tensor([False, False]))
    assert 0.95 < float(tracker.phase()[1]) < 1.0
    # env 1 touches down after a 53-frame swing: phase 0, swing estimate 53
    tracker.update(ids, torch.tensor([False, True]))
    assert tracker.phase()[1] == 0.0 and tracker.length[1, 0] == 53.0
    # only the updated environments move on
    tracker.update(torch.tensor([1]), torch.tensor([True]))
    assert tracker.elapsed.tolist() == [41.0, 1.0]


def test_gait_phase_is_bounded_by_the_previewed_contacts() -> None:
    tracker = gait.GaitPhase(3, 0.02)
    ids = torch.arange(3)
    tracker.reset(ids, torch.tensor([True, True, True]))
    for _ in range(4):
        tracker.update(ids, torch.tensor([True, True, True]))
    frames = (4, 8)
    preview = torch.tensor(
        [
            [True, False],  # lift-off 5-8 frames ahead: remaining at most 8 (estimate 18)
            [False, False],  # lift-off 1-4 ahead: remaining 4
            [True, True],  # none in 8 frames ahead: remaining at least 9 (estimate 18)
        ]
    )
    got = tracker.phase(preview, frames)
    expected = 0.55 * torch.tensor([4 / (4 + 8), 4 / (4 + 4), 4 / (4 + 18)])
    torch.testing.assert_close(got, expected)
    # a short estimate is raised to what the preview rules out
    tracker.length[:, 1] = 5.0  # 1 frame left by the estimate
    got = tracker.phase(preview, frames)
    expected = 0.55 * torch.tensor([4 / (4 + 5), 4 / (4 + 1), 4 / (4 + 9)])
    torch.testing.assert_close(got, expected)


def _irregular_walk(tracker: gait.GaitPhase, seed: int = 0) -> torch.Tensor:
    """Phases over a left foot whose stance and swing lengths vary from step to step
    (24-36 and 14-26 frames), sampled every frame with a 4/8-frame preview of it."""
    g = torch.Generator().manual_seed(seed)
    contact: list[bool] = []
    while len(contact) < 600:
        contact += [True] * int(torch.randint(24, 37, (1,), generator=g))
        contact += [False] * int(torch.randint(14, 27, (1,), generator=g))
    c = torch.tensor(contact + [True] * 8)
    ids, frames = torch.arange(1), (4, 8)
    tracker.reset(ids, c[:1])
    out = []
    for t in range(1, 600):
        preview = c[[t + 4, t + 8]][None]
        tracker.update(ids, c[t : t + 1], preview, frames)
        out.append(float(tracker.phase(preview, frames)[0]))
    return torch.tensor(out)


def test_smoothed_gait_phase_moves_without_jumps_at_the_walks_own_rate() -> None:
    smooth = _irregular_walk(gait.GaitPhase(1, 0.02, smooth=True))
    raw = _irregular_walk(gait.GaitPhase(1, 0.02))
    step = lambda p: torch.remainder(p[1:] - p[:-1] + 0.5, 1.0) - 0.5  # noqa: E731
    # the estimate recomputed each frame jumps where a phase ends early or late
    assert step(raw).abs().max() > 0.1
    # the integrated one never moves back, never by more than 0.1 a frame, and keeps the
    # walk's rate: one cycle per stride (mean stride 50 frames: 0.02 a frame)
    assert step(smooth).min() >= 0.0 and step(smooth).max() < 0.1
    assert float(step(smooth).mean()) == pytest.approx(1 / 50, rel=0.15)


def test_smoothed_gait_phase_needs_the_reference_phase() -> None:
    from gmpctl.locomotion.config import TaskConfig

    with pytest.raises(ValueError, match="gait_phase_smooth needs gait_phase"):
        TaskConfig(gait_phase_smooth=True)
