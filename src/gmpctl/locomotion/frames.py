"""Batched torch versions of the frame conventions of :mod:`gmpctl.core.heading` and
:mod:`gmpctl.core.features` (wxyz quaternions, z up, heading = the base's yaw), and the
feature frame ``m_t`` of a simulated robot state, so that the robot and the prior's
reference are compared in one layout (:class:`~gmpctl.core.features.FeatureLayout`)."""

from __future__ import annotations

import torch

from gmpctl.core.features import FeatureLayout


def body_points(xpos: torch.Tensor, xmat: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
    """World positions ``(..., K, 3)`` of points fixed in bodies: body positions ``xpos
    (..., K, 3)``, rotation matrices ``xmat (..., K, 3, 3)``, body-frame offsets ``local
    (K, 3)`` (the keypoints of the robot profile)."""
    return xpos + torch.einsum("...kij,kj->...ki", xmat, local)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors ``(..., 3)`` by unit quaternions ``(..., 4)`` (wxyz)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors by the inverse of unit quaternions (world -> body)."""
    conj = torch.cat((q[..., :1], -q[..., 1:]), dim=-1)
    return quat_rotate(conj, v)


def yaw(q: torch.Tensor) -> torch.Tensor:
    """Heading angle (rad) of wxyz quaternions ``(..., 4)``."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def into_heading(v: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
    """World vectors ``(B, ..., 3)`` expressed in the heading frame of yaw ``(B,)``."""
    shape = (-1,) + (1,) * (v.ndim - 2)
    c, s = torch.cos(heading).view(shape), torch.sin(heading).view(shape)
    x, y = v[..., 0], v[..., 1]
    return torch.stack((c * x + s * y, -s * x + c * y, v[..., 2]), dim=-1)


def roll_pitch(q: torch.Tensor) -> torch.Tensor:
    """``(..., 2)`` roll and pitch relative to the heading (ZYX Euler)."""
    half = 0.5 * yaw(q)
    heading_conj = torch.stack(
        (torch.cos(half), torch.zeros_like(half), torch.zeros_like(half), -torch.sin(half)), -1
    )
    local = quat_multiply(heading_conj, q)
    w, x, y, z = local.unbind(-1)
    roll = torch.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = torch.asin(torch.clamp(2.0 * (w * y - z * x), -1.0, 1.0))
    return torch.stack((roll, pitch), dim=-1)


def quat_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product of wxyz quaternions."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        dim=-1,
    )


def robot_features(
    layout: FeatureLayout,
    base_pos: torch.Tensor,
    base_quat: torch.Tensor,
    lin_vel_world: torch.Tensor,
    ang_vel_world: torch.Tensor,
    joints: torch.Tensor,
    keypoints: torch.Tensor,
    keypoint_vel: torch.Tensor,
) -> torch.Tensor:
    """``(B, D)`` raw features of robot states (world-frame inputs, keypoints ``(B, K, 3)``),
    as :func:`gmpctl.core.features.motion_to_features` defines them."""
    heading = yaw(base_quat)
    rel = into_heading(keypoints - base_pos[:, None], heading)
    kv = into_heading(keypoint_vel - lin_vel_world[:, None], heading)
    n = base_pos.shape[0]
    out = torch.cat(
        (
            base_pos[:, 2:3],
            roll_pitch(base_quat),
            into_heading(lin_vel_world, heading),
            into_heading(ang_vel_world, heading),
            joints,
            rel.reshape(n, -1),
            kv.reshape(n, -1),
        ),
        dim=-1,
    )
    assert out.shape[1] == layout.dim
    return out
