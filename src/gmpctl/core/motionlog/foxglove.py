"""The viewer channels: the base pose as ``foxglove.FrameTransform`` and the keypoints as
``foxglove.PointCloud`` (JSON), for looking at, never read back."""

from __future__ import annotations

import base64
import json
from typing import Any

import numpy as np
import numpy.typing as npt

from gmpctl.core import conventions
from gmpctl.core.motion import Motion
from gmpctl.core.motionlog.schema import _NS, BASE_FRAME_ID, WORLD_FRAME_ID, _Ints

# --------------------------------------------------------------------------- viewer channels

_TIME_SCHEMA = {
    "type": "object",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}


def _xyz_schema(keys: str) -> dict[str, Any]:
    return {"type": "object", "properties": {k: {"type": "number"} for k in keys}}


def _tf_schema() -> bytes:
    schema = {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": _TIME_SCHEMA,
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": _xyz_schema("xyz"),
            "rotation": _xyz_schema("xyzw"),
        },
    }
    return json.dumps(schema).encode()


def _point_cloud_schema() -> bytes:
    element = {
        "type": "object",
        "properties": {
            "name": {"type": "string"},
            "offset": {"type": "integer", "minimum": 0},
            "type": {"type": "integer", "description": "foxglove.NumericType (7 = FLOAT32)"},
        },
    }
    schema = {
        "title": "foxglove.PointCloud",
        "description": "A collection of N-dimensional points",
        "type": "object",
        "properties": {
            "timestamp": _TIME_SCHEMA,
            "frame_id": {"type": "string"},
            "pose": {
                "type": "object",
                "properties": {"position": _xyz_schema("xyz"), "orientation": _xyz_schema("xyzw")},
            },
            "point_stride": {"type": "integer", "minimum": 0},
            "fields": {"type": "array", "items": element},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
    }
    return json.dumps(schema).encode()


_TF_TEMPLATE = (
    b'{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"'
    + WORLD_FRAME_ID.encode()
    + b'","child_frame_id":"'
    + BASE_FRAME_ID.encode()
    + b'","translation":{"x":%.9g,"y":%.9g,"z":%.9g},'
    b'"rotation":{"x":%.9g,"y":%.9g,"z":%.9g,"w":%.9g}}'
)
_CLOUD_TEMPLATE = (
    b'{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"'
    + WORLD_FRAME_ID.encode()
    + b'","pose":{"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}},'
    b'"point_stride":12,"fields":[{"name":"x","offset":0,"type":7},'
    b'{"name":"y","offset":4,"type":7},{"name":"z","offset":8,"type":7}],"data":"%s"}'
)


def _encode_transforms(
    motion: Motion, frames: npt.NDArray[np.intp], times_ns: _Ints
) -> list[bytes]:
    """``foxglove.FrameTransform`` JSON (world -> base) of the given frames."""
    sec, nsec = np.divmod(times_ns[frames], _NS)
    quat = motion.base_quat[frames]
    x, y, z, w = (quat[:, conventions.QUAT_ORDER.index(c)] for c in "xyzw")
    columns = (sec, nsec, *motion.base_pos[frames].T, x, y, z, w)
    return [_TF_TEMPLATE % row for row in zip(*(c.tolist() for c in columns), strict=True)]


def _encode_keypoints(motion: Motion, frames: npt.NDArray[np.intp], times_ns: _Ints) -> list[bytes]:
    """``foxglove.PointCloud`` JSON (float32 points in the world frame) of the given frames."""
    # 12 bytes a point is a multiple of 3, so each frame's base64 is a slice of the whole.
    big = float(np.finfo(np.float32).max)
    points = np.clip(motion.keypoint_pos[frames], -big, big).astype("<f4")
    text = base64.b64encode(points.tobytes())
    width = len(text) // len(frames)
    sec, nsec = np.divmod(times_ns[frames], _NS)
    rows = zip(sec.tolist(), nsec.tolist(), range(0, len(text), width), strict=True)
    return [_CLOUD_TEMPLATE % (s, n, text[i : i + width]) for s, n, i in rows]
