"""rsl-rl glue shared by the PPO stages: what is read back from its runners."""

from __future__ import annotations


def test_episode_buffers_read_both_rsl_rl_logger_layouts() -> None:
    from collections import deque
    from types import SimpleNamespace

    from gmpctl.core.ppo import episode_buffers

    five = SimpleNamespace(lenbuffer=deque([10.0, 20.0]), rewbuffer=deque([1.0, 2.0]))
    six = SimpleNamespace(
        length_buffer=deque([30.0]), step_buffers={"Training/mean_reward": deque([3.0])}
    )
    assert episode_buffers(five) == ([10.0, 20.0], [1.0, 2.0])
    assert episode_buffers(six) == ([30.0], [3.0])
    assert episode_buffers(None) == ([], [])
