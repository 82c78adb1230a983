"""Tests of gmpctl.retarget.bvh: parsing, forward kinematics, world frame."""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import bvhio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from gmpctl.core.errors import InputError
from gmpctl.core.paths import sample_mocap_dir
from gmpctl.core.skeleton_profile import SkeletonProfile, detect_skeleton
from gmpctl.retarget.bvh import (
    BvhClip,
    forward_kinematics,
    parse_bvh,
    rotations_to_world,
    to_world,
    world_axes,
    world_positions,
)

Array = NDArray[np.float64]
SAMPLES = sorted(sample_mocap_dir().glob("*.bvh"))
SAMPLE_IDS = [p.stem for p in SAMPLES]
FORWARD_CLIPS = [
    p for p in SAMPLES if p.stem.startswith("cmu_") or "_FW_" in p.stem or "_FR_" in p.stem
]


@cache
def _sample(path: Path) -> tuple[BvhClip, Array, Array]:
    clip = parse_bvh(path)
    positions, rotations = forward_kinematics(clip)
    return clip, positions, rotations


def test_there_are_ten_sample_files() -> None:
    assert len(SAMPLES) == 10


# --------------------------------------------------------------------------- sample files


def _declared(path: Path) -> tuple[int, float]:
    text = path.read_text()
    frames = re.search(r"Frames:\s*(\d+)", text)
    frame_time = re.search(r"Frame Time:\s*(\S+)", text)
    assert frames and frame_time
    return int(frames.group(1)), float(frame_time.group(1))


@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_every_sample_parses(path: Path) -> None:
    clip, positions, rotations = _sample(path)
    n_frames, frame_time = _declared(path)
    assert clip.n_frames == n_frames
    assert clip.frame_time == frame_time
    assert round(clip.fps) == (60 if path.stem.startswith("100style") else 120)
    assert clip.motion.shape == (n_frames, sum(len(c) for c in clip.channels))
    assert all(p < j for j, p in enumerate(clip.parents))
    assert clip.parents[0] == -1
    assert clip.is_end_site.sum() == path.read_text().count("End Site")
    assert all(clip.channels[j] == () for j in np.flatnonzero(clip.is_end_site))
    assert positions.shape == (n_frames, clip.n_joints, 3)
    assert rotations.shape == (n_frames, clip.n_joints, 3, 3)
    assert np.allclose(np.linalg.det(rotations), 1.0)


def _subset_file(path: Path, frames: Sequence[int], out: Path) -> Path:
    """A copy of ``path`` keeping only the given frame lines (for a fast bvhio read)."""
    lines = path.read_text().split("\n")
    motion = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    body = [line for line in lines[motion + 3 :] if line.strip()]
    head = [*lines[: motion + 1], f"Frames: {len(frames)}", lines[motion + 2]]
    out.write_text("\n".join(head + [body[f] for f in frames]) + "\n")
    return out


def _bvhio_positions(path: Path, n_frames: int) -> tuple[list[str], Array]:
    """World joint positions (T, J, 3) computed by bvhio, and the joint names."""
    root = bvhio.readAsHierarchy(str(path))
    joints = [joint for joint, _, _ in root.layout()]
    out = np.empty((n_frames, len(joints), 3))
    for frame in range(n_frames):
        root.loadPose(frame)
        out[frame] = [tuple(joint.PositionWorld) for joint in joints]
    return [joint.Name for joint in joints], out


def _compare_with_bvhio(path: Path, frames: Sequence[int], tmp_path: Path) -> None:
    clip, positions, _ = _sample(path)
    subset = _subset_file(path, frames, tmp_path / path.name)
    names, theirs = _bvhio_positions(subset, len(frames))
    ours = positions[np.asarray(frames)][:, [clip.index(n) for n in names]]
    # bvhio computes in float32 (PyGLM vec3/quat): agreement is to 1e-6 relative to
    # the largest coordinate (about 3e-7 is observed), i.e. ~1e-4 BVH units here.
    extent = np.abs(ours).max()
    assert np.abs(ours - theirs).max() <= 1e-6 * extent


