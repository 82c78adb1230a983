"""Deployment exports of a trained policy: TorchScript, ONNX and a metadata file.

``policy.pt`` (TorchScript), ``policy.pt2`` (``torch.export``, the successor of
TorchScript, which torch 2.13 deprecates) and ``policy.onnx`` map the ``policy``
observation vector (observation normalisation included) to the action; ``policy.json``
says everything a
robot-side controller needs to use them: joint names and order, default pose, PD gains and
torque limits, action scale, observation layout and scales, command scale, control rate,
and (GMP) the prior and command encoder the reference observation comes from.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from gmpctl.locomotion.env import LocomotionEnv
from gmpctl.locomotion.observations import ANG_VEL_SCALE, DOF_VEL_SCALE, LIN_VEL_SCALE
from gmpctl.locomotion.train import actor_of


def _gains(g: Any) -> dict[str, float]:
    return {"kp": g.kp, "kd": g.kd, "torque_limit": g.torque_limit}


def metadata(env: LocomotionEnv, reference_id: str | None) -> dict[str, Any]:
    """The contents of ``policy.json``."""
    prof = env.profile
    names = list(env.idx.joint_names)
    return {
        "robot_profile": prof.name,
        "joint_names": names,
        "default_joint_pos": [float(v) for v in env.q_default],
        "pd_gains": {
            n: {
                "kp": prof.gains(n).kp,
                "kd": prof.gains(n).kd,
                "torque_limit": prof.gains(n).torque_limit,
            }
            for n in names
        },
        "action": (
            "target joint position = reference joint position + action_scale * action "
            "(the joints of the reference frame in the observation, de-normalised)"
            if env.config.action_base == "reference"
            else "target joint position = default_joint_pos + action_scale * action"
        )
        + (
            f"; the action low-pass filtered first: a_f = {env.config.action_filter} * action "
            f"+ (1 - {env.config.action_filter}) * a_f, a_f = 0 at the start"
            if env.config.action_filter is not None
            else ""
        ),
        "action_base": env.config.action_base,
        "action_filter": env.config.action_filter,
        "action_scale": env.action_scale,
        "action_clip": env.config.action_clip,
        "control_rate_hz": 1.0 / env.dt,
        "physics": {"timestep": prof.physics.timestep, "decimation": env.decimation},
        "observation_layout": env.obs_layout.to_dict(),
        "observation_scales": {
            "base_ang_vel": ANG_VEL_SCALE,
            "dof_vel": DOF_VEL_SCALE,
            "base_lin_vel": LIN_VEL_SCALE,
            "command": [float(v) for v in 1.0 / env.cmd_scale],
            "dof_pos": "minus default_joint_pos",
        },
        "observation_normalisation": "inside the exported networks (rsl-rl empirical)",
        "guidance": env.config.guidance,
        "reference_command_artifact": reference_id,
        "frames": "base angular velocity and projected gravity in the base frame; command "
        "in the heading frame (vx, vy m/s, yaw rate rad/s)",
    }


def export_policy(
    runner: Any, env: LocomotionEnv, file: Callable[[str], Path], reference_id: str | None
) -> None:
    """Write ``policy.pt``, ``policy.pt2``, ``policy.onnx``, ``policy.json`` and the robot
    profile (``robot_profile.json``, :mod:`gmpctl.locomotion.policy_profile`) through
    ``file``."""
    from gmpctl.locomotion.policy_profile import write_profile

    policy = actor_of(runner)
    plain = policy.as_jit().to("cpu").eval()
    torch.jit.script(plain).save(str(file("policy.pt")))
    width = sum(size for _, size in env.obs_layout.policy)
    batch = torch.export.Dim("batch", min=1, max=1 << 16)
    program = torch.export.export(
        plain, (torch.zeros(2, width),), dynamic_shapes=({0: batch},), strict=False
    )
    torch.export.save(program, str(file("policy.pt2")))
    quiet = {"verbose": False} if "verbose" in inspect.signature(policy.as_onnx).parameters else {}
    onnx_model = policy.as_onnx(**quiet).to("cpu").eval()  # rsl-rl 5.5.2 dropped `verbose`
    torch.onnx.export(
        onnx_model,
        onnx_model.get_dummy_inputs(),
        str(file("policy.onnx")),
        export_params=True,
        opset_version=18,
        input_names=onnx_model.input_names,
        output_names=onnx_model.output_names,
        dynamo=False,
    )
    file("policy.json").write_text(
        json.dumps(metadata(env, reference_id), indent=2) + "\n", encoding="utf-8"
    )
    write_profile(env.profile, file)
