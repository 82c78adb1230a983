"""The locomotion model: the profile's robot with PD servos on a floor, plus the contact
sensors the task reads (feet on the floor, self-collisions, falls onto the floor)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from gmpctl.core.robot_model import FLOOR_GEOM, MujocoIndex, load_mujoco_model, mujoco_index
from gmpctl.core.robot_profile import RobotProfile

#: MuJoCo contact-sensor data bits and reductions (``<contact data=... reduce=...>``).
_FOUND, _FOUND_FORCE = 1, 3
_REDUCE_NONE, _REDUCE_NETFORCE = 0, 3


@dataclass(frozen=True)
class SensorLayout:
    """Where the task's sensors sit in ``sensordata``."""

    foot_found: tuple[int, int]
    foot_force: tuple[slice, slice]
    self_found: int
    fall_found: tuple[int, ...]


@dataclass(frozen=True)
class Scene:
    """The compiled model, its index and its sensor layout."""

    model: Any
    index: MujocoIndex
    sensors: SensorLayout

    @property
    def body_weight(self) -> float:
        """The robot's weight in the nominal model (its bodies' masses times gravity), N."""
        return float(self.model.body_mass.sum()) * float(-self.model.opt.gravity[2])


def _bodies(spec: Any, patterns: list[str]) -> list[str]:
    names = [b.name for b in spec.bodies if b.name]
    return [n for n in names if any(re.fullmatch(p, n) for p in patterns)]


def build_scene(profile: RobotProfile, *, meshes: bool = True) -> Scene:
    """Compile the task model of ``profile``."""
    import mujoco

    feet: list[str] = []
    falls: list[str] = []
    base = profile.model.base_body

    def add_sensors(spec: Any) -> None:
        for side in ("left", "right"):
            key = getattr(profile.feet, side).keypoint
            body = profile.keypoints[key].body
            if body is None:  # a site keypoint: its parent body
                body = spec.site(profile.keypoints[key].site).parent.name
            feet.append(body)
            spec.add_sensor(
                name=f"gmpctl_foot_{side}",
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_XBODY,
                objname=body,
                reftype=mujoco.mjtObj.mjOBJ_GEOM,
                refname=FLOOR_GEOM,
                intprm=[_FOUND_FORCE, _REDUCE_NETFORCE, 1],
            )
        spec.add_sensor(
            name="gmpctl_self_collision",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_XBODY,
            objname=base,
            reftype=mujoco.mjtObj.mjOBJ_XBODY,
            refname=base,
            intprm=[_FOUND, _REDUCE_NONE, 1],
        )
        for body in _bodies(spec, list(profile.contacts.terminate)):
            falls.append(body)
            spec.add_sensor(
                name=f"gmpctl_fall_{body}",
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                objname=body,
                reftype=mujoco.mjtObj.mjOBJ_GEOM,
                refname=FLOOR_GEOM,
                intprm=[_FOUND, _REDUCE_NONE, 1],
            )

    model = load_mujoco_model(profile, actuators="pd", meshes=meshes, customize=add_sensors)
    adr = {model.sensor(i).name: int(model.sensor_adr[i]) for i in range(model.nsensor)}
    left, right = adr["gmpctl_foot_left"], adr["gmpctl_foot_right"]
    sensors = SensorLayout(
        foot_found=(left, right),
        foot_force=(slice(left + 1, left + 4), slice(right + 1, right + 4)),
        self_found=adr["gmpctl_self_collision"],
        fall_found=tuple(adr[f"gmpctl_fall_{b}"] for b in falls),
    )
    return Scene(model, mujoco_index(profile, model), sensors)
