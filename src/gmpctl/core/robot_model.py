"""Robot models built from a robot profile: MuJoCo scene and pinocchio kinematics.

Heavy imports (mujoco, pinocchio) happen inside the functions so that importing
this module is cheap.

Both engines are fed the same configuration triple, in gmpctl conventions
(:mod:`gmpctl.core.conventions`): base position (3), base quaternion (4, wxyz)
and the active joint angles in the profile's joint order. :class:`MujocoIndex`
and :class:`PinocchioRobot` turn that triple into each engine's own
configuration vector (pinocchio stores the free-flyer quaternion as xyzw).
"""

from __future__ import annotations

import importlib.resources
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import RobotProfile

if TYPE_CHECKING:
    import mujoco

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Name of the floor geom added by :func:`load_mujoco_model` with ``scene=True``.
FLOOR_GEOM = "floor"
#: Name of the keyframe holding the profile's default pose.
DEFAULT_KEY = "default"

ActuatorMode = Literal["torque", "model", "pd"]


# ------------------------------------------------------------------ model file


def _model_root(profile: RobotProfile) -> Path:
    src = profile.model
    if src.package is not None:
        try:
            return Path(str(importlib.resources.files(src.package)))
        except ModuleNotFoundError:
            raise InputError(
                f"robot profile '{profile.name}': model.package: '{src.package}' is not "
                f"installed (pip install {src.package.replace('_', '-')})"
            ) from None
    if profile.source is None:
        raise InputError(
            f"robot profile '{profile.name}': model.path: relative to the profile file, "
            f"but the profile was not loaded from a file"
        )
    return profile.source.parent


def robot_xml_path(profile: RobotProfile) -> Path:
    """The MJCF file of ``profile`` (from its package, or next to the profile file)."""
    path = _model_root(profile) / profile.model.path
    if not path.is_file():
        raise InputError(
            f"robot profile '{profile.name}': model.path: '{path}' does not exist "
            f"(expected an MJCF .xml file)"
        )
    return path


def robot_license_path(profile: RobotProfile) -> Path:
    """The licence file of the robot model."""
    path = _model_root(profile) / profile.model.license
    if not path.is_file():
        raise InputError(f"robot profile '{profile.name}': model.license: '{path}' does not exist")
    return path


# ---------------------------------------------------------------------- MuJoCo


def _rotate(quat: Sequence[float] | FloatArray, vec: Sequence[float] | FloatArray) -> FloatArray:
    """Rotate ``vec`` by the (wxyz) quaternion ``quat``."""
    import mujoco

    q = np.asarray(quat, dtype=np.float64)
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), q / np.linalg.norm(q))
    return out


def _weld_joint(spec: mujoco.MjSpec, joint: Any, angle: float, profile: RobotProfile) -> None:
    """Remove a hinge joint, folding its fixed angle into the child body's frame."""
    import mujoco

    body = joint.parent
    rel = angle - float(joint.ref) * (np.pi / 180.0 if spec.compiler.degree else 1.0)
    if abs(rel) > 0.0:
        if body.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
            raise InputError(
                f"robot profile '{profile.name}': joints.locked.{joint.name}: a nonzero locked "
                f"angle needs body '{body.name}' oriented by 'quat' in the MJCF"
            )
        # Rotating the body by `rel` about the joint axis through the joint position p:
        # pos' = pos + R (p - R_rel p), quat' = quat * q_rel.
        q = np.asarray(body.quat, dtype=np.float64)
        p = np.asarray(joint.pos, dtype=np.float64)
        axis = np.asarray(joint.axis, dtype=np.float64)
        q_rel = np.zeros(4)
        mujoco.mju_axisAngle2Quat(q_rel, axis / np.linalg.norm(axis), rel)
        q_new = np.zeros(4)
        mujoco.mju_mulQuat(q_new, q / np.linalg.norm(q), q_rel)
        body.pos = np.asarray(body.pos) + _rotate(q, p - _rotate(q_rel, p))
        body.quat = q_new
    spec.delete(joint)


def _drop_meshes(spec: mujoco.MjSpec) -> None:
    """Delete every mesh geom, then every mesh."""
    import mujoco

    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)


