"""The protobuf schema of a motion frame (``gmpctl.MotionFrame``) and the file's constants."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.records import Schema
from mcap.writer import CompressionType

from gmpctl.core import conventions

#: Version of the layout above; bump on any incompatible change.
SCHEMA_VERSION = 1
METADATA_NAME = "gmpctl.motion"
STATE_TOPIC = "/motion/state"
STATE_SCHEMA = "gmpctl.MotionFrame"
TF_TOPIC = "/motion/tf"
KEYPOINT_TOPIC = "/motion/keypoints"
WORLD_FRAME_ID = "world"
BASE_FRAME_ID = "base"
#: ``Motion.metadata`` keys that also have a fixed place in the metadata record.
PASSTHROUGH_KEYS = ("profile", "source", "artifact_id", "start_time_ns")

#: Default rate of the Foxglove viewer channels (the state channel has every frame).
DEFAULT_VIEW_RATE_HZ = 25.0

_CHUNK_BYTES = 1 << 20
_COMPRESSION = CompressionType.LZ4
_NS = 1_000_000_000
_PROTO_FILE = "gmpctl/motion_frame.proto"

PathLike = str | os.PathLike[str]
_Ints = npt.NDArray[np.int64]


# --------------------------------------------------------------------------- frame schema


@dataclass(frozen=True)
class _Field:
    name: str
    number: int
    is_bool: bool
    comment: str


_FIELDS = (
    _Field("time", 1, False, "Seconds since the first frame (= (log_time - start) / 1e9)."),
    _Field("base_pos", 2, False, "Base position [x, y, z] in the world frame, m."),
    _Field(
        f"base_quat_{conventions.QUAT_ORDER}",
        3,
        False,
        "Base orientation (world from base), unit quaternion in order "
        f"{conventions.QUAT_ORDER} (scalar first).",
    ),
    _Field("joint_pos", 4, False, "Joint positions, rad, ordered as metadata joint_names."),
    _Field(
        f"base_lin_vel_{conventions.BASE_VELOCITY_FRAME}",
        5,
        False,
        f"Base linear velocity [x, y, z], m/s, in the {conventions.BASE_VELOCITY_FRAME} frame.",
    ),
    _Field(
        f"base_ang_vel_{conventions.BASE_VELOCITY_FRAME}",
        6,
        False,
        f"Base angular velocity [x, y, z], rad/s, in the {conventions.BASE_VELOCITY_FRAME} frame.",
    ),
    _Field(
        "keypoint_pos_world",
        7,
        False,
        "Keypoint positions in the world frame, m: K x [x, y, z] row-major, "
        "ordered as metadata keypoint_names.",
    ),
    _Field("foot_contact", 8, True, "Foot contact flags, ordered as metadata foot_names."),
    _Field(
        "command",
        9,
        False,
        "Velocity command [vx m/s, vy m/s, yaw rate rad/s] in the heading frame; "
        "empty when the motion has no command.",
    ),
)
_MESSAGE_COMMENT = (
    f"One frame of a gmpctl motion. World frame: {conventions.WORLD_FRAME}. "
    f"Quaternion order {conventions.QUAT_ORDER}; base velocities in the "
    f"{conventions.BASE_VELOCITY_FRAME} frame; SI units. Stored as float64."
)


def _state_schema_bytes() -> bytes:
    """The ``FileDescriptorSet`` of ``gmpctl.MotionFrame``, with field comments."""
    fd = descriptor_pb2.FileDescriptorProto(name=_PROTO_FILE, package="gmpctl", syntax="proto3")
    msg = fd.message_type.add(name=STATE_SCHEMA.split(".")[-1])
    fdp = descriptor_pb2.FieldDescriptorProto
    info = fd.source_code_info
    info.location.add(path=[4, 0], span=[0, 0, 0], leading_comments=_MESSAGE_COMMENT)
    for index, spec in enumerate(_FIELDS):
        scalar = spec.number == 1
        msg.field.add(
            name=spec.name,
            number=spec.number,
            json_name=spec.name,
            type=fdp.TYPE_BOOL if spec.is_bool else fdp.TYPE_DOUBLE,
            label=fdp.LABEL_OPTIONAL if scalar else fdp.LABEL_REPEATED,
        )
        info.location.add(path=[4, 0, 2, index], span=[0, 0, 0], leading_comments=spec.comment)
    return bytes(descriptor_pb2.FileDescriptorSet(file=[fd]).SerializeToString())


def _message_class(schema: Schema) -> Any:
    """A protobuf message class for ``schema`` built from the file's own descriptor set."""
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
