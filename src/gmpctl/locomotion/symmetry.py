"""Left-right mirror symmetry of the locomotion task, for rsl-rl's symmetry augmentation
(``PPOSettings.symmetry``: every mini-batch also holds its mirror image, Mittal et al.,
ICRA 2024).

The mirror is the reflection y -> -y of the robot's heading frame. Partners are found by
name (``left_*`` <-> ``right_*``; a name with neither maps to itself). A joint's angle keeps
its sign when its axis is the body's y axis (pitch) and flips when it is x or z (roll,
yaw): the reflection maps an angular velocity (wx, wy, wz) to (-wx, wy, -wz), and a
partner's local axis must equal the joint's own (checked), as on a robot built
mirror-symmetric. Linear vectors map to (x, -y, z).

Every observation block is mirrored by one affine map per column, ``out = in[:, perm] *
scale + offset``: a permutation, a sign, and for the reference frame (normalised by the
prior's statistics) the renormalisation of the mirrored raw frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import torch
from tensordict import TensorDict

from gmpctl.core.errors import InputError

LINEAR = (1.0, -1.0, 1.0)
"""A linear vector (velocity, position, gravity) under the mirror."""
ANGULAR = (-1.0, 1.0, -1.0)
"""An angular velocity (a pseudovector) under the mirror."""


def partner(name: str) -> str:
    """The mirror partner of a joint, body or keypoint name."""
    for a, b in (("left", "right"), ("right", "left")):
        if name.startswith(f"{a}_"):
            return f"{b}_" + name[len(a) + 1 :]
        if f"_{a}_" in name:
            return name.replace(f"_{a}_", f"_{b}_")
    return name


def joint_mirror(names: list[str], axes: np.ndarray) -> tuple[list[int], list[float]]:
    """``(perm, sign)`` of joint quantities: mirrored[i] = sign[i] * q[perm[i]].
    ``axes (J, 3)``: each joint's axis in its body frame."""
    index = {n: i for i, n in enumerate(names)}
    perm, sign = [], []
    for i, name in enumerate(names):
        other = partner(name)
        if other not in index:
            raise InputError(f"symmetry: joint {name!r} has no mirror partner {other!r}")
        j = index[other]
        axis = np.asarray(axes[i], dtype=float)
        if not np.allclose(axis, axes[j], atol=1e-6):
            raise InputError(
                f"symmetry: joints {name!r} and {other!r} turn about different local axes "
                f"({axis.tolist()} vs {np.asarray(axes[j]).tolist()}); not a mirrored pair"
            )
        main = int(np.argmax(np.abs(axis)))
        perm.append(j)
        sign.append(1.0 if main == 1 else -1.0)
    return perm, sign


def keypoint_mirror(names: list[str]) -> tuple[list[int], list[float]]:
    """``(perm, sign)`` of flattened ``(K, 3)`` keypoint vectors (positions, velocities)."""
    index = {n: i for i, n in enumerate(names)}
    perm, sign = [], []
    for name in names:
        other = partner(name)
        if other not in index:
            raise InputError(f"symmetry: keypoint {name!r} has no mirror partner {other!r}")
        perm += [3 * index[other] + a for a in range(3)]
        sign += list(LINEAR)
    return perm, sign


@dataclass(frozen=True)
class Affine:
    """``out = x[:, perm] * scale + offset`` for one observation group."""

    perm: torch.Tensor
    scale: torch.Tensor
    offset: torch.Tensor

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return x[:, self.perm] * self.scale + self.offset


def _block(perm: list[int], sign: list[float]) -> tuple[list[int], list[float], list[float]]:
    return perm, sign, [0.0] * len(perm)


def feature_mirror(
    layout: Any, joint_p: list[int], joint_s: list[float]
) -> tuple[list[int], list[float]]:
    """``(perm, sign)`` of a raw feature frame ``m_t`` (a ``FeatureLayout`` whose joints
    mirror as ``(joint_p, joint_s)``)."""
    s = layout.slices
    perm: list[int] = [0] * layout.dim
    sign: list[float] = [1.0] * layout.dim
    key_p, key_s = keypoint_mirror(list(layout.keypoint_names))
    blocks = {
        "height": ([0], [1.0]),
        "roll_pitch": ([0, 1], [-1.0, 1.0]),
        "v_base": ([0, 1, 2], list(LINEAR)),
        "w_base": ([0, 1, 2], list(ANGULAR)),
        "q": (joint_p, joint_s),
        "p_key": (key_p, key_s),
        "v_key": (key_p, key_s),
    }
    for name, (p, sg) in blocks.items():
        start = s[name].start
        for i, (src, sig) in enumerate(zip(p, sg, strict=True)):
            perm[start + i] = start + src
            sign[start + i] = sig
    return perm, sign