def _add_scene(spec: mujoco.MjSpec) -> None:
    import mujoco

    for light in spec.lights:
        light.castshadow = False
    for material in spec.materials:
        material.reflectance = 0.0
    spec.add_texture(
        name="gmpctl_floor_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=256,
        height=256,
        rgb1=[0.45, 0.47, 0.5],
        rgb2=[0.35, 0.37, 0.4],
    )
    floor_material = spec.add_material(name="gmpctl_floor", texrepeat=[1.0, 1.0], reflectance=0.0)
    floor_material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "gmpctl_floor_grid"
    floor_material.texuniform = True
    spec.worldbody.add_geom(
        name=FLOOR_GEOM,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        material="gmpctl_floor",
        group=0,
    )
    spec.worldbody.add_light(
        name="gmpctl_sun",
        pos=[0.0, 0.0, 4.0],
        dir=[0.0, 0.0, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        castshadow=False,
        diffuse=[0.6, 0.6, 0.6],
        ambient=[0.3, 0.3, 0.3],
    )


def _check_joints(spec: mujoco.MjSpec, profile: RobotProfile) -> None:
    import mujoco

    names = {j.name for j in spec.joints}
    for group, joints in (
        ("active", profile.joints.active),
        ("locked", list(profile.joints.locked)),
    ):
        for name in joints:
            if name not in names:
                raise InputError(
                    f"robot profile '{profile.name}': joints.{group}: '{name}' is not a joint "
                    f"of {robot_xml_path(profile).name}"
                )
            if spec.joint(name).type != mujoco.mjtJoint.mjJNT_HINGE:
                raise InputError(
                    f"robot profile '{profile.name}': joints.{group}: '{name}' is not a hinge"
                )


def load_mujoco_model(
    profile: RobotProfile,
    scene: bool = True,
    *,
    lock_joints: bool = True,
    actuators: ActuatorMode = "torque",
    meshes: bool = True,
    customize: Callable[[mujoco.MjSpec], None] | None = None,
) -> mujoco.MjModel:
    """Compile the robot of ``profile`` into a MuJoCo model.

    - ``scene``: add a flat floor plane (geom ``floor``) and a light; shadows and
      reflections are switched off everywhere.
    - ``lock_joints``: remove the profile's locked joints from the model, welding
      their bodies at the locked angle (qpos then holds base + active joints only).
    - ``actuators``: ``"torque"`` replaces the model's actuators by one motor per
      active joint, in the profile's joint order, with ctrlrange = +-torque limit
      (so ``data.ctrl[i]`` is the torque of active joint ``i``); ``"model"`` keeps
      the MJCF's actuators (minus those of removed joints); ``"pd"`` adds one position
      servo per active joint with the profile's gains, ``torque = kp (ctrl - q) - kd qdot``
      clipped to +-torque limit, evaluated by MuJoCo at every physics step (so
      ``data.ctrl[i]`` is the target angle of active joint ``i``, in rad).

    - ``meshes``: with False, every mesh geom and mesh is left out: kinematics and
      primitive collision geoms (the feet of the shipped robots) are unchanged, and the
      compile takes a few ms instead of ~0.5-0.7 s (reading and processing the mesh files
      dominates). For kinematic uses only: no rendering, no mesh collisions.

    - ``customize``: called with the spec just before it is compiled (a task adds its
      sensors, for example).

    The physics timestep comes from ``profile.physics.timestep``; the model has one
    keyframe, ``default``, holding the profile's default pose.
    """
    import mujoco

    xml = robot_xml_path(profile)
    try:
        spec = mujoco.MjSpec.from_file(str(xml))
    except ValueError as exc:
        raise InputError(f"{xml}: cannot parse MJCF: {exc}") from None
    _check_joints(spec, profile)
    spec.option.timestep = profile.physics.timestep
    for key in list(spec.keys):
        spec.delete(key)

    removed: set[str] = set()
    if lock_joints:
        for name, angle in profile.joints.locked.items():
            _weld_joint(spec, spec.joint(name), angle, profile)
            removed.add(name)
    for act in list(spec.actuators):
        if actuators in ("torque", "pd") or act.target in removed:
            spec.delete(act)
    if actuators == "pd":
        for name in profile.joints.active:
            gains = profile.gains(name)
            gainprm = np.zeros(10)
            gainprm[0] = gains.kp
            biasprm = np.zeros(10)
            biasprm[1], biasprm[2] = -gains.kp, -gains.kd
            spec.add_actuator(
                name=f"gmpctl_{name}",
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                gainprm=gainprm,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                biasprm=biasprm,
                ctrllimited=False,
                forcelimited=True,
                forcerange=[-gains.torque_limit, gains.torque_limit],
            )
    if actuators == "torque":
        for name in profile.joints.active:
            limit = profile.gains(name).torque_limit
            spec.add_actuator(
                name=f"gmpctl_{name}",
                target=name,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                ctrllimited=True,
                ctrlrange=[-limit, limit],
            )
    if not meshes:
        _drop_meshes(spec)
    if scene:
        _add_scene(spec)
    if customize is not None:
        customize(spec)
    spec.add_key(name=DEFAULT_KEY)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise InputError(f"{xml}: MuJoCo cannot compile the robot model: {exc}") from None
    index = mujoco_index(profile, model)
    model.key_qpos[0] = index.qpos()
    return model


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


_LIMITS: dict[str, tuple[FloatArray, FloatArray]] = {}


def joint_limits(profile: RobotProfile) -> tuple[FloatArray, FloatArray]:
    """(J,) lower and upper limits of the profile's active joints (the one owner of joint
    limits: retargeting bounds, quality figures and the prior's figures read them here;
    the MuJoCo model's ranges are the same numbers, read from the same file)."""
    key = json.dumps([str(profile.source), profile.canonical_dict()], sort_keys=True)
    if key not in _LIMITS:
        _LIMITS[key] = load_pinocchio_model(profile).active_limits()
    return _LIMITS[key]
