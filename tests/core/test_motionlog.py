"""Motion logs (MCAP): round trips, time stamps, errors, and standard-reader interoperability.

Stored precision: float64 for every /motion/state value, so round trips are bit-identical
(compared with ``tobytes``). The Foxglove viewer channels are approximate by design
(``%.9g`` JSON numbers, float32 point clouds) and are checked with matching tolerances.
"""

from __future__ import annotations

import base64
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from mcap.reader import make_reader
from mcap.writer import Writer

from gmpctl.core import motionlog
from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.motionlog import (
    KEYPOINT_TOPIC,
    METADATA_NAME,
    RESERVED_KEYS,
    STATE_TOPIC,
    TF_TOPIC,
    read_motion,
    write_motion,
)

ARRAY_FIELDS = (
    "base_pos",
    "base_quat",
    "joint_pos",
    "base_lin_vel",
    "base_ang_vel",
    "keypoint_pos",
    "foot_contact",
)


def make_motion(
    t: int = 50, j: int = 21, k: int = 14, f: int = 2, command: bool = True, fps: float = 50.0
) -> Motion:
    rng = np.random.default_rng(7)
    quat = rng.standard_normal((t, 4))
    return Motion(
        fps=fps,
        joint_names=tuple(f"joint_{i}" for i in range(j)),
        keypoint_names=tuple(f"kp_{i}" for i in range(k)),
        foot_names=tuple(f"foot_{i}" for i in range(f)),
        base_pos=rng.standard_normal((t, 3)),
        base_quat=quat / np.linalg.norm(quat, axis=1, keepdims=True),
        joint_pos=rng.standard_normal((t, j)),
        base_lin_vel=rng.standard_normal((t, 3)),
        base_ang_vel=rng.standard_normal((t, 3)),
        keypoint_pos=rng.standard_normal((t, k, 3)),
        foot_contact=rng.random((t, f)) < 0.5,
        command=rng.standard_normal((t, 3)) if command else None,
        metadata={"profile": "g1", "source": "cmu_daz_07_03.bvh", "artifact_id": "abc123"},
    )


def assert_identical(a: Motion, b: Motion) -> None:
    assert (a.fps, a.joint_names, a.keypoint_names, a.foot_names) == (
        b.fps,
        b.joint_names,
        b.keypoint_names,
        b.foot_names,
    )
    for name in ARRAY_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    if a.command is None:
        assert b.command is None
    else:
        assert b.command is not None and a.command.tobytes() == b.command.tobytes()
    assert a.metadata == b.metadata


def standard_messages(path: Path, topic: str) -> list[Any]:
    with path.open("rb") as stream:
        return [m for _, _, m in make_reader(stream).iter_messages(topics=[topic])]


@pytest.mark.parametrize("command", [True, False])
def test_round_trip_is_bit_identical(tmp_path: Path, command: bool) -> None:
    motion = make_motion(t=2000, command=command)
    path = write_motion(tmp_path / "clip.mcap", motion)
    assert_identical(read_motion(path), motion)
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mcap"]  # no temp file left


def test_metadata_round_trip_and_start_time(tmp_path: Path) -> None:
    motion = make_motion(t=5).with_metadata(note="a = b; ünïcode", start_time_ns="1000000000")
    back = read_motion(write_motion(tmp_path / "m.mcap", motion))
    assert back.metadata == motion.metadata
    times = [m.log_time for m in standard_messages(tmp_path / "m.mcap", STATE_TOPIC)]
    assert times == [1_000_000_000 + i * 20_000_000 for i in range(5)]


def test_empty_name_lists_round_trip(tmp_path: Path) -> None:
    motion = make_motion(t=4, j=0, k=0, f=0, command=False).with_metadata()
    back = read_motion(write_motion(tmp_path / "m.mcap", motion))
    assert_identical(back, motion)


def test_time_stamps_are_frame_times(tmp_path: Path) -> None:
    path = write_motion(tmp_path / "m.mcap", make_motion(t=31, fps=30.0), view_rate_hz=None)
    for topic in (STATE_TOPIC, TF_TOPIC, KEYPOINT_TOPIC):
        messages = standard_messages(path, topic)
        expected = [round(i * 1e9 / 30.0) for i in range(31)]
        assert [m.log_time for m in messages] == expected, topic
        assert [m.publish_time for m in messages] == expected, topic
        assert [m.sequence for m in messages] == list(range(31)), topic


def test_viewer_channels_are_decimated_to_the_view_rate(tmp_path: Path) -> None:
    path = write_motion(tmp_path / "m.mcap", make_motion(t=101, fps=50.0))
    assert len(standard_messages(path, STATE_TOPIC)) == 101
    tf = standard_messages(path, TF_TOPIC)
    assert [m.sequence for m in tf] == list(range(0, 101, 2))
    path = write_motion(tmp_path / "m.mcap", make_motion(t=101), view_rate_hz=10.0)
    assert len(standard_messages(path, KEYPOINT_TOPIC)) == 21
    with pytest.raises(InputError, match="view_rate_hz"):
        write_motion(tmp_path / "m.mcap", make_motion(t=3), view_rate_hz=0.0)