def observation_mirror(env: Any) -> dict[str, Affine]:
    """One :class:`Affine` per observation group of ``env`` (a ``LocomotionEnv``)."""
    jp, js = _env_joints(env)
    blocks: dict[str, tuple[list[int], list[float], list[float]]] = {
        "base_ang_vel": _block([0, 1, 2], list(ANGULAR)),
        "projected_gravity": _block([0, 1, 2], list(LINEAR)),
        "command": _block([0, 1, 2], [1.0, -1.0, -1.0]),
        "dof_pos": _block(jp, js),
        "dof_vel": _block(jp, js),
        "last_action": _block(jp, js),
        "gait": _block([1, 0, 3, 2], [1.0] * 4),
        "clock_phase": _block([0, 1], [-1.0, -1.0]),  # the other foot's phase: + half a period
        "base_lin_vel": _block([0, 1, 2], list(LINEAR)),
        "base_height": _block([0], [1.0]),
        "foot_contact": _block([1, 0], [1.0, 1.0]),
        "friction": _block([0], [1.0]),
        "added_mass": _block([0], [1.0]),
    }
    k = len(env.config.gait_preview)
    blocks["gait_preview"] = _block(
        [4 * i + j for i in range(k) for j in (1, 0, 3, 2)], [1.0] * (4 * k)
    )
    if env.reference is not None:
        blocks["reference_next"] = _reference_block(env.reference, jp, js)
    out: dict[str, Affine] = {}
    for group, layout in (("policy", env.obs_layout.policy), ("critic", env.obs_layout.critic)):
        perm: list[int] = []
        scale: list[float] = []
        offset: list[float] = []
        start = 0
        for block, size in layout:
            if block not in blocks:
                raise InputError(f"symmetry: no mirror for observation block {block!r}")
            p, sc, of = blocks[block]
            assert len(p) == size, (block, len(p), size)
            perm += [start + i for i in p]
            scale += sc
            offset += of
            start += size
        out[group] = Affine(torch.tensor(perm), torch.tensor(scale), torch.tensor(offset))
    return out


def _reference_block(
    reference: Any, joint_p: list[int], joint_s: list[float]
) -> tuple[list[int], list[float], list[float]]:
    """The normalised reference frame z = (m - mean) / std mirrored: z' = (M m - mean) / std
    with m = z * std + mean, i.e. per column a permutation, a scale and an offset;
    features constant in the data stay at their constant (0)."""
    perm, sign = feature_mirror(reference.layout, joint_p, joint_s)  # same joints (checked)
    mean, std = reference.mean.double(), reference.std.double()
    p = torch.tensor(perm)
    sg = torch.tensor(sign, dtype=torch.float64)
    scale = sg * std[p] / std
    offset = (sg * mean[p] - mean) / std
    keep = ~reference.constant
    scale, offset = scale * keep, offset * keep
    return perm, scale.float().tolist(), offset.float().tolist()


def _env_joints(env: Any) -> tuple[list[int], list[float]]:
    model = env.scene.model
    names = list(env.idx.joint_names)
    return joint_mirror(names, np.array([model.joint(n).axis for n in names]))


def action_mirror(env: Any) -> Affine:
    """The actions' mirror (PD-target offsets per joint)."""
    jp, js = _env_joints(env)
    return Affine(torch.tensor(jp), torch.tensor(js), torch.zeros(len(jp)))


def augment(
    env: Any, obs: TensorDict | None = None, actions: torch.Tensor | None = None
) -> tuple[TensorDict | None, torch.Tensor | None]:
    """rsl-rl's ``data_augmentation_func``: the batch followed by its mirror image."""
    maps = getattr(env, "_mirror_maps", None)
    if maps is None:
        maps = (observation_mirror(env), action_mirror(env))
        env._mirror_maps = maps
    obs_maps, act_map = maps
    out_obs = None
    if obs is not None:
        n = obs.batch_size[0]
        groups = {}
        for key, value in obs.items():
            v = cast(torch.Tensor, value)
            groups[key] = torch.cat((v, obs_maps[key](v)), dim=0)
        out_obs = TensorDict(groups, batch_size=[2 * n], device=obs.device)
    out_act = None if actions is None else torch.cat((actions, act_map(actions)), dim=0)
    return out_obs, out_act
