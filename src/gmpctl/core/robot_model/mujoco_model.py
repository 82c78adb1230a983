"""The MuJoCo model of a profile: locked joints welded, meshes dropped where asked, the floor
scene, actuators."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.robot_model.files import (
    DEFAULT_KEY,
    FLOOR_GEOM,
    ActuatorMode,
    _rotate,
    robot_xml_path,
)
from gmpctl.core.robot_model.index import mujoco_index
from gmpctl.core.robot_profile import RobotProfile

if TYPE_CHECKING:
    from pathlib import Path

    import mujoco

# ---------------------------------------------------------------------- MuJoCo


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
    # The floor outranks every robot geom, so its friction (the one domain randomisation
    # draws) is every floor contact's: MuJoCo takes a contact's parameters from the geom of
    # higher priority, and Menagerie's G1 feet carry priority 1 with friction 0.6, which
    # made every floor contact 0.6 whatever the floor's friction was.
    priority = max((int(g.priority) for g in spec.geoms), default=0) + 1
    spec.worldbody.add_geom(
        name=FLOOR_GEOM,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        material="gmpctl_floor",
        group=0,
        priority=priority,
        friction=[1.0, 0.005, 0.0001],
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

    xml = robot_xml_path(profile)
    spec = _read_spec(xml, profile)

    removed: set[str] = set()
    if lock_joints:
        for name, angle in profile.joints.locked.items():
            _weld_joint(spec, spec.joint(name), angle, profile)
            removed.add(name)
    _set_actuators(spec, profile, actuators, removed)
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


def _read_spec(xml: Path, profile: RobotProfile) -> mujoco.MjSpec:
    """The robot's MJCF as a spec, its joints checked against the profile, at the
    profile's timestep and without the file's keyframes."""
    import mujoco

    try:
        spec = mujoco.MjSpec.from_file(str(xml))
    except ValueError as exc:
        raise InputError(f"{xml}: cannot parse MJCF: {exc}") from None
    _check_joints(spec, profile)
    spec.option.timestep = profile.physics.timestep
    for key in list(spec.keys):
        spec.delete(key)
    return spec


def _set_actuators(
    spec: mujoco.MjSpec, profile: RobotProfile, actuators: ActuatorMode, removed: set[str]
) -> None:
    """Replace the spec's actuators as ``load_mujoco_model``'s ``actuators`` says."""
    import mujoco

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
