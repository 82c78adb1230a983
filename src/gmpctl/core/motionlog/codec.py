"""Frames <-> protobuf bytes with numpy: the fixed layout of a file's frames, and the generic
protobuf decoding of frames laid out otherwise."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from google.protobuf.message import DecodeError
from mcap.records import Schema

from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.motionlog.schema import _FIELDS, STATE_TOPIC, _message_class

# --------------------------------------------------------------------------- frame layout


@dataclass(frozen=True)
class _Segment:
    """One field of a frame message: ``header`` bytes then ``count`` fixed-size values."""

    name: str
    header: bytes
    count: int
    is_bool: bool

    @property
    def width(self) -> int:
        return len(self.header) + self.count * (1 if self.is_bool else 8)


def _varint(value: int) -> bytes:
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _layout(counts: dict[str, int]) -> list[_Segment]:
    """The fixed byte layout of every frame for the given value counts (0: field absent)."""
    segments = [_Segment("time", _varint(1 << 3 | 1), 1, False)]
    for spec in _FIELDS[1:]:
        n = counts[spec.name]
        if n:
            nbytes = n * (1 if spec.is_bool else 8)
            header = _varint(spec.number << 3 | 2) + _varint(nbytes)
            segments.append(_Segment(spec.name, header, n, spec.is_bool))
    return segments


def _counts(n_joints: int, n_keypoints: int, n_feet: int, has_command: bool) -> dict[str, int]:
    values = (1, 3, 4, n_joints, 3, 3, 3 * n_keypoints, n_feet, 3 if has_command else 0)
    return {spec.name: n for spec, n in zip(_FIELDS, values, strict=True)}


def _frame_values(motion: Motion) -> dict[str, npt.NDArray[Any]]:
    t = motion.n_frames
    names = [spec.name for spec in _FIELDS]
    arrays = [
        motion.time[:, None],
        motion.base_pos,
        motion.base_quat,
        motion.joint_pos,
        motion.base_lin_vel,
        motion.base_ang_vel,
        motion.keypoint_pos.reshape(t, -1),
        motion.foot_contact,
        motion.command if motion.command is not None else np.zeros((t, 0)),
    ]
    return dict(zip(names, arrays, strict=True))


def _encode_frames(motion: Motion) -> list[bytes]:
    """Every frame's protobuf bytes, built as one ``(T, width)`` byte array."""
    t = motion.n_frames
    counts = _counts(
        len(motion.joint_names),
        len(motion.keypoint_names),
        len(motion.foot_names),
        motion.command is not None,
    )
    values = _frame_values(motion)
    parts: list[npt.NDArray[np.uint8]] = []
    for seg in _layout(counts):
        parts.append(np.broadcast_to(np.frombuffer(seg.header, np.uint8), (t, len(seg.header))))
        dtype = np.uint8 if seg.is_bool else np.dtype("<f8")
        data = np.ascontiguousarray(values[seg.name], dtype=dtype)
        parts.append(data.view(np.uint8).reshape(t, -1))
    return _split_rows(np.concatenate(parts, axis=1))


def _split_rows(table: npt.NDArray[np.uint8]) -> list[bytes]:
    blob = table.tobytes()
    width = table.shape[1]
    return [blob[i : i + width] for i in range(0, len(blob), width)]


def _decode_fast(datas: Sequence[bytes], layout: list[_Segment]) -> dict[str, Any] | None:
    """Decode frames laid out exactly as :func:`_encode_frames` writes them, else ``None``."""
    width = sum(seg.width for seg in layout)
    if any(len(d) != width for d in datas):
        return None
    table = np.frombuffer(b"".join(datas), np.uint8).reshape(len(datas), width)
    out: dict[str, Any] = {}
    start = 0
    for seg in layout:
        mid, end = start + len(seg.header), start + seg.width
        if not (table[:, start:mid] == np.frombuffer(seg.header, np.uint8)).all():
            return None
        body = np.ascontiguousarray(table[:, mid:end])
        if seg.is_bool and (body > 1).any():
            return None
        out[seg.name] = body.astype(np.bool_) if seg.is_bool else body.view("<f8").astype(float)
        start = end
    return out


def _decode_generic(
    path: Path, schema: Schema, datas: Sequence[bytes], layout: list[_Segment]
) -> dict[str, Any]:
    """Decode frames with the protobuf runtime (any valid encoding of the schema)."""
    try:
        cls = _message_class(schema)
        messages = [cls.FromString(d) for d in datas]
    except (DecodeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(
            f"{path}: {STATE_TOPIC} messages do not decode as {schema.name}: {exc}"
        ) from exc
    out: dict[str, Any] = {}
    for seg in layout:
        if seg.name == "time":
            continue
        rows = [list(getattr(m, seg.name)) for m in messages]
        bad = next((i for i, row in enumerate(rows) if len(row) != seg.count), None)
        if bad is not None:
            raise InputError(
                f"{path}: {STATE_TOPIC} frame {bad} field {seg.name} has {len(rows[bad])} "
                f"values; expected {seg.count}"
            )
        out[seg.name] = np.array(rows, dtype=np.bool_ if seg.is_bool else np.float64)
    return out
