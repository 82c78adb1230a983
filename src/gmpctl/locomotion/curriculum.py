"""The task's curricula: the forward-command range widened as tracking improves, and the
regularisation penalties and the imitation gate ramped in over the first environment
steps."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


def commands_now(env: LocomotionEnv) -> Any:
    """The command ranges drawn from now (the forward range narrowed by the curriculum)."""
    cc = env.config.commands
    if env.vx_max >= cc.vx[1]:
        return cc
    return cc.model_copy(update={"vx": (cc.vx[0], max(cc.vx[0], env.vx_max))})


def curriculum_state(env: LocomotionEnv) -> dict[str, float]:
    """What a resumed run needs to continue the curriculum."""
    return {"vx_max": float(env.vx_max), "env_steps": float(env.env_steps)}


def load_curriculum_state(env: LocomotionEnv, state: dict[str, float] | None) -> None:
    if state and "vx_max" in state:
        env.vx_max = float(state["vx_max"])
    if state and "env_steps" in state:
        env.env_steps = float(state["env_steps"])


def penalty_scale(env: LocomotionEnv) -> float:
    """The penalty curriculum's share of the regularisation weights now."""
    c = env.config
    if c.penalty_ramp_steps <= 0:
        return 1.0
    done = min(1.0, env.env_steps / c.penalty_ramp_steps)
    return c.penalty_start + (1.0 - c.penalty_start) * done


def gate_share(env: LocomotionEnv) -> float:
    """How much of the imitation gate applies now (``imitation_gate_ramp_steps``): 0 at
    the first step, 1 from the ramp's end on."""
    steps = env.config.imitation_gate_ramp_steps
    return 1.0 if steps <= 0 else min(1.0, env.env_steps / steps)


def update_curriculum(env: LocomotionEnv, done_ids: torch.Tensor) -> None:
    """Accumulate finished episodes' mean tracking kernel; widen the range when good."""
    if not env.config.command_curriculum or done_ids.numel() == 0:
        return
    if env.vx_max >= env.config.commands.vx[1]:
        return
    steps = env.episode_length_buf[done_ids].float().clamp(min=1)
    mean = (env.lin_kernel_sum[done_ids] / steps).sum()
    total, count = env._curriculum
    total, count = total + float(mean), count + int(done_ids.numel())
    if count >= max(1, env.num_envs // 2):
        if total / count > env.config.curriculum_threshold:
            env.vx_max = min(env.vx_max + 0.1, env.config.commands.vx[1])
        total, count = 0.0, 0
    env._curriculum = (total, count)
