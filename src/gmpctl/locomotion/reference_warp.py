"""Time-warping the GMP reference to the robot's steps (``task.reference_warp``).

The drift reference rolls out on its own, so its gait phase is the prior's, not the
robot's: a robot that steps out of its phase earns less of the gait terms than one that
stands (``scripts/gait_reward_landscape.py``). Re-anchoring it to the robot's state at
the robot's touch-downs (``anchor = "touchdown"``) puts it in the robot's phase but feeds
the prior the robot's own, unnatural frames: warm-started from the clock, the reference
then made 0.28 m/s under a 1.0 m/s command with its right foot down 14% of the time.
The warp keeps the reference's own frames and moves its *time* instead, per environment
and policy step, through its preview (:meth:`ReferenceGenerator.advance_by`):

* **skip**: a robot foot lands (after at least ``reanchor_min_air`` s in the air) while the
  reference's foot on that side is in the air and lands within the preview: the reference
  jumps to the frame where it lands;
* **hold**: the reference's foot would land at its next frame while the robot's foot on
  that side is still in the air: the reference waits (at most ``reference_warp_hold_s``),
  so it lands with the robot;
* otherwise (and for references anchored this step) it advances one frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


def warp_steps(env: LocomotionEnv, live: torch.Tensor, stale: torch.Tensor) -> torch.Tensor:
    """``(n,)`` frames each reference of ``live`` moves on this step: 0 (hold), 1, or the
    preview frame its foot lands at (skip); 1 where ``stale`` (anchored: no preview yet)."""
    reference = env.reference
    assert reference is not None and reference.horizon > 0
    n, horizon = live.numel(), reference.horizon
    now = env.gait_targets(reference.raw()[live])[0]  # (n, 2)
    ahead = reference.denormalise(reference.ahead[live]).reshape(n * horizon, -1)
    future = env.gait_targets(ahead)[0].view(n, horizon, 2)  # frames 1..horizon
    # skip: the robot landed, the reference's foot is up and lands within the preview
    landed = env.touchdown[live] & ~now & future.any(dim=1)
    first = future.float().argmax(dim=1) + 1  # (n, 2): the preview frame it lands at
    skip = torch.where(landed, first, 0).max(dim=1).values
    # hold: the reference's foot lands next frame, the robot's foot is still in the air
    robot_up = ~env.last_filtered_contact[live] & env.seen_contact[live]
    lands_next = ~now & future[:, 0]
    wait = (lands_next & robot_up).any(dim=1)
    held = env.warp_held[live]
    wait &= held < round(env.config.reference_warp_hold_s / env.dt)
    env.warp_held[live] = torch.where(wait & (skip == 0), held + 1, 0)
    steps = torch.where(skip > 0, skip, torch.where(wait, 0, 1))
    return torch.where(stale, 1, steps)