def test_standard_reader_sees_schemas_channels_counts_metadata(tmp_path: Path) -> None:
    motion = make_motion(t=40)
    path = write_motion(tmp_path / "m.mcap", motion, view_rate_hz=None)
    with path.open("rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        channels = {c.topic: c for c in summary.channels.values()}
        schemas = {c.topic: summary.schemas[c.schema_id] for c in channels.values()}
        counts = summary.statistics.channel_message_counts
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        n_messages = sum(1 for _ in reader.iter_messages())
    assert {t: (s.name, s.encoding, channels[t].message_encoding) for t, s in schemas.items()} == {
        STATE_TOPIC: ("gmpctl.MotionFrame", "protobuf", "protobuf"),
        TF_TOPIC: ("foxglove.FrameTransform", "jsonschema", "json"),
        KEYPOINT_TOPIC: ("foxglove.PointCloud", "jsonschema", "json"),
    }
    assert {channels[t].id: 40 for t in channels} == dict(counts) and n_messages == 120
    assert json.loads(channels[STATE_TOPIC].metadata["joint_names"]) == list(motion.joint_names)
    meta = records[METADATA_NAME]
    assert meta["schema_version"] == "1" and meta["quat_order"] == "wxyz"
    assert meta["fps"] == "50.0" and meta["frames"] == "40" and meta["has_command"] == "true"
    assert json.loads(meta["keypoint_names"]) == list(motion.keypoint_names)
    assert json.loads(meta["foot_names"]) == list(motion.foot_names)
    assert (meta["profile"], meta["source"], meta["artifact_id"]) == (
        "g1",
        motion.metadata["source"],
        "abc123",
    )
    tf_schema = json.loads(schemas[TF_TOPIC].data)
    assert set(tf_schema["properties"]) == {
        "timestamp",
        "parent_frame_id",
        "child_frame_id",
        "translation",
        "rotation",
    }


def test_foxglove_channels_decode_with_json(tmp_path: Path) -> None:
    motion = make_motion(t=12)
    path = write_motion(tmp_path / "m.mcap", motion, view_rate_hz=None)
    tf = [json.loads(m.data) for m in standard_messages(path, TF_TOPIC)]
    assert tf[3]["parent_frame_id"] == "world" and tf[3]["child_frame_id"] == "base"
    assert tf[3]["timestamp"] == {"sec": 0, "nsec": 60_000_000}
    got_pos = [[d["translation"][c] for c in "xyz"] for d in tf]
    got_quat = [[d["rotation"][c] for c in "wxyz"] for d in tf]
    np.testing.assert_allclose(got_pos, motion.base_pos, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(got_quat, motion.base_quat, rtol=1e-8, atol=1e-12)
    cloud = [json.loads(m.data) for m in standard_messages(path, KEYPOINT_TOPIC)]
    points = np.stack([np.frombuffer(base64.b64decode(c["data"]), "<f4") for c in cloud])
    np.testing.assert_array_equal(points.reshape(12, -1, 3), motion.keypoint_pos.astype(np.float32))
    assert cloud[0]["point_stride"] == 12 and cloud[0]["frame_id"] == "world"


def protobuf_class(schema: Any) -> Any:
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def test_state_channel_decodes_with_generic_protobuf(tmp_path: Path) -> None:
    motion = make_motion(t=8)
    path = write_motion(tmp_path / "m.mcap", motion)
    with path.open("rb") as stream:
        decoded = [
            (schema, protobuf_class(schema).FromString(message.data))
            for schema, _, message in make_reader(stream).iter_messages(topics=[STATE_TOPIC])
        ]
    frames = [frame for _, frame in decoded]
    np.testing.assert_array_equal([f.time for f in frames], motion.time)
    np.testing.assert_array_equal([list(f.base_quat_wxyz) for f in frames], motion.base_quat)
    np.testing.assert_array_equal([list(f.joint_pos) for f in frames], motion.joint_pos)
    np.testing.assert_array_equal([list(f.base_ang_vel_world) for f in frames], motion.base_ang_vel)
    kp = np.array([list(f.keypoint_pos_world) for f in frames]).reshape(8, -1, 3)
    np.testing.assert_array_equal(kp, motion.keypoint_pos)
    np.testing.assert_array_equal([list(f.foot_contact) for f in frames], motion.foot_contact)
    np.testing.assert_array_equal([list(f.command) for f in frames], motion.command)
    fd = descriptor_pb2.FileDescriptorSet.FromString(decoded[0][0].data).file[0]
    comments = " ".join(loc.leading_comments for loc in fd.source_code_info.location)
    assert "wxyz" in comments and "world frame" in comments


def test_frames_from_another_protobuf_writer_are_read(tmp_path: Path) -> None:
    """Re-encode the state with the protobuf runtime (drops time=0.0): the generic path."""
    motion = make_motion(t=6)
    src = write_motion(tmp_path / "a.mcap", motion)
    dst = tmp_path / "b.mcap"
    with src.open("rb") as stream, dst.open("wb") as out:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        writer = Writer(out)
        writer.start()
        ids = {}
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            sid = writer.register_schema(schema.name, schema.encoding, schema.data)
            ids[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, sid, channel.metadata
            )
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        cls = protobuf_class(summary.schemas[1])
        lengths = []
        for _, channel, message in reader.iter_messages():
            data = message.data
            if channel.topic == STATE_TOPIC:
                data = cls.FromString(data).SerializeToString()
                lengths.append(len(data))
            writer.add_message(ids[channel.id], message.log_time, data, message.publish_time)
        writer.finish()
    assert lengths[0] < lengths[1]  # a different encoding than write_motion's
    assert_identical(read_motion(dst), motion)


def test_not_mcap_truncated_missing_file_name_the_file(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("this is not an MCAP file at all, just some text\n" * 3)
    with pytest.raises(InputError, match=r"notes\.mcap: not a readable MCAP"):
        read_motion(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match=r"empty\.mcap"):
        read_motion(empty)
    good = write_motion(tmp_path / "good.mcap", make_motion(t=300))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(InputError, match=r"cut\.mcap: not a readable MCAP"):
        read_motion(cut)
    with pytest.raises(InputError, match=r"missing\.mcap: no such file"):
        read_motion(tmp_path / "missing.mcap")


def test_unsupported_version_is_an_input_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(motionlog.write, "SCHEMA_VERSION", 99)  # where it is written
    path = write_motion(tmp_path / "future.mcap", make_motion(t=3))
    monkeypatch.undo()
    with pytest.raises(InputError, match=r"future\.mcap: motion log schema_version '99'"):
        read_motion(path)


def write_plain_mcap(path: Path, metadata: dict[str, str] | None, topic: str) -> None:
    with path.open("wb") as out:
        writer = Writer(out)
        writer.start()
        schema = writer.register_schema("x", "jsonschema", b"{}")
        channel = writer.register_channel(topic, "json", schema)
        if metadata is not None:
            writer.add_metadata(METADATA_NAME, metadata)
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()


def test_missing_channel_or_metadata_is_an_input_error(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    write_plain_mcap(path, None, STATE_TOPIC)
    with pytest.raises(InputError, match=rf"other\.mcap: no '{METADATA_NAME}' metadata"):
        read_motion(path)
    write_plain_mcap(path, {"schema_version": "1"}, "/camera")
    with pytest.raises(InputError, match=rf"other\.mcap: no '{STATE_TOPIC}' channel"):
        read_motion(path)
    write_plain_mcap(path, {"schema_version": "1"}, STATE_TOPIC)
    with pytest.raises(InputError, match=r"other\.mcap: .*expected gmpctl\.MotionFrame"):
        read_motion(path)


def test_reserved_or_bad_metadata_is_refused_at_write(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"keys \['fps'\] are reserved"):
        write_motion(tmp_path / "m.mcap", make_motion(t=3).with_metadata(fps="10"))
    with pytest.raises(InputError, match=r"start_time_ns"):
        write_motion(tmp_path / "m.mcap", make_motion(t=3).with_metadata(start_time_ns="-5"))
    assert not list(tmp_path.iterdir())


@st.composite
def motions(draw: st.DrawFn) -> Motion:
    t = draw(st.integers(1, 12))
    j, k, f = (draw(st.integers(0, n)) for n in (5, 3, 2))
    finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
    quat = draw(arrays(np.float64, (t, 4), elements=st.floats(-1.0, 1.0)))
    norm = np.linalg.norm(quat, axis=1, keepdims=True)
    quat = np.where(norm > 0.1, quat / np.where(norm > 0.1, norm, 1.0), [1.0, 0.0, 0.0, 0.0])
    keys = st.text(min_size=1, max_size=8).filter(
        lambda s: s not in RESERVED_KEYS | {"start_time_ns"}
    )
    command = draw(st.booleans())
    return Motion(
        fps=draw(st.floats(1.0, 1000.0)),
        joint_names=tuple(f"j{i}" for i in range(j)),
        keypoint_names=tuple(
            draw(st.lists(st.text(min_size=1), min_size=k, max_size=k, unique=True))
        ),
        foot_names=tuple(f"f{i}" for i in range(f)),
        base_pos=draw(arrays(np.float64, (t, 3), elements=finite)),
        base_quat=quat,
        joint_pos=draw(arrays(np.float64, (t, j), elements=finite)),
        base_lin_vel=draw(arrays(np.float64, (t, 3), elements=finite)),
        base_ang_vel=draw(arrays(np.float64, (t, 3), elements=finite)),
        keypoint_pos=draw(arrays(np.float64, (t, k, 3), elements=finite)),
        foot_contact=draw(arrays(np.bool_, (t, f))),
        command=draw(arrays(np.float64, (t, 3), elements=finite)) if command else None,
        metadata=draw(st.dictionaries(keys, st.text(max_size=20), max_size=3)),
    )


@settings(max_examples=40, deadline=None)
@given(motion=motions())
def test_random_motions_round_trip(motion: Motion) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = write_motion(Path(tmp) / "m.mcap", motion)
        assert_identical(read_motion(path), motion)
