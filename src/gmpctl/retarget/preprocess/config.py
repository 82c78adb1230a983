"""The preprocessing settings (:class:`PreprocessConfig`: contacts, floor, rate, scale) and its
result."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from gmpctl.retarget.human import FloatArray, HumanMotion

IntArray = NDArray[np.int64]

#: Suffix of the name of a mirrored clip.
MIRROR_SUFFIX = "-mirror"
_LEFT, _RIGHT = "left_", "right_"
_LEG = ("hip", "knee", "ankle")
_ROBUST_ITERATIONS = 2
_BISQUARE_C = 6.0
_MIN_RESIDUAL = 1e-6  # m: below this the fit is exact and needs no robustness


# --------------------------------------------------------------------------- config


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ContactConfig(_Model):
    """Foot contact detection (heights above the floor and speeds of the scaled human)."""

    height_on: float = Field(
        default=0.015,
        ge=0,
        description="Sole height in m above the floor below which contact starts.",
    )
    height_off: float = Field(
        default=0.03, ge=0, description="Sole height in m above which contact ends (>= height_on)."
    )
    speed_on: float = Field(
        default=0.7, gt=0, description="Foot speed in m/s below which contact may start."
    )
    speed_off: float = Field(
        default=1.0, gt=0, description="Foot speed in m/s above which contact ends (>= speed_on)."
    )
    min_contact_frames: int = Field(
        default=4, ge=1, description="Contact runs shorter than this many frames are dropped."
    )
    min_flight_frames: int = Field(
        default=3,
        ge=1,
        description="Gaps between contacts shorter than this many frames are filled.",
    )

    @model_validator(mode="after")
    def _hysteresis_order(self) -> ContactConfig:
        if self.height_off < self.height_on:
            raise ValueError(f"height_off {self.height_off} must be >= height_on {self.height_on}")
        if self.speed_off < self.speed_on:
            raise ValueError(f"speed_off {self.speed_off} must be >= speed_on {self.speed_on}")
        return self


class FloorConfig(_Model):
    """Floor height estimation from the feet during contact."""

    model: Literal["lowess", "constant"] = Field(
        default="lowess",
        description="'lowess': robust local-linear fit over time (follows slow drift); "
        "'constant': one height for the whole clip.",
    )
    bandwidth_s: float = Field(
        default=1.5, gt=0, description="Half-width in s of the tricube kernel of the 'lowess' fit."
    )
    clearance: float = Field(
        default=0.02,
        ge=0,
        description="Height in m of the foot's lowest contact joint above the floor when the "
        "foot is flat (joint centres sit above the sole).",
    )
    iterations: int = Field(
        default=3, ge=1, description="Alternations of floor fit and contact detection."
    )


#: Highest output rate in Hz: the BVH frame times reach 10 kHz, the robot's control runs at
#: 50 Hz; a rate of 1e9 asked for billions of frames (25 GiB before anything failed).
MAX_FPS = 1000.0


class PreprocessConfig(_Model):
    """How a BVH clip becomes a :class:`HumanMotion`."""

    fps: Annotated[float, Field(gt=0, le=MAX_FPS)] | None = Field(
        default=None, description="Output rate in Hz; None uses the robot profile's motion_fps."
    )
    scale: Literal["leg"] | PositiveFloat = Field(
        default="leg",
        description="'leg': robot leg length (hip-knee-ankle at the default pose) / human leg "
        "length (median of hip-knee + knee-ankle); or a fixed factor.",
    )
    heading_window_s: float = Field(
        default=0.5, gt=0, description="Initial span in s over which the facing is averaged."
    )
    reference_frame_speed: PositiveFloat | None = Field(
        default=15.0,
        description="Drop leading frames from which a joint (relative to the pelvis) moves to "
        "the next frame faster than this many m/s (a T-pose put before the motion); None keeps "
        "every frame.",
    )
    contact: ContactConfig = Field(
        default_factory=ContactConfig, description="Foot contact detection."
    )
    floor: FloorConfig = Field(default_factory=FloorConfig, description="Floor estimation.")
    mirror: bool = Field(
        default=False,
        description="Also produce the left-right mirrored copy (load_human_motions).",
    )


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class Preprocessed:
    """A preprocessed clip and what was removed from it on the way."""

    human: HumanMotion
    floor: FloatArray
    """(T,) floor height in m (scaled frame) subtracted at each frame."""
    dropped_frames: int
    """Leading source frames dropped as reference (T-pose) frames."""

    @property
    def floor_drift(self) -> float:
        """Floor height change in m from the first to the last frame."""
        return float(self.floor[-1] - self.floor[0])
