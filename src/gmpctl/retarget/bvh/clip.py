"""The parsed BVH clip (:class:`BvhClip`), the channel names and the limits of what gmpctl
reads."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gmpctl.core.errors import InputError

FloatArray = NDArray[np.float64]

#: Canonical spelling of every channel name a BVH joint may list.
CHANNEL_NAMES = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Xrotation",
    "Yrotation",
    "Zrotation",
)
_CANONICAL = {name.lower(): name for name in CHANNEL_NAMES}
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}

#: Suffix of the name given to an End Site point (``<parent>_EndSite``).
END_SITE_SUFFIX = "_EndSite"

_SNIFF_BYTES = 8192
_MAX_SHOWN = 40

#: Input bounds, checked before any heavy work (README "Bounds on BVH input"): nesting
#: depth of the HIERARCHY, joints (End Sites included), frames, the frame time (s) and
#: the clip's duration (s), which bounds the frames after resampling to the profile's rate.
MAX_DEPTH = 64
MAX_JOINTS = 1024
#: Frames a clip needs to be retargeted (velocities and contacts need them).
MIN_FRAMES = 3
MAX_FRAMES = 500_000
FRAME_TIME_RANGE = (1e-4, 1.0)
MAX_DURATION_S = 1800.0


@dataclass(frozen=True, eq=False)
class BvhClip:
    """One parsed BVH file: its skeleton (joints and end sites) and its motion."""

    #: The file it was read from (used in error messages).
    source: str
    #: Joint names in file order, parents before children; End Sites included.
    joint_names: tuple[str, ...]
    #: (J,) int64 index of each joint's parent, -1 for a root.
    parents: NDArray[np.int64]
    #: (J, 3) OFFSET of each joint from its parent, in the file's units and axes.
    offsets: FloatArray
    #: Per joint, its channel names (canonical spelling) in file order; () for End Sites.
    channels: tuple[tuple[str, ...], ...]
    #: (J,) True where the point is an End Site (a leaf point, not a joint).
    is_end_site: NDArray[np.bool_]
    #: Seconds per frame, as declared by ``Frame Time:``.
    frame_time: float
    #: (T, C) float64 channel values, one row per frame, columns in channel order.
    motion: FloatArray

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.motion.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of points J (joints and End Sites)."""
        return len(self.joint_names)

    @property
    def n_channels(self) -> int:
        """Number of channel values C per frame."""
        return int(self.motion.shape[1])

    @property
    def fps(self) -> float:
        """Frames per second (1 / frame_time)."""
        return 1.0 / self.frame_time

    @property
    def channel_starts(self) -> NDArray[np.int64]:
        """(J,) first motion column of each joint's channels."""
        counts = np.array([len(c) for c in self.channels], dtype=np.int64)
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)

    def index(self, name: str) -> int:
        """Index of the joint (or End Site) called ``name``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise InputError(
                f"{self.source}: no joint named {name!r}; joints: {format_names(self.joint_names)}"
            ) from None

    def joint_channels(self, joint: int) -> FloatArray:
        """(T, k) motion columns of one joint."""
        start = int(self.channel_starts[joint])
        return self.motion[:, start : start + len(self.channels[joint])]


def format_names(names: Sequence[str], limit: int = _MAX_SHOWN) -> str:
    """Names as one comma-separated line, truncated after ``limit`` entries."""
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... (+{len(names) - limit} more)"
    return shown
