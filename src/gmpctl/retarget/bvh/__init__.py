"""BVH motion capture: a strict, fast parser and vectorised forward kinematics.

``parse_bvh`` reads the HIERARCHY token by token (so tokens may be split across
lines, separated by any whitespace, with CRLF, CR or LF line ends) and the MOTION
block line by line (one frame per line, all frames converted to float64 at once).
Every malformed input raises :class:`~gmpctl.core.errors.InputError` naming the
file and the line.

Conventions of the BVH format used here (the same as the independent reader
``bvhio``):

* Euler angles are in degrees and are intrinsic rotations composed in the order
  the channels are listed: channels ``Zrotation Xrotation Yrotation`` give
  ``R = Rz @ Rx @ Ry``. A joint may list any subset of the three rotation
  channels, in any order.
* A joint's local translation is its OFFSET; a position channel *replaces* the
  matching OFFSET component (it is not added to it). This holds for the root and
  for any other joint that has position channels.
* End Sites carry no channels; they are kept as extra leaf points named
  ``<parent>_EndSite`` and flagged in :attr:`BvhClip.is_end_site`.

``to_world`` maps positions from a BVH's own frame (Y-up or Z-up, any unit) to
gmpctl's world frame (see :mod:`gmpctl.core.conventions`).
"""

from gmpctl.retarget.bvh.clip import (
    CHANNEL_NAMES,
    END_SITE_SUFFIX,
    FRAME_TIME_RANGE,
    MAX_DEPTH,
    MAX_DURATION_S,
    MAX_FRAMES,
    MAX_JOINTS,
    MIN_FRAMES,
    BvhClip,
    format_names,
)
from gmpctl.retarget.bvh.fk import axis_rotation, euler_to_matrix, forward_kinematics
from gmpctl.retarget.bvh.frames import rotations_to_world, to_world, world_axes, world_positions
from gmpctl.retarget.bvh.parse import parse_bvh

__all__ = [
    "CHANNEL_NAMES",
    "END_SITE_SUFFIX",
    "FRAME_TIME_RANGE",
    "MAX_DEPTH",
    "MAX_DURATION_S",
    "MAX_FRAMES",
    "MAX_JOINTS",
    "MIN_FRAMES",
    "BvhClip",
    "axis_rotation",
    "euler_to_matrix",
    "format_names",
    "forward_kinematics",
    "parse_bvh",
    "rotations_to_world",
    "to_world",
    "world_axes",
    "world_positions",
]
