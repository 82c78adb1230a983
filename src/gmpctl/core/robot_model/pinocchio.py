"""The pinocchio model of a profile with gmpctl's index maps, and the joint limits (their one
owner)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model.files import FloatArray, IntArray, robot_xml_path
from gmpctl.core.robot_profile import RobotProfile

if TYPE_CHECKING:
    pass

# ------------------------------------------------------------------- pinocchio


@dataclass(frozen=True)
class PinocchioRobot:
    """A pinocchio model of the robot with gmpctl's index maps.

    ``q_idx`` / ``v_idx``: position / velocity index of each active joint (profile
    order) in pinocchio's q / v. Keypoint ``k`` is ``oMf[keypoint_frame_ids[k]]``
    applied to ``keypoint_local_pos[k]``.
    """

    model: Any
    data: Any
    joint_names: tuple[str, ...]
    q_idx: IntArray
    v_idx: IntArray
    base_frame_id: int
    keypoint_names: tuple[str, ...]
    keypoint_frame_ids: tuple[int, ...]
    keypoint_local_pos: FloatArray
    default_joints: FloatArray
    default_base_height: float
    locked_q_idx: IntArray
    locked_values: FloatArray

    def active_limits(self) -> tuple[FloatArray, FloatArray]:
        """(J,) lower and upper position limits of the active joints, profile order."""
        lower = np.array(self.model.lowerPositionLimit)[self.q_idx].astype(np.float64)
        upper = np.array(self.model.upperPositionLimit)[self.q_idx].astype(np.float64)
        return lower, upper

    def q(
        self,
        base_pos: Sequence[float] | FloatArray | None = None,
        base_quat: Sequence[float] | FloatArray | None = None,
        joints: Sequence[float] | FloatArray | None = None,
    ) -> FloatArray:
        """Pinocchio q from base position, base quaternion (wxyz!) and active joints."""
        q = np.zeros(self.model.nq)
        pos = [0.0, 0.0, self.default_base_height] if base_pos is None else base_pos
        w, x, y, z = [1.0, 0.0, 0.0, 0.0] if base_quat is None else base_quat
        q[0:3] = pos
        q[3:7] = [x, y, z, w]  # pinocchio's free-flyer quaternion is xyzw
        q[self.q_idx] = self.default_joints if joints is None else joints
        q[self.locked_q_idx] = self.locked_values
        return q

    def keypoints(self, q: FloatArray) -> FloatArray:
        """World positions (K, 3) of the keypoints at configuration ``q``."""
        import pinocchio as pin

        pin.framesForwardKinematics(self.model, self.data, q)
        out = np.empty((len(self.keypoint_frame_ids), 3))
        for k, fid in enumerate(self.keypoint_frame_ids):
            placement = self.data.oMf[fid]
            out[k] = placement.rotation @ self.keypoint_local_pos[k] + placement.translation
        return out


def _pin_frame(model: Any, name: str, kind: Any, what: str, profile: RobotProfile) -> int:
    if not model.existFrame(name, kind):
        raise InputError(f"robot profile '{profile.name}': {what}: '{name}' has no pinocchio frame")
    return int(model.getFrameId(name, kind))


def load_pinocchio_model(profile: RobotProfile, *, lock_joints: bool = True) -> PinocchioRobot:
    """Build the robot with ``pinocchio.buildModelFromMJCF`` (free-flyer root).

    The MJCF free joint of the base body becomes pinocchio's root ``JointModelFreeFlyer``
    (q[0:3] position, q[3:7] quaternion xyzw). With ``lock_joints`` the locked joints
    are removed via ``buildReducedModel`` at their locked angles.
    """
    import pinocchio as pin

    model = _pin_model(profile, lock_joints)

    def q_index(name: str) -> int:
        return int(model.joints[model.getJointId(name)].idx_q)

    def v_index(name: str) -> int:
        return int(model.joints[model.getJointId(name)].idx_v)

    active = profile.joints.active
    locked = [(n, v) for n, v in profile.joints.locked.items() if model.existJointName(n)]
    frame_ids: list[int] = []
    for name, kp in profile.keypoints.items():
        if kp.site is not None:
            frame_ids.append(
                _pin_frame(model, kp.site, pin.FrameType.OP_FRAME, f"keypoints.{name}", profile)
            )
        else:
            assert kp.body is not None
            frame_ids.append(
                _pin_frame(model, kp.body, pin.FrameType.BODY, f"keypoints.{name}", profile)
            )
    base = _pin_frame(
        model, profile.model.base_body, pin.FrameType.BODY, "model.base_body", profile
    )
    return PinocchioRobot(
        model=model,
        data=model.createData(),
        joint_names=tuple(active),
        q_idx=np.array([q_index(n) for n in active], dtype=np.int64),
        v_idx=np.array([v_index(n) for n in active], dtype=np.int64),
        base_frame_id=base,
        keypoint_names=tuple(profile.keypoints),
        keypoint_frame_ids=tuple(frame_ids),
        keypoint_local_pos=np.array(
            [kp.offset for kp in profile.keypoints.values()], dtype=np.float64
        ).reshape(-1, 3),
        default_joints=np.array(profile.default_joint_positions(), dtype=np.float64),
        default_base_height=profile.default_pose.base_height,
        locked_q_idx=np.array([q_index(n) for n, _ in locked], dtype=np.int64),
        locked_values=np.array([v for _, v in locked], dtype=np.float64),
    )


def _pin_model(profile: RobotProfile, lock_joints: bool) -> Any:
    """The profile's MJCF as a pinocchio model, its root and joints checked; with
    ``lock_joints`` reduced at the locked angles."""
    import pinocchio as pin

    xml = robot_xml_path(profile)
    try:
        model = pin.buildModelFromMJCF(str(xml))
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"{xml}: pinocchio cannot load the MJCF: {exc}") from None
    if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
        raise InputError(
            f"{xml}: pinocchio model has no free-flyer root (the base body needs a <freejoint/>)"
        )
    where = f"robot profile '{profile.name}'"
    for name in [*profile.joints.active, *profile.joints.locked]:
        if not model.existJointName(name):
            raise InputError(f"{where}: joint '{name}' is not in the pinocchio model of {xml.name}")
    if lock_joints and profile.joints.locked:
        reference = pin.neutral(model)
        ids = []
        for name, value in profile.joints.locked.items():
            jid = model.getJointId(name)
            reference[model.joints[jid].idx_q] = value
            ids.append(jid)
        model = pin.buildReducedModel(model, ids, reference)
    return model


_LIMITS: dict[str, tuple[FloatArray, FloatArray]] = {}


def joint_limits(profile: RobotProfile) -> tuple[FloatArray, FloatArray]:
    """(J,) lower and upper limits of the profile's active joints (the one owner of joint
    limits: retargeting bounds, quality figures and the prior's figures read them here;
    the MuJoCo model's ranges are the same numbers, read from the same file)."""
    key = json.dumps([str(profile.source), profile.canonical_dict()], sort_keys=True)
    if key not in _LIMITS:
        _LIMITS[key] = load_pinocchio_model(profile).active_limits()
    return _LIMITS[key]
