"""Domain randomisation of the task: floor friction, added base mass, PD gain scale, and
the pushes' timing."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from gmpctl.locomotion.backend import MujocoBatchBackend

if TYPE_CHECKING:
    from gmpctl.locomotion.env import LocomotionEnv


def init_randomization(env: LocomotionEnv) -> None:
    env.friction = torch.ones(env.num_envs)
    env.added_mass = torch.zeros(env.num_envs)
    env.gain_scale = torch.ones(env.num_envs)
    if not isinstance(env.backend, MujocoBatchBackend):
        env._dr = False
        return
    env._dr = True
    model = env.scene.model
    env._floor = int(model.geom("floor").id)
    env._geom_friction = env.backend.expand("geom_friction")
    env._body_mass = env.backend.expand("body_mass")
    env._gainprm = env.backend.expand("actuator_gainprm")
    env._biasprm = env.backend.expand("actuator_biasprm")
    env._mass0 = float(model.body_mass[env.base_body])
    env._gain0 = np.array(model.actuator_gainprm[:, 0])
    env._bias0 = np.array(model.actuator_biasprm[:, 1:3])


def randomize(env: LocomotionEnv, ids: np.ndarray) -> None:
    if not env._dr or len(ids) == 0:
        return
    r = env.config.randomization
    n = len(ids)
    fr = env.rng.uniform(*r.friction, n)
    mass = env.rng.uniform(*r.added_mass_kg, n)
    gain = env.rng.uniform(*r.gain_scale, n)
    env._geom_friction[ids, env._floor, 0] = fr
    env._body_mass[ids, env.base_body] = env._mass0 + mass
    env._gainprm[ids, :, 0] = env._gain0[None] * gain[:, None]
    env._biasprm[ids, :, 1:3] = env._bias0[None] * gain[:, None, None]
    env.friction[ids] = torch.from_numpy(fr).float()
    env.added_mass[ids] = torch.from_numpy(mass).float()
    env.gain_scale[ids] = torch.from_numpy(gain).float()


def push_intervals(env: LocomotionEnv, n: int) -> torch.Tensor:
    mean = env.config.randomization.push_interval_s / env.dt
    return (torch.rand(n, generator=env.generator) * 2 * mean).long() + 1
