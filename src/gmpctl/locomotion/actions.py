"""From the policy's action to the PD targets: the action's origin (the default pose or the
reference's joints), its scale and, optionally, a low-pass filter.

``task.action_filter = alpha`` (off by default): the PD targets follow an exponential
moving average of the actions, ``a_f <- alpha * a + (1 - alpha) * a_f`` (zeroed at resets,
where the action is zero too), so action changes faster than the control rate reach the
joints damped: at alpha 0.5 a component alternating every step (25 Hz) is passed at a third
of its amplitude, a 1 Hz one at 0.98. The penalties and the observation read the
policy's own action, not the filtered one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


def action_origin(env: LocomotionEnv) -> torch.Tensor:
    """``(B, J)`` the joint positions a zero action targets: the default pose, or the
    joints of the observed reference frame (``action_base = "reference"``)."""
    if env.config.action_base == "reference":
        assert env.reference is not None
        raw = env.reference.denormalise(env.ref_next)
        return raw[:, env.reference.layout.slices["q"]]
    return env.q_default.expand(env.num_envs, -1)


def pd_targets(env: LocomotionEnv) -> torch.Tensor:
    """``(B, J)`` PD targets of ``env.actions``; advances the action filter's state
    ``env.filtered_actions`` when ``task.action_filter`` is set."""
    applied = env.actions
    alpha = env.config.action_filter
    if alpha is not None:
        env.filtered_actions = alpha * env.actions + (1.0 - alpha) * env.filtered_actions
        applied = env.filtered_actions
    return action_origin(env) + env.action_scale * applied
