"""Writing a motion log: file and channel metadata, the streams, the MCAP writer."""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
from mcap.writer import Writer

from gmpctl import __version__
from gmpctl.core import conventions
from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.motionlog.codec import _encode_frames
from gmpctl.core.motionlog.foxglove import (
    _encode_keypoints,
    _encode_transforms,
    _point_cloud_schema,
    _tf_schema,
)
from gmpctl.core.motionlog.schema import (
    _CHUNK_BYTES,
    _COMPRESSION,
    _NS,
    DEFAULT_VIEW_RATE_HZ,
    KEYPOINT_TOPIC,
    METADATA_NAME,
    PASSTHROUGH_KEYS,
    SCHEMA_VERSION,
    STATE_SCHEMA,
    STATE_TOPIC,
    TF_TOPIC,
    PathLike,
    _Ints,
    _state_schema_bytes,
)

# --------------------------------------------------------------------------- file metadata


def _start_time_ns(motion: Motion) -> int:
    raw = motion.metadata.get("start_time_ns", "0")
    if not (raw.isascii() and raw.isdigit()):
        raise InputError(
            f"Motion.metadata['start_time_ns']: {raw!r}; expected a non-negative integer (ns)"
        )
    return int(raw)


#: File metadata keys a motion's own ``metadata`` may not use (the log's own entries;
#: ``start_time_ns`` is a passthrough key: a motion may set it, as an integer).
RESERVED_KEYS = frozenset(
    {
        "schema_version", "fps", "frames", "joint_names", "keypoint_names", "foot_names",
        "has_command", "quat_order", "base_velocity_frame", "world_frame", "units",
        "stored_precision", "state_topic", "writer", "metadata_keys",
    }
)  # fmt: skip


def _file_metadata(motion: Motion, start_ns: int) -> dict[str, str]:
    fixed = {
        "schema_version": str(SCHEMA_VERSION),
        "fps": repr(motion.fps),
        "frames": str(motion.n_frames),
        "joint_names": json.dumps(list(motion.joint_names)),
        "keypoint_names": json.dumps(list(motion.keypoint_names)),
        "foot_names": json.dumps(list(motion.foot_names)),
        "has_command": json.dumps(motion.command is not None),
        "quat_order": conventions.QUAT_ORDER,
        "base_velocity_frame": conventions.BASE_VELOCITY_FRAME,
        "world_frame": conventions.WORLD_FRAME,
        "units": f"{conventions.LENGTH_UNIT}, {conventions.ANGLE_UNIT}, {conventions.TIME_UNIT}",
        "stored_precision": "float64",
        "state_topic": STATE_TOPIC,
        "writer": f"gmpctl {__version__}",
        "metadata_keys": json.dumps(sorted(motion.metadata)),
    }
    assert set(fixed) == RESERVED_KEYS
    clash = sorted(RESERVED_KEYS & set(motion.metadata))
    if clash:
        raise InputError(
            f"Motion.metadata: keys {clash} are reserved by the motion log; use other names"
        )
    passthrough = {k: motion.metadata.get(k, "") for k in PASSTHROUGH_KEYS}
    passthrough["start_time_ns"] = str(start_ns)
    return {**fixed, **passthrough, **motion.metadata}


def _channel_metadata(motion: Motion) -> dict[str, str]:
    return {
        "joint_names": json.dumps(list(motion.joint_names)),
        "keypoint_names": json.dumps(list(motion.keypoint_names)),
        "foot_names": json.dumps(list(motion.foot_names)),
        "quat_order": conventions.QUAT_ORDER,
        "base_velocity_frame": conventions.BASE_VELOCITY_FRAME,
    }


# --------------------------------------------------------------------------- writing


