"""Where a profile's quantities sit in a compiled MuJoCo model (:class:`MujocoIndex`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model.files import FloatArray, IntArray, _rotate
from gmpctl.core.robot_profile import RobotProfile

if TYPE_CHECKING:
    import mujoco


@dataclass(frozen=True)
class MujocoIndex:
    """Where a profile's quantities live in a compiled MuJoCo model."""

    joint_names: tuple[str, ...]
    joint_ids: IntArray
    qpos_adr: IntArray
    dof_adr: IntArray
    locked_qpos_adr: IntArray
    locked_values: FloatArray
    actuator_ids: IntArray
    base_body_id: int
    base_qpos_adr: int
    base_dof_adr: int
    keypoint_names: tuple[str, ...]
    keypoint_body_ids: IntArray
    keypoint_local_pos: FloatArray
    foot_body_ids: tuple[int, int]
    default_joints: FloatArray
    default_base_height: float
    nq: int

    def qpos(
        self,
        base_pos: Sequence[float] | FloatArray | None = None,
        base_quat: Sequence[float] | FloatArray | None = None,
        joints: Sequence[float] | FloatArray | None = None,
    ) -> FloatArray:
        """Full qpos from base position, base quaternion (wxyz) and active joints.

        Omitted parts take the default pose (base at ``default_pose.base_height``,
        upright). Locked joints still present in the model get their locked value.
        """
        q = np.zeros(self.nq)
        pos = [0.0, 0.0, self.default_base_height] if base_pos is None else base_pos
        quat = [1.0, 0.0, 0.0, 0.0] if base_quat is None else base_quat
        q[self.base_qpos_adr : self.base_qpos_adr + 3] = pos
        q[self.base_qpos_adr + 3 : self.base_qpos_adr + 7] = quat
        q[self.qpos_adr] = self.default_joints if joints is None else joints
        q[self.locked_qpos_adr] = self.locked_values
        return q

    def keypoints(self, data: mujoco.MjData) -> FloatArray:
        """World positions (K, 3) of the keypoints, after mj_forward / mj_kinematics."""
        xpos = data.xpos[self.keypoint_body_ids]
        xmat = data.xmat[self.keypoint_body_ids].reshape(-1, 3, 3)
        return np.asarray(xpos + np.einsum("kij,kj->ki", xmat, self.keypoint_local_pos))


def _mj_id(model: mujoco.MjModel, obj: Any, name: str, what: str, profile: RobotProfile) -> int:
    import mujoco

    idx = int(mujoco.mj_name2id(model, obj, name))
    if idx < 0:
        raise InputError(f"robot profile '{profile.name}': {what}: '{name}' not found in the model")
    return idx


def mujoco_index(profile: RobotProfile, model: mujoco.MjModel) -> MujocoIndex:
    """Index maps of ``profile`` in ``model`` (from :func:`load_mujoco_model`)."""
    import mujoco

    obj = mujoco.mjtObj
    base = _mj_id(model, obj.mjOBJ_BODY, profile.model.base_body, "model.base_body", profile)
    free = [
        j
        for j in range(model.njnt)
        if model.jnt_bodyid[j] == base and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
    ]
    if not free:
        raise InputError(
            f"robot profile '{profile.name}': model.base_body: '{profile.model.base_body}' "
            f"has no free joint"
        )
    active = profile.joints.active
    jids = [_mj_id(model, obj.mjOBJ_JOINT, j, "joints.active", profile) for j in active]
    locked_present = [
        (int(mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name)), value)
        for name, value in profile.joints.locked.items()
        if mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name) >= 0
    ]
    act_of_joint: dict[int, int] = {}
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            act_of_joint.setdefault(int(model.actuator_trnid[a, 0]), a)

    kp_bodies, kp_local = _keypoint_frames(profile, model)
    names = list(profile.keypoints)
    feet = profile.feet
    return MujocoIndex(
        joint_names=tuple(active),
        joint_ids=np.array(jids, dtype=np.int64),
        qpos_adr=np.array([model.jnt_qposadr[j] for j in jids], dtype=np.int64),
        dof_adr=np.array([model.jnt_dofadr[j] for j in jids], dtype=np.int64),
        locked_qpos_adr=np.array([model.jnt_qposadr[j] for j, _ in locked_present], dtype=np.int64),
        locked_values=np.array([v for _, v in locked_present], dtype=np.float64),
        actuator_ids=np.array([act_of_joint.get(j, -1) for j in jids], dtype=np.int64),
        base_body_id=base,
        base_qpos_adr=int(model.jnt_qposadr[free[0]]),
        base_dof_adr=int(model.jnt_dofadr[free[0]]),
        keypoint_names=tuple(names),
        keypoint_body_ids=np.array(kp_bodies, dtype=np.int64),
        keypoint_local_pos=np.array(kp_local, dtype=np.float64).reshape(-1, 3),
        foot_body_ids=(
            kp_bodies[names.index(feet.left.keypoint)],
            kp_bodies[names.index(feet.right.keypoint)],
        ),
        default_joints=np.array(profile.default_joint_positions(), dtype=np.float64),
        default_base_height=profile.default_pose.base_height,
        nq=int(model.nq),
    )


def _keypoint_frames(
    profile: RobotProfile, model: mujoco.MjModel
) -> tuple[list[int], list[FloatArray]]:
    """Each keypoint's body id and its position in that body's frame."""
    import mujoco

    obj = mujoco.mjtObj
    kp_bodies: list[int] = []
    kp_local: list[FloatArray] = []
    for name, kp in profile.keypoints.items():
        offset = np.asarray(kp.offset, dtype=np.float64)
        if kp.site is not None:
            sid = _mj_id(model, obj.mjOBJ_SITE, kp.site, f"keypoints.{name}.site", profile)
            kp_bodies.append(int(model.site_bodyid[sid]))
            kp_local.append(model.site_pos[sid] + _rotate(model.site_quat[sid], offset))
        else:
            assert kp.body is not None
            kp_bodies.append(_mj_id(model, obj.mjOBJ_BODY, kp.body, f"keypoints.{name}", profile))
            kp_local.append(offset)
    return kp_bodies, kp_local
