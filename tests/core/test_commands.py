"""Command sampling and schedules."""

from __future__ import annotations

import pytest
import torch

from gmpctl.core.commands import (
    CommandConfig,
    parse_command,
    parse_schedule,
    sample_commands,
    sample_intervals,
    schedule_frames,
)
from gmpctl.core.errors import InputError


def test_profile_ranges_are_the_papers() -> None:
    config = CommandConfig.from_profile("unitree_g1")
    assert config.vx == (0.0, 1.5) and config.vy == (-0.3, 0.3) and config.yaw == (-0.3, 0.3)


def test_samples_stay_in_range_and_include_standing_and_forward_only() -> None:
    config = CommandConfig(p_stand=0.2, p_forward_only=0.3)
    cmd = sample_commands(config, 20000, torch.Generator().manual_seed(0))
    assert cmd.shape == (20000, 3)
    assert (cmd >= config.low).all() and (cmd <= config.high).all()
    standing = (cmd == 0).all(dim=1).float().mean()
    assert 0.17 < standing < 0.23
    forward_only = ((cmd[:, 1:] == 0).all(dim=1) & (cmd[:, 0] != 0)).float().mean()
    assert 0.2 < forward_only < 0.28  # 0.3 of the 0.8 not standing
    moving = cmd[(cmd[:, 1:] != 0).any(dim=1)]
    assert moving[:, 0].min() < 0.05 and moving[:, 0].max() > 1.45  # the whole vx range


def test_intervals_follow_the_resample_range() -> None:
    config = CommandConfig(resample_s=(2.0, 6.0))
    frames = sample_intervals(config, 5000, 50.0, torch.Generator().manual_seed(1))
    assert frames.min() >= 100 and frames.max() <= 300 and frames.float().std() > 30


def test_parse_command_and_schedule() -> None:
    assert parse_command("1.0") == (1.0, 0.0, 0.0)
    assert parse_command("1, 0.1, -0.2") == (1.0, 0.1, -0.2)
    items = parse_schedule("0:0,0,0; 2:1.0; 4:1,0,0.3")
    assert [t for t, _ in items] == [0.0, 2.0, 4.0]
    frames = schedule_frames(items, 300, 50.0)
    assert frames[99].tolist() == [0, 0, 0] and frames[100].tolist() == [1, 0, 0]
    assert frames[-1].tolist() == pytest.approx([1, 0, 0.3])


@pytest.mark.parametrize("text", ["fast", "1,2,3,4", "", "nan", "1,,x"])
def test_bad_commands_say_what_was_expected(text: str) -> None:
    with pytest.raises(InputError, match="expected vx"):
        parse_command(text)


@pytest.mark.parametrize(
    ("text", "match"),
    [("1:1,0,0", "first at time 0"), ("0:1; 0:2", "increase"), ("0:1; a:2", "TIME"), ("", "first")],
)
def test_bad_schedules_say_what_was_expected(text: str, match: str) -> None:
    with pytest.raises(InputError, match=match):
        parse_schedule(text)
