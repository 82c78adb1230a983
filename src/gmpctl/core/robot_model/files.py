"""Where a robot's model files are: the profile's model file, its licence; the names gmpctl
adds to a model."""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import RobotProfile

if TYPE_CHECKING:
    pass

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


def _rotate(quat: Sequence[float] | FloatArray, vec: Sequence[float] | FloatArray) -> FloatArray:
    """Rotate ``vec`` by the (wxyz) quaternion ``quat``."""
    import mujoco

    q = np.asarray(quat, dtype=np.float64)
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), q / np.linalg.norm(q))
    return out