@dataclass(frozen=True)
class _Stream:
    """One channel to write: its schema and the payloads of frames ``0, stride, 2*stride..``."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema: bytes
    payloads: list[bytes]
    stride: int = 1
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def message_encoding(self) -> str:
        return "json" if self.schema_encoding == "jsonschema" else self.schema_encoding


def frame_times_ns(n_frames: int, fps: float, start_ns: int = 0) -> _Ints:
    """Log times of frames ``0..n_frames-1``: ``start_ns + round(i * 1e9 / fps)``."""
    return start_ns + np.rint(np.arange(n_frames) * (_NS / fps)).astype(np.int64)


def _view_stride(fps: float, view_rate_hz: float | None) -> int:
    if view_rate_hz is None:
        return 1
    if not view_rate_hz > 0:
        raise InputError(f"view_rate_hz: {view_rate_hz}; expected a positive rate or None")
    return max(1, round(fps / view_rate_hz))


def _state_stream(motion: Motion) -> _Stream:
    meta = _channel_metadata(motion)
    return _Stream(
        STATE_TOPIC,
        STATE_SCHEMA,
        "protobuf",
        _state_schema_bytes(),
        _encode_frames(motion),
        1,
        meta,
    )


def _viewer_streams(motion: Motion, times: _Ints, stride: int) -> list[_Stream]:
    frames = np.arange(0, motion.n_frames, stride)
    tf = _encode_transforms(motion, frames, times)
    streams = [_Stream(TF_TOPIC, "foxglove.FrameTransform", "jsonschema", _tf_schema(), tf, stride)]
    if motion.keypoint_names:
        cloud = _encode_keypoints(motion, frames, times)
        meta = {"keypoint_names": json.dumps(list(motion.keypoint_names))}
        schema = _point_cloud_schema()
        streams.append(
            _Stream(
                KEYPOINT_TOPIC, "foxglove.PointCloud", "jsonschema", schema, cloud, stride, meta
            )
        )
    return streams


def _write_mcap(out: IO[bytes], meta: dict[str, str], streams: list[_Stream], times: _Ints) -> None:
    writer = Writer(out, chunk_size=4 * _CHUNK_BYTES, compression=_COMPRESSION)
    writer.start(profile="", library=f"gmpctl/{__version__}")
    ids = []
    for s in streams:
        schema_id = writer.register_schema(s.schema_name, s.schema_encoding, s.schema)
        ids.append(writer.register_channel(s.topic, s.message_encoding, schema_id, s.metadata))
    writer.add_metadata(METADATA_NAME, meta)
    block = max(1, _CHUNK_BYTES // (len(streams[0].payloads[0]) + 31))
    all_times = times.tolist()
    for lo in range(0, len(all_times), block):
        hi = min(lo + block, len(all_times))
        for channel_id, s in zip(ids, streams, strict=True):
            _add_block(
                writer, channel_id, s, all_times, range(-(-lo // s.stride), -(-hi // s.stride))
            )
    writer.finish()


def _add_block(
    writer: Writer, channel_id: int, stream: _Stream, times: list[int], messages: range
) -> None:
    """The given messages of one stream, closed as a chunk of their own."""
    add, payloads, stride = writer.add_message, stream.payloads, stream.stride
    for j in messages:
        frame = j * stride
        add(channel_id, times[frame], payloads[j], times[frame], frame)
    writer.flush()


def write_motion(
    path: PathLike, motion: Motion, *, view_rate_hz: float | None = DEFAULT_VIEW_RATE_HZ
) -> Path:
    """Write ``motion`` to ``path`` as a motion log (atomically: temp file, then rename).

    ``/motion/state`` holds every frame. The Foxglove channels hold every k-th frame,
    ``k = max(1, round(fps / view_rate_hz))``; ``view_rate_hz=None`` writes them for every
    frame. Returns ``path``.
    """
    path = Path(path)
    start_ns = _start_time_ns(motion)
    meta = _file_metadata(motion, start_ns)
    times = frame_times_ns(motion.n_frames, motion.fps, start_ns)
    stride = _view_stride(motion.fps, view_rate_hz)
    streams = [_state_stream(motion), *_viewer_streams(motion, times, stride)]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with tmp.open("xb") as out:
            _write_mcap(out, meta, streams, times)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
