"""Reading a motion log back into a :class:`~gmpctl.core.motion.Motion`, checking its header."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Schema

from gmpctl.core import conventions
from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.motionlog.codec import _counts, _decode_fast, _decode_generic, _layout
from gmpctl.core.motionlog.schema import (
    _FIELDS,
    METADATA_NAME,
    SCHEMA_VERSION,
    STATE_SCHEMA,
    STATE_TOPIC,
    PathLike,
)

# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class _RawLog:
    metadata: dict[str, str]
    schema: Schema
    log_times: list[int]
    datas: list[bytes]


_CORRUPT = (
    McapError,
    struct.error,
    EOFError,
    OSError,
    ValueError,
    KeyError,
    IndexError,
    RuntimeError,
    zstandard.ZstdError,
)


def _load(path: Path) -> _RawLog:
    if not path.is_file():
        raise InputError(f"{path}: no such file; expected a motion log (.mcap)")
    try:
        with path.open("rb") as stream:
            return _load_stream(path, stream)
    except _CORRUPT as exc:
        raise InputError(
            f"{path}: not a readable MCAP motion log (truncated or not MCAP: "
            f"{type(exc).__name__}: {exc})"
        ) from exc


def _load_stream(path: Path, stream: IO[bytes]) -> _RawLog:
    reader = make_reader(stream, validate_crcs=True)
    summary = reader.get_summary()
    if summary is None:
        raise InputError(f"{path}: MCAP file without a summary section; expected a motion log")
    records = [m for m in reader.iter_metadata() if m.name == METADATA_NAME]
    if not records:
        raise InputError(f"{path}: no '{METADATA_NAME}' metadata record; not a gmpctl motion log")
    channel = next((c for c in summary.channels.values() if c.topic == STATE_TOPIC), None)
    if channel is None:
        raise InputError(f"{path}: no '{STATE_TOPIC}' channel; expected a motion log")
    schema = summary.schemas.get(channel.schema_id)
    if schema is None or schema.name != STATE_SCHEMA or schema.encoding != "protobuf":
        found = None if schema is None else f"{schema.name} ({schema.encoding})"
        raise InputError(f"{path}: {STATE_TOPIC} has schema {found}; expected {STATE_SCHEMA}")
    messages = reader.iter_messages(topics=[STATE_TOPIC], log_time_order=False)
    pairs = [(m.log_time, m.data) for _, _, m in messages]
    return _RawLog(records[0].metadata, schema, [t for t, _ in pairs], [d for _, d in pairs])


def _meta_get(path: Path, meta: dict[str, str], key: str) -> str:
    if key not in meta:
        raise InputError(f"{path}: metadata '{METADATA_NAME}' lacks key '{key}'")
    return meta[key]


def _meta_json(path: Path, meta: dict[str, str], key: str, kind: type) -> Any:
    """``meta[key]`` parsed as JSON of type ``kind`` (a list means a list of str)."""
    raw = _meta_get(path, meta, key)
    try:
        value: Any = json.loads(raw)
    except json.JSONDecodeError:
        value = None
    if kind is list:
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
    else:
        ok = isinstance(value, kind)
    if not ok:
        raise InputError(f"{path}: metadata '{key}' = {raw!r}; expected a JSON {kind.__name__}")
    return value


def _check_header(path: Path, meta: dict[str, str]) -> None:
    version = _meta_get(path, meta, "schema_version")
    if version != str(SCHEMA_VERSION):
        raise InputError(
            f"{path}: motion log schema_version {version!r} is not supported; "
            f"expected {SCHEMA_VERSION}"
        )
    for key, want in (
        ("quat_order", conventions.QUAT_ORDER),
        ("base_velocity_frame", conventions.BASE_VELOCITY_FRAME),
    ):
        if _meta_get(path, meta, key) != want:
            raise InputError(f"{path}: metadata '{key}' = {meta[key]!r}; expected {want!r}")


def _frame_order(path: Path, log_times: list[int]) -> npt.NDArray[np.intp]:
    times = np.asarray(log_times, dtype=np.int64)
    order = np.argsort(times, kind="stable")
    if (np.diff(times[order]) <= 0).any():
        raise InputError(f"{path}: {STATE_TOPIC} has repeated log times; expected one per frame")
    return order


def _decode(path: Path, raw: _RawLog, counts: dict[str, int]) -> dict[str, Any]:
    order = _frame_order(path, raw.log_times)
    datas = [raw.datas[i] for i in order.tolist()]
    layout = _layout(counts)
    values = _decode_fast(datas, layout)
    if values is None:
        values = _decode_generic(path, raw.schema, datas, layout)
    for spec in _FIELDS:  # fields with no values (J, K or F = 0) are not in the messages
        values.setdefault(spec.name, np.zeros((len(datas), 0), np.bool_ if spec.is_bool else float))
    return values


def _user_metadata(path: Path, meta: dict[str, str]) -> dict[str, str]:
    keys = _meta_json(path, meta, "metadata_keys", list)
    missing = [k for k in keys if k not in meta]
    if missing:
        raise InputError(f"{path}: metadata_keys lists {missing}, absent from the record")
    return {k: meta[k] for k in keys}


_NAME_KEYS = ("joint_names", "keypoint_names", "foot_names")


def read_motion(path: PathLike) -> Motion:
    """Read a motion log written by :func:`write_motion`."""
    path = Path(path)
    raw = _load(path)
    meta = raw.metadata
    _check_header(path, meta)
    names = {k: tuple(_meta_json(path, meta, k, list)) for k in _NAME_KEYS}
    has_command = _meta_json(path, meta, "has_command", bool)
    frames = _meta_get(path, meta, "frames")
    if frames != str(len(raw.datas)):
        raise InputError(
            f"{path}: {STATE_TOPIC} has {len(raw.datas)} messages; metadata says frames={frames}"
        )
    joints, keypoints, feet = (len(names[k]) for k in _NAME_KEYS)
    counts = _counts(joints, keypoints, feet, has_command)
    values = _decode(path, raw, counts)
    return _build(path, meta, names, values, has_command)


def _build(
    path: Path,
    meta: dict[str, str],
    names: dict[str, tuple[str, ...]],
    values: dict[str, Any],
    has_command: bool,
) -> Motion:
    user_meta = _user_metadata(path, meta)
    fps_text = _meta_get(path, meta, "fps")
    try:
        fps = float(fps_text)
    except ValueError as exc:
        raise InputError(f"{path}: metadata 'fps' = {fps_text!r}; expected a number") from exc
    t = len(values["base_pos"])
    try:
        return Motion(
            fps=fps,
            joint_names=names["joint_names"],
            keypoint_names=names["keypoint_names"],
            foot_names=names["foot_names"],
            base_pos=values["base_pos"],
            base_quat=values[_FIELDS[2].name],
            joint_pos=values["joint_pos"],
            base_lin_vel=values[_FIELDS[4].name],
            base_ang_vel=values[_FIELDS[5].name],
            keypoint_pos=values["keypoint_pos_world"].reshape(t, -1, 3),
            foot_contact=values["foot_contact"],
            command=values["command"] if has_command else None,
            metadata=user_meta,
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from exc
