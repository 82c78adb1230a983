"""Array types, SO(3) (exp, log, the left Jacobian, quaternions) and the pose of every frame of
a clip (base position and rotation, joints)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Size of the base part of the tangent (translation 3 + rotation 3).
BASE_DOF = 6

_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


# --------------------------------------------------------------------------- SO(3)


def skew(v: FloatArray) -> FloatArray:
    """(..., 3, 3) cross-product matrices of (..., 3) vectors."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def so3_exp(w: FloatArray) -> FloatArray:
    """(..., 3, 3) rotation matrices of (..., 3) rotation vectors (Rodrigues)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = skew(w)
    result: FloatArray = np.eye(3) + a * k + b * (k @ k)
    return result


def so3_log(rot: FloatArray) -> FloatArray:
    """(..., 3) rotation vectors (angle <= pi) of (..., 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    flat = rot.reshape(-1, 3, 3)
    out: FloatArray = Rotation.from_matrix(flat).as_rotvec().reshape(*rot.shape[:-2], 3)
    return out


def so3_left_jacobian_inverse(phi: FloatArray) -> FloatArray:
    """(..., 3, 3) inverse left Jacobian of SO(3): d log(exp(d) exp(phi)) / d d at d = 0.

    The right one is ``so3_left_jacobian_inverse(-phi)``.
    """
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(np.where(small, 1.0, safe))),
    )
    k = skew(phi)
    result: FloatArray = np.eye(3) - 0.5 * k + coef * (k @ k)
    return result


def rotation_to_quat(rot: FloatArray) -> FloatArray:
    """(..., 4) unit wxyz quaternions (w >= 0) of (..., 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    xyzw = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    wxyz *= np.where(wxyz[:, :1] < 0.0, -1.0, 1.0)
    result: FloatArray = wxyz.reshape(*rot.shape[:-2], 4)
    return result


def quat_to_rotation(quat: FloatArray) -> FloatArray:
    """(..., 3, 3) rotation matrices of (..., 4) wxyz quaternions."""
    from scipy.spatial.transform import Rotation

    flat = quat.reshape(-1, 4)
    result: FloatArray = Rotation.from_quat(flat[:, [1, 2, 3, 0]]).as_matrix()
    return result.reshape(*quat.shape[:-1], 3, 3)


# --------------------------------------------------------------------------- poses


@dataclass(frozen=True, eq=False)
class Pose:
    """Configurations of T frames: base position, base rotation and active joints."""

    base_pos: FloatArray
    """(T, 3) base origin in the world, m."""
    base_rot: FloatArray
    """(T, 3, 3) base rotation (world from base)."""
    joints: FloatArray
    """(T, J) active joint angles in rad, profile order."""

    @property
    def n_frames(self) -> int:
        return int(self.base_pos.shape[0])

    @property
    def n_dof(self) -> int:
        """Tangent size 6 + J."""
        return BASE_DOF + int(self.joints.shape[1])

    def retract(self, step: FloatArray) -> Pose:
        """The pose moved by a (T, 6 + J) tangent step (see the module docstring)."""
        return Pose(
            base_pos=self.base_pos + step[:, 0:3],
            base_rot=so3_exp(step[:, 3:6]) @ self.base_rot,
            joints=self.joints + step[:, BASE_DOF:],
        )

    def frames(self, index: IntArray | slice) -> Pose:
        """The sub-clip of the selected frames."""
        return Pose(self.base_pos[index], self.base_rot[index], self.joints[index])
