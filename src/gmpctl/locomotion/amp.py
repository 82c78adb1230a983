"""The adversarial-motion-prior baseline (``--guidance amp``, Peng et al. 2021) on the
maintained implementation ``amp-rsl-rl`` (BSD-3, built on rsl-rl-lib; its
``AMPOnPolicyRunner``, ``AMP_PPO``, discriminator and replay buffer are used as they are).

What gmpctl supplies:

* the expert data: the clips the prior was trained on (the motion artifact at the root
  of the command artifact's lineage, the prior's ``train_clips``), written in
  amp-rsl-rl's dataset fields (one file per clip: ``joints_list``, ``joint_positions``,
  ``root_position``, ``root_quaternion`` in xyzw, ``fps``) into the run folder, as plain
  arrays in numpy's ``.npz`` container under amp-rsl-rl's ``<name>.npy`` file names, never
  pickled; amp-rsl-rl's loader reads them through :func:`safe_loader`, which gives it a
  ``load`` that opens plain arrays only, so no file can run code;
* the AMP observation of the environment (``amp`` group, :func:`amp_observation`): joint
  positions, joint velocities, base linear and angular velocity in the base frame, the
  layout amp-rsl-rl's loader builds from the data (``body_fixed`` velocities);
* the reward budget: the style reward ``softplus(D(s, s'))`` is scaled by the profile's
  guidance weights times the policy step (the reward GMP guidance can pay at most), and
  mixed half and half with the task reward, as in the AMP paper.

The environment's transitions that cross a reset are fed to the discriminator as they
come (amp-rsl-rl pairs the observation before a step with the one after it).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch

from gmpctl.core.motion import Motion

#: Sub-folder of the run folder with the expert data.
DATA_DIR = "amp_data"
#: Share of the style reward in the mixed reward (the AMP paper: 0.5).
STYLE_WEIGHT = 0.5
DISCRIMINATOR_HIDDEN = (1024, 512)


def amp_observation(
    dof_pos: torch.Tensor, dof_vel: torch.Tensor, lin_vel_b: torch.Tensor, ang_vel_b: torch.Tensor
) -> torch.Tensor:
    """``(B, 2J + 6)``: the AMP state of amp-rsl-rl's loader, in its order."""
    return torch.cat([dof_pos, dof_vel, lin_vel_b, ang_vel_b], dim=-1)


def write_dataset(
    motions: dict[str, Motion], joint_names: list[str], folder: Path
) -> dict[str, float]:
    """The clips as amp-rsl-rl datasets; name -> sampling weight (frames, so every frame
    of the data is equally likely)."""
    from gmpctl.core.conventions import QUAT_ORDER

    folder.mkdir(parents=True, exist_ok=True)
    weights: dict[str, float] = {}
    for name, motion in motions.items():
        index = [motion.joint_names.index(j) for j in joint_names]
        quat = np.asarray(motion.base_quat, dtype=np.float64)
        if QUAT_ORDER == "wxyz":
            quat = quat[:, [1, 2, 3, 0]]
        safe = name.replace("/", "_")
        with open(folder / f"{safe}.npy", "wb") as fh:
            np.savez(
                fh,
                joints_list=np.array(list(joint_names), dtype=str),
                joint_positions=np.asarray(motion.joint_pos, dtype=np.float64)[:, index],
                root_position=np.asarray(motion.base_pos, dtype=np.float64),
                root_quaternion=quat,
                fps=np.float64(motion.fps),
            )
        weights[safe] = float(len(motion.joint_pos))
    total = sum(weights.values())
    return {k: v / total for k, v in weights.items()}


class AmpEnvView:
    """The environment as amp-rsl-rl's runner reads it: everything delegated, plus the
    Isaac-Lab-style ``cfg.sim.dt`` and ``cfg.decimation`` it asks for."""

    def __init__(self, env: Any) -> None:
        self._env = env
        self.cfg = SimpleNamespace(
            sim=SimpleNamespace(dt=env.profile.physics.timestep),
            decimation=env.decimation,
            **env.cfg,
        )

    def __getattr__(self, name: str) -> Any:
        return getattr(self._env, name)


class _Dataset:
    """One clip file read without pickle, answering ``.item()`` as amp-rsl-rl expects."""

    def __init__(self, path: str) -> None:
        with np.load(path, allow_pickle=False) as npz:
            self.data = {
                "joints_list": [str(j) for j in npz["joints_list"]],
                "joint_positions": list(npz["joint_positions"]),
                "root_position": npz["root_position"],
                "root_quaternion": npz["root_quaternion"],
                "fps": float(npz["fps"]),
            }

    def item(self) -> dict[str, Any]:
        return self.data


class _SafeNumpy:
    """numpy as amp-rsl-rl's motion loader sees it: ``load`` reads gmpctl's pickle-free
    clip files (whatever ``allow_pickle`` the caller asks for); everything else is numpy."""

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)

    @staticmethod
    def load(path: Any, *args: Any, **kwargs: Any) -> _Dataset:
        return _Dataset(str(path))


def safe_loader() -> None:
    """Make amp-rsl-rl's motion loader read clip files without unpickling (idempotent)."""
    from amp_rsl_rl.utils import motion_loader

    if not isinstance(motion_loader.np, _SafeNumpy):
        motion_loader.np = _SafeNumpy()


def runner_class() -> type:
    """amp-rsl-rl's ``AMPOnPolicyRunner``, keeping each iteration's AMP figures (style and
    task reward, discriminator loss and accuracies) in ``last_amp`` for gmpctl's history."""
    from amp_rsl_rl.runners import AMPOnPolicyRunner

    safe_loader()

    class Runner(AMPOnPolicyRunner):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.last_amp: dict[str, float] = {}

        def log(self, locs: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            self.last_amp = {
                key: float(locs[f"mean_{key}"])
                for key in (
                    "style_reward_log",
                    "task_reward_log",
                    "amp_loss",
                    "accuracy_policy",
                    "accuracy_expert",
                )
                if f"mean_{key}" in locs
            }
            super().log(locs, *args, **kwargs)

    return Runner


def amp_config(
    base: dict[str, Any],
    data_dir: Path,
    datasets: dict[str, float],
    joint_names: list[str],
    style_scale: float,
) -> dict[str, Any]:
    """amp-rsl-rl's train config from the PPO config of :func:`runner_config`."""
    algorithm = {k: v for k, v in base["algorithm"].items() if k != "class_name"}
    return {
        **base,
        "algorithm": {"class_name": "AMP_PPO", **algorithm, "amp_replay_buffer_size": 100_000},
        "discriminator": {
            "hidden_dims": list(DISCRIMINATOR_HIDDEN),
            "reward_scale": style_scale,
            "loss_type": "BCEWithLogits",
            "empirical_normalization": True,
        },
        "dataset": {
            "amp_data_path": str(data_dir),
            "datasets": datasets,
            "slow_down_factor": 1,
            "amp_joint_names": list(joint_names),
            "velocity_representation": "body_fixed",
        },
        "style_weight": STYLE_WEIGHT,
    }
