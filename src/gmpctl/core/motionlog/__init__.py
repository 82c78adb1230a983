"""Motion logs: a :class:`~gmpctl.core.motion.Motion` as one self-describing MCAP file.

Layout of a file written by :func:`write_motion` (``SCHEMA_VERSION`` 1):

* ``/motion/state`` (schema ``gmpctl.MotionFrame``, protobuf, the schema record holds a
  ``FileDescriptorSet`` with a comment on every field): one message per frame with the
  frame time, base position, base orientation (``QUAT_ORDER``), joint positions (ordered
  as ``joint_names``), base linear and angular velocity (``BASE_VELOCITY_FRAME``),
  keypoint positions (world), foot contacts and the command when the motion has one.
  Values are stored as float64, so a round trip is bit-exact.
* ``/motion/tf`` (``foxglove.FrameTransform``, JSON): the base pose, ``world`` -> ``base``,
  for Foxglove's 3D panel.
* ``/motion/keypoints`` (``foxglove.PointCloud``, JSON, float32 points in ``world``): the
  keypoints (absent when the motion has none).
* A metadata record ``gmpctl.motion``: schema version, fps, frame count, the name lists,
  the conventions, and every ``Motion.metadata`` entry (listed in ``metadata_keys``).

The two viewer channels carry every k-th frame (``DEFAULT_VIEW_RATE_HZ``, 25 Hz, unless
``write_motion(view_rate_hz=...)`` says otherwise); they are for looking at, never read
back. Every message has ``log_time == publish_time == start_time_ns + round(i * 1e9 /
fps)`` for its frame ``i`` (``start_time_ns`` is ``Motion.metadata["start_time_ns"]`` when
given, else 0) and ``sequence == i``. Chunks are lz4-compressed and each holds one
channel, so reading the state skips the viewer channels.

Why protobuf: JSON state messages cost ~2 s to encode and ~1.4 s to decode for 50k frames
here (and 84 MB), too slow; the protobuf encoding of a frame has a fixed layout for a
given file, so both directions work on whole ``(T, bytes)`` arrays with numpy, while any
protobuf reader (Foxglove, ``mcap`` + ``protobuf``) decodes the messages from the schema
alone. Frames encoded differently (by another protobuf writer) are read through the
generic protobuf runtime instead. What remains is the ``mcap`` writer's per-message cost
(~3.5 us), hence the decimated viewer channels; lz4 rather than zstd saves ~0.15 s per
50k frames for ~12% more bytes (float64 state data hardly compresses either way).
"""

from gmpctl.core.motionlog.read import read_motion
from gmpctl.core.motionlog.schema import (
    BASE_FRAME_ID,
    DEFAULT_VIEW_RATE_HZ,
    KEYPOINT_TOPIC,
    METADATA_NAME,
    PASSTHROUGH_KEYS,
    SCHEMA_VERSION,
    STATE_SCHEMA,
    STATE_TOPIC,
    TF_TOPIC,
    WORLD_FRAME_ID,
)
from gmpctl.core.motionlog.write import RESERVED_KEYS, frame_times_ns, write_motion

__all__ = [
    "BASE_FRAME_ID",
    "DEFAULT_VIEW_RATE_HZ",
    "KEYPOINT_TOPIC",
    "METADATA_NAME",
    "PASSTHROUGH_KEYS",
    "RESERVED_KEYS",
    "SCHEMA_VERSION",
    "STATE_SCHEMA",
    "STATE_TOPIC",
    "TF_TOPIC",
    "WORLD_FRAME_ID",
    "frame_times_ns",
    "read_motion",
    "write_motion",
]