@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_fk_agrees_with_bvhio(path: Path, tmp_path: Path) -> None:
    n_frames = _sample(path)[0].n_frames
    _compare_with_bvhio(path, sorted({*range(0, n_frames, n_frames // 40), n_frames - 1}), tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_fk_agrees_with_bvhio_all_frames(path: Path, tmp_path: Path) -> None:
    _compare_with_bvhio(path, range(_sample(path)[0].n_frames), tmp_path)


def _reference_fk(clip: BvhClip, frame: int) -> tuple[Array, Array]:
    """Per-frame FK with scipy's Euler angles, in float64 (independent of gmpctl)."""
    pos = np.zeros((clip.n_joints, 3))
    rot = np.zeros((clip.n_joints, 3, 3))
    for j in range(clip.n_joints):
        values = dict(zip(clip.channels[j], clip.joint_channels(j)[frame], strict=True))
        order = "".join(c[0] for c in clip.channels[j] if c.endswith("rotation"))
        angles = [values[f"{axis}rotation"] for axis in order]
        local = Rotation.from_euler(order, angles, degrees=True).as_matrix() if order else np.eye(3)
        offset = [values.get(f"{axis}position", clip.offsets[j][k]) for k, axis in enumerate("XYZ")]
        parent = clip.parents[j]
        rot[j] = local if parent < 0 else rot[parent] @ local
        pos[j] = offset if parent < 0 else pos[parent] + rot[parent] @ np.asarray(offset)
    return pos, rot


@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_fk_agrees_with_scipy_in_float64(path: Path) -> None:
    clip, positions, rotations = _sample(path)
    for frame in (0, clip.n_frames // 3, clip.n_frames - 1):
        pos, rot = _reference_fk(clip, frame)
        assert np.abs(positions[frame] - pos).max() < 1e-6
        assert np.abs(rotations[frame] - rot).max() < 1e-9


def test_parse_is_fast() -> None:
    path = sample_mocap_dir() / "100style_Neutral_FW_first1200.bvh"
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        parse_bvh(path)
        best = min(best, time.perf_counter() - start)
    assert best < 0.5


# --------------------------------------------------------------------------- hand-written BVH

ROOT_ROT = {"ZXY": "Zrotation Xrotation Yrotation", "XYZ": "Xrotation Yrotation Zrotation"}


def _tiny_text(root_order: str, frames: Sequence[dict[str, float]]) -> str:
    """Root (6 ch), A (3 ch, XYZ) at +1x, B (6 ch, YXZ) at +2y, End Site at +3z."""
    root_cols = ["Xposition", "Yposition", "Zposition", *ROOT_ROT[root_order].split()]
    b_cols = ["Xposition", "Yposition", "Zposition", "Yrotation", "Xrotation", "Zrotation"]
    cols = (
        [f"R{c}" for c in root_cols] + [f"A{c}rotation" for c in "XYZ"] + [f"B{c}" for c in b_cols]
    )
    defaults = {"RXposition": 10.0, "RYposition": 20.0, "RZposition": 30.0, "BYposition": 2.0}
    rows = [" ".join(str(f.get(c, defaults.get(c, 0.0))) for c in cols) for f in frames]
    return "\n".join(
        [
            "HIERARCHY",
            "ROOT R",
            "{",
            "  OFFSET 0 0 0",
            f"  CHANNELS 6 Xposition Yposition Zposition {ROOT_ROT[root_order]}",
            "  JOINT A",
            "  {",
            "    OFFSET 1 0 0",
            "    CHANNELS 3 Xrotation Yrotation Zrotation",
            "    JOINT B",
            "    {",
            "      OFFSET 0 2 0",
            f"      CHANNELS 6 {' '.join(b_cols)}",
            "      End Site",
            "      {",
            "        OFFSET 0 0 3",
            "      }",
            "    }",
            "  }",
            "}",
            "MOTION",
            f"Frames: {len(frames)}",
            "Frame Time: 0.5",
            *rows,
            "",
        ]
    )


TINY_FRAMES: list[dict[str, float]] = [
    {},  # rest pose at root (10, 20, 30)
    {"RZrotation": 90.0},
    {"RZrotation": 90.0, "RXrotation": 90.0},  # the root's channel order matters here
    {"AYrotation": 90.0},
    {"BXposition": 0.0, "BYposition": 0.0, "BZposition": 5.0, "BXrotation": 90.0},
]
# Hand-computed world positions of R, A, B and the End Site per frame.
TINY_EXPECTED_COMMON = [
    [(10, 20, 30), (11, 20, 30), (11, 22, 30), (11, 22, 33)],
    [(10, 20, 30), (10, 21, 30), (8, 21, 30), (8, 21, 33)],
    None,
    [(10, 20, 30), (11, 20, 30), (11, 22, 30), (14, 22, 30)],
    [(10, 20, 30), (11, 20, 30), (11, 20, 35), (11, 17, 35)],
]
TINY_FRAME2 = {
    "ZXY": [(10, 20, 30), (10, 21, 30), (10, 21, 32), (13, 21, 32)],  # Rz(90) @ Rx(90)
    "XYZ": [(10, 20, 30), (10, 20, 31), (8, 20, 31), (8, 17, 31)],  # Rx(90) @ Rz(90)
}


def _write(tmp_path: Path, text: str | bytes, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_bytes(text.encode())
    return path


@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_tiny_bvh_hand_computed_positions(order: str, tmp_path: Path) -> None:
    clip = parse_bvh(_write(tmp_path, _tiny_text(order, TINY_FRAMES)))
    assert clip.joint_names == ("R", "A", "B", "B_EndSite")
    assert clip.parents.tolist() == [-1, 0, 1, 2]
    assert clip.is_end_site.tolist() == [False, False, False, True]
    assert clip.channels[1] == ("Xrotation", "Yrotation", "Zrotation")
    assert clip.frame_time == 0.5
    positions, rotations = forward_kinematics(clip)
    expected = [*TINY_EXPECTED_COMMON]
    expected[2] = TINY_FRAME2[order]
    np.testing.assert_allclose(positions, np.array(expected, dtype=float), atol=1e-12)
    np.testing.assert_allclose(rotations[:, 3], rotations[:, 2])  # End Site: parent's
    scaled, _ = forward_kinematics(clip, scale=0.01)
    np.testing.assert_allclose(scaled, positions * 0.01, atol=1e-12)


@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_tiny_bvh_agrees_with_bvhio(order: str, tmp_path: Path) -> None:
    """Also pins the non-root position channel convention (values replace the OFFSET)."""
    path = _write(tmp_path, _tiny_text(order, TINY_FRAMES))
    positions, _ = forward_kinematics(parse_bvh(path))
    names, theirs = _bvhio_positions(path, len(TINY_FRAMES))
    assert names == ["R", "A", "B"]
    np.testing.assert_allclose(positions[:, :3], theirs, atol=1e-5)  # bvhio is float32


def test_subset_of_channels(tmp_path: Path) -> None:
    text = (
        "HIERARCHY\nROOT R\n{\n OFFSET 5 0 7\n CHANNELS 2 Yposition Zrotation\n"
        " JOINT A\n {\n  OFFSET 0 1 0\n  CHANNELS 1 Xrotation\n"
        "  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\n"
        "MOTION\nFrames: 2\nFrame Time: 0.01\n3 0 0\n3 90 90\n"
    )
    positions, _ = forward_kinematics(parse_bvh(_write(tmp_path, text)))
    expected = [
        [(5, 3, 7), (5, 4, 7), (5, 5, 7)],
        [(5, 3, 7), (4, 3, 7), (4, 3, 8)],  # Rz(90): y -> -x; then Rx(90): y -> z
    ]
    np.testing.assert_allclose(positions, np.array(expected, dtype=float), atol=1e-12)


def test_two_roots_glued_end_site_and_lowercase_channels(tmp_path: Path) -> None:
    text = (
        "HIERARCHY\nROOT P\n{\n OFFSET 0 0 0\n CHANNELS 3 xposition yposition zposition\n"
        " EndSite\n {\n  OFFSET 0 1 0\n }\n}\n"
        "ROOT Q\n{\n OFFSET 5 0 0\n CHANNELS 1 ZROTATION\n"
        " End site\n {\n  OFFSET 1 0 0\n }\n}\n"
        "MOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 90\n"
    )
    clip = parse_bvh(_write(tmp_path, text))
    assert clip.parents.tolist() == [-1, 0, -1, 2]
    assert clip.channels == (("Xposition", "Yposition", "Zposition"), (), ("Zrotation",), ())
    positions, _ = forward_kinematics(clip)
    np.testing.assert_allclose(positions[0], [(1, 2, 3), (1, 3, 3), (5, 0, 0), (5, 1, 0)])


def _messy(text: str) -> str:
    """The same BVH with CRLF, tabs, runs of spaces and tokens split across lines."""
    text = text.replace("OFFSET 1 0 0", "OFFSET\n1\t0   0").replace("End Site", "End\n  Site")
    text = text.replace("CHANNELS 3 Xrotation", "CHANNELS 3\n\tXrotation").replace(
        "ROOT R\n{", "ROOT R {"
    )
    text = text.replace("Frame Time: 0.5", "Frame\tTime:   0.5").replace(" ", "  ")
    return text.replace("\n", "\r\n")


def test_whitespace_variants_parse_the_same(tmp_path: Path) -> None:
    text = _tiny_text("ZXY", TINY_FRAMES)
    reference = parse_bvh(_write(tmp_path, text, "a.bvh"))
    for k, variant in enumerate([_messy(text), text.replace("\n", "\r"), "\ufeff" + text]):
        clip = parse_bvh(_write(tmp_path, variant, f"v{k}.bvh"))
        assert clip.joint_names == reference.joint_names
        assert clip.channels == reference.channels
        np.testing.assert_array_equal(clip.offsets, reference.offsets)
        np.testing.assert_array_equal(clip.motion, reference.motion)


# --------------------------------------------------------------------------- property test


@dataclass
class _Skel:
    """A random skeleton and motion for the round-trip property test (generation order)."""

    parents: list[int]
    offsets: list[tuple[float, float, float]]
    channels: list[tuple[str, ...]]
    ends: list[tuple[float, float, float] | None]
    motion: Array  # (T, C), columns in generation order

    def columns(self, j: int) -> slice:
        start = sum(len(c) for c in self.channels[:j])
        return slice(start, start + len(self.channels[j]))


@st.composite
def _skeletons(draw: st.DrawFn) -> _Skel:
    n = draw(st.integers(1, 5))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, n)]
    coord = st.floats(-50, 50, allow_nan=False, width=32)
    point = st.tuples(coord, coord, coord)
    channels = []
    for j in range(n):
        rot = draw(st.permutations(["Xrotation", "Yrotation", "Zrotation"]))
        rot = rot[: draw(st.integers(0 if j else 3, 3))]
        pos = [f"{a}position" for a in "XYZ" if j == 0 or draw(st.booleans())]
        channels.append(tuple(draw(st.permutations(pos + rot))))
    frames = draw(st.integers(1, 4))
    values = st.lists(st.floats(-360, 360, allow_nan=False), min_size=frames, max_size=frames)
    motion = np.array([draw(values) for _ in range(sum(map(len, channels)))]).T
    ends = [draw(point) if j not in parents else None for j in range(n)]
    offsets = [draw(point) for _ in range(n)]
    return _Skel(parents, offsets, channels, ends, motion.reshape(frames, -1))


def _write_bvh(skel: _Skel) -> tuple[str, list[int]]:
    """Minimal BVH writer; returns the text and the joints in written (DFS) order."""
    lines: list[str] = ["HIERARCHY"]
    order: list[int] = []

    def joint(j: int, depth: int) -> None:
        pad = "\t" * depth
        order.append(j)
        lines.extend([f"{pad}{'ROOT' if j == 0 else 'JOINT'} J{j}", f"{pad}{{"])
        lines.append(f"{pad}\tOFFSET {' '.join(map(repr, skel.offsets[j]))}")
        channels = skel.channels[j]
        lines.append(f"{pad}\tCHANNELS {len(channels)} {' '.join(channels)}".rstrip())
        for child in (c for c, p in enumerate(skel.parents) if p == j):
            joint(child, depth + 1)
        end = skel.ends[j]
        if end is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{"])
            lines.extend([f"{pad}\t\tOFFSET {' '.join(map(repr, end))}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    lines += ["MOTION", f"Frames: {len(skel.motion)}", "Frame Time: 0.0333333"]
    for row in skel.motion:
        lines.append(" ".join(repr(float(v)) for j in order for v in row[skel.columns(j)]))
    return "\n".join(lines) + "\n", order


def _bone_lengths(clip: BvhClip) -> Array:
    """(T, J) expected distance of each point from its parent (local translation length)."""
    out = np.zeros((clip.n_frames, clip.n_joints))
    for j in range(clip.n_joints):
        local = np.repeat(clip.offsets[j][None], clip.n_frames, axis=0)
        for col, name in zip(clip.joint_channels(j).T, clip.channels[j], strict=True):
            if name.endswith("position"):
                local[:, "XYZ".index(name[0])] = col
        out[:, j] = np.linalg.norm(local, axis=1)
    return out


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(skel=_skeletons())
def test_round_trip_and_bone_lengths(skel: _Skel, tmp_path: Path) -> None:
    text, order = _write_bvh(skel)
    clip = parse_bvh(_write(tmp_path, text))
    assert [n for n in clip.joint_names if not n.endswith("_EndSite")] == [f"J{j}" for j in order]
    assert int(clip.is_end_site.sum()) == sum(e is not None for e in skel.ends)
    for j in order:
        k = clip.index(f"J{j}")
        assert clip.channels[k] == skel.channels[j]
        parent = int(clip.parents[k])
        assert parent == -1 if j == 0 else clip.joint_names[parent] == f"J{skel.parents[j]}"
        np.testing.assert_array_equal(clip.offsets[k], skel.offsets[j])
        np.testing.assert_array_equal(clip.joint_channels(k), skel.motion[:, skel.columns(j)])
    positions, _ = forward_kinematics(clip)
    child = np.flatnonzero(clip.parents >= 0)
    lengths = np.linalg.norm(positions[:, child] - positions[:, clip.parents[child]], axis=-1)
    np.testing.assert_allclose(lengths, _bone_lengths(clip)[:, child], rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- malformed files

GOOD = _tiny_text("ZXY", TINY_FRAMES[:3])
GOOD_LINES = GOOD.split("\n")


def _line_of(lines: Sequence[str], needle: str) -> int:
    return next(i for i, line in enumerate(lines) if needle in line) + 1


def _replace_line(needle: str, new: str) -> Callable[[], tuple[str, int]]:
    def make() -> tuple[str, int]:
        n = _line_of(GOOD_LINES, needle)
        lines = [*GOOD_LINES]
        lines[n - 1] = new
        return "\n".join(lines), n

    return make


def _frame_line(frame: int) -> int:
    return _line_of(GOOD_LINES, "Frame Time") + 1 + frame


def _edit_frame(frame: int, edit: Callable[[str], str]) -> Callable[[], tuple[str, int]]:
    def make() -> tuple[str, int]:
        lines = [*GOOD_LINES]
        n = _frame_line(frame)
        lines[n - 1] = edit(lines[n - 1])
        return "\n".join(lines), n

    return make


def _truncated() -> tuple[str, int]:
    lines = GOOD_LINES[: _frame_line(1)]  # keeps frames 0 and 1 of 3
    return "\n".join(lines) + "\n", len(lines)


def _missing_close() -> tuple[str, int]:
    lines = [*GOOD_LINES]
    del lines[_line_of(lines, "MOTION") - 2]  # the root's closing brace
    return "\n".join(lines), _line_of(lines, "MOTION")


def _extra_close() -> tuple[str, int]:
    lines = [*GOOD_LINES]
    n = _line_of(lines, "MOTION")
    lines.insert(n - 1, "}")
    return "\n".join(lines), n


def _no_motion() -> tuple[str, int]:
    lines = GOOD_LINES[: _line_of(GOOD_LINES, "MOTION") - 1]
    return "\n".join(lines), len(lines)


def _shifted_value() -> tuple[str, int]:
    # frame 1 one value short, frame 2 one over: the block's total is right, a line is not
    lines = [*GOOD_LINES]
    first, second = _frame_line(1) - 1, _frame_line(2) - 1
    head, last = lines[first].rsplit(" ", 1)
    lines[first], lines[second] = head, lines[second] + " " + last
    return "\n".join(lines), _frame_line(1)


def _more_frames() -> tuple[str, int]:
    return GOOD + GOOD_LINES[_frame_line(0) - 1] + "\n", _frame_line(3)


MALFORMED: dict[str, tuple[Callable[[], tuple[str, int]], str]] = {
    "truncated": (_truncated, "truncated"),
    "more_frames": (_more_frames, "more frame lines"),
    "too_few_values": (_edit_frame(1, lambda s: s.rsplit(" ", 1)[0]), "has 14 values, expected 15"),
    "too_many_values": (_edit_frame(2, lambda s: s + " 1.0"), "has 16 values, expected 15"),
    "shifted_value": (_shifted_value, "has 14 values, expected 15"),
    "non_numeric": (
        _edit_frame(1, lambda s: s.replace("90.0", "9O.0", 1)),
        "'9O.0' is not a number",
    ),
    "nan": (_edit_frame(2, lambda s: s.replace("90.0", "nan", 1)), "NaN or infinite"),
    "inf": (_edit_frame(0, lambda s: s.replace("10.0", "inf", 1)), "NaN or infinite"),
    "huge": (_edit_frame(0, lambda s: s.replace("10.0", "1e999", 1)), "NaN or infinite"),
    "zero_frames": (_replace_line("Frames:", "Frames: 0"), "zero frames"),
    "bad_frames": (_replace_line("Frames:", "Frames: 2.5"), "Frames"),
    "bad_frame_time": (_replace_line("Frame Time", "Frame Time: -0.1"), "Frame Time"),
    "no_frames_label": (_replace_line("Frames:", "Count: 3"), "'Frames:'"),
    "no_hierarchy": (_replace_line("HIERARCHY", "HIERARCH"), "'HIERARCHY'"),
    "no_motion": (_no_motion, "missing MOTION"),
    "unknown_channel": (
        _replace_line("CHANNELS 3", "CHANNELS 3 Xrotation Yrotation Wrotation"),
        "Wrotation",
    ),
    "duplicate_channel": (
        _replace_line("CHANNELS 3", "CHANNELS 3 Xrotation Xrotation Zrotation"),
        "twice",
    ),
    "bad_channel_count": (
        _replace_line("CHANNELS 3", "CHANNELS three Xrotation"),
        "not an integer",
    ),
    "bad_offset": (_replace_line("OFFSET 1 0 0", "OFFSET 1 zero 0"), "not a number"),
    "nan_offset": (_replace_line("OFFSET 1 0 0", "OFFSET 1 nan 0"), "not a finite number"),
    "missing_close": (_missing_close, "unbalanced braces"),
    "extra_close": (_extra_close, "unbalanced braces"),
    "no_open": (_replace_line("  {", "  OFFSET 1 0 0"), "'{'"),
    "junk_in_joint": (_replace_line("OFFSET 0 2 0", "OFFSET 0 2 0 extra"), "unexpected 'extra'"),
    "duplicate_joint": (_replace_line("JOINT B", "JOINT A"), "duplicate joint name"),
    "text_file": (lambda: ("hello, I am not a BVH file\n", 1), "not a BVH file"),
    "png": (lambda: ("\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", 1), "binary"),
    "empty": (lambda: ("", 1), "empty"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_file_names_file_and_line(case: str, tmp_path: Path) -> None:
    make, fragment = MALFORMED[case]
    text, line = make()
    data = text.encode("latin-1") if case == "png" else text.encode()
    path = _write(tmp_path, data, f"{case}.bvh")
    with pytest.raises(InputError) as info:
        parse_bvh(path)
    message = str(info.value)
    assert message.startswith(f"{path}: line {line}:"), message
    assert fragment in message, message
    assert "\n" not in message


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        parse_bvh(tmp_path / "nope.bvh")


def test_unknown_joint_lookup_lists_joints(tmp_path: Path) -> None:
    clip = parse_bvh(_write(tmp_path, GOOD))
    with pytest.raises(InputError, match="R, A, B, B_EndSite"):
        clip.index("Hips")


# --------------------------------------------------------------------------- world frame


def test_world_axes_y_up_z_forward() -> None:
    points = np.eye(3)  # BVH +x, +y, +z
    world = to_world(points, "y", "+z", 2.0)
    np.testing.assert_array_equal(world, [[0, 2, 0], [0, 0, 2], [2, 0, 0]])  # left, up, forward
    np.testing.assert_array_equal(to_world(points, "z", "+x"), np.eye(3))
    np.testing.assert_array_equal(to_world(points, "y"), world / 2)  # default forward +z
    for up, forward in [("y", "-x"), ("z", "-y"), ("-y", "+z")]:
        axes = world_axes(up, forward)
        assert np.isclose(np.linalg.det(axes), 1.0)


def test_rotations_to_world_keeps_rest_pose_and_handedness() -> None:
    rot = Rotation.random(5, random_state=0).as_matrix()
    out = rotations_to_world(rot, "y", "+z")
    np.testing.assert_allclose(rotations_to_world(np.eye(3), "y", "+z"), np.eye(3))
    np.testing.assert_allclose(np.linalg.det(out), 1.0)
    vec = np.array([0.3, -1.0, 2.0])  # rotating then mapping == mapping then rotating
    np.testing.assert_allclose(to_world(rot @ vec, "y", "+z"), out @ to_world(vec, "y", "+z"))


@pytest.mark.parametrize(
    ("up", "forward"), [("y", "+y"), ("z", "-z"), ("w", "+x"), ("y", "forward")]
)
def test_bad_axes_are_input_errors(up: str, forward: str) -> None:
    with pytest.raises(InputError, match="axis"):
        to_world(np.zeros(3), up, forward)


def test_bad_unit_scale_is_an_input_error() -> None:
    with pytest.raises(InputError, match="unit_scale"):
        to_world(np.zeros(3), "y", "+z", 0.0)


@cache
def _world(path: Path) -> tuple[BvhClip, SkeletonProfile, Array, Array]:
    clip, _, rotations = _sample(path)
    profile = detect_skeleton(clip.joint_names, source=str(path))
    positions = world_positions(clip, profile)
    world_rot = rotations_to_world(rotations, profile.up_axis, profile.forward_axis)
    return clip, profile, positions, world_rot


def _descendants(clip: BvhClip, root: int) -> list[int]:
    out = [root]
    for j in range(root + 1, clip.n_joints):
        if clip.parents[j] in out:
            out.append(j)
    return out


@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_units_and_up_axis_are_plausible(path: Path) -> None:
    clip, profile, positions, _ = _world(path)
    j = profile.resolve(clip.joint_names)
    first = positions[0]
    floor = first[:, 2].min()
    assert 0.8 <= first[j["pelvis"], 2] - floor <= 1.1
    assert abs(floor) < 0.15  # the capture floor is near z = 0 (08_08: -0.10 m)
    assert (positions[:, j["head"], 2] > positions[:, j["pelvis"], 2] + 0.3).all()
    feet = _descendants(clip, j["left_ankle"]) + _descendants(clip, j["right_ankle"])
    assert int(np.argmin(first[:, 2])) in feet
    assert min(first[j["left_ankle"], 2], first[j["right_ankle"], 2]) - floor < 0.15
    for side in ("left", "right"):
        hip, knee, ankle = (first[j[f"{side}_{name}"]] for name in ("hip", "knee", "ankle"))
        leg = np.linalg.norm(hip - knee) + np.linalg.norm(knee - ankle)
        assert 0.7 <= leg <= 1.0


def _heading(world_rot: Array) -> Array:
    """(T, 2) unit horizontal direction of the pelvis's forward (world +x) axis."""
    forward = world_rot[:, :2, 0]
    return forward / np.linalg.norm(forward, axis=1, keepdims=True)


@pytest.mark.parametrize("path", SAMPLES, ids=SAMPLE_IDS)
def test_left_is_plus_y_in_the_heading_frame(path: Path) -> None:
    clip, profile, positions, world_rot = _world(path)
    j = profile.resolve(clip.joint_names)
    heading = _heading(world_rot[:, j["pelvis"]])
    left = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        rel = positions[:, j[f"{side}_hip"], :2] - positions[:, j["pelvis"], :2]
        assert ((rel * left).sum(axis=1) * sign > 0.03).all()


@pytest.mark.parametrize("path", FORWARD_CLIPS, ids=[p.stem for p in FORWARD_CLIPS])
def test_walking_direction_is_the_forward_axis(path: Path) -> None:
    clip, profile, positions, world_rot = _world(path)
    j = profile.resolve(clip.joint_names)
    step = round(0.25 * clip.fps)
    pelvis = positions[:, j["pelvis"], :2]
    velocity = (pelvis[step:] - pelvis[:-step]) / (step * clip.frame_time)
    heading = _heading(world_rot[:-step, j["pelvis"]])
    forward = (velocity * heading).sum(axis=1)
    lateral = velocity[:, 1] * heading[:, 0] - velocity[:, 0] * heading[:, 1]
    assert forward.mean() > 0.3
    assert (forward > 0).mean() > 0.9
    assert np.abs(forward).mean() > 3 * np.abs(lateral).mean()


def test_input_bounds_are_exit_2_before_any_heavy_work(tmp_path: Path) -> None:
    from gmpctl.retarget import bvh as bvh_module

    deep = [
        "HIERARCHY",
        "ROOT Hips",
        "{",
        "OFFSET 0 0 0",
        "CHANNELS 3 Xrotation Yrotation Zrotation",
    ]
    for i in range(bvh_module.MAX_DEPTH + 5):
        deep += [f"JOINT J{i}", "{", "OFFSET 0 1 0", "CHANNELS 3 Xrotation Yrotation Zrotation"]
    deep += ["}"] * (bvh_module.MAX_DEPTH + 6)
    path = tmp_path / "deep.bvh"
    path.write_text("\n".join([*deep, "MOTION", "Frames: 1", "Frame Time: 0.01", "0"]) + "\n")
    with pytest.raises(InputError, match="nests deeper than"):
        parse_bvh(path)
    two = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\n"
    for header, message in (
        ("Frames: 3\nFrame Time: 1e300\n", r"expected seconds per frame in \[0.0001, 1\]"),
        ("Frames: 3\nFrame Time: 100\n", "expected seconds per frame"),
        ("Frames: 3000\nFrame Time: 0.9\n", "at most 1800 s per clip"),
        (f"Frames: {bvh_module.MAX_FRAMES + 1}\nFrame Time: 0.001\n", "at most 500000 frames"),
    ):
        path.write_text(two + header + "0\n0\n0\n")
        with pytest.raises(InputError, match=message):
            parse_bvh(path)
