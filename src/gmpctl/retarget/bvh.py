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

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gmpctl.core.errors import InputError

if TYPE_CHECKING:
    from gmpctl.core.skeleton_profile import SkeletonProfile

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


# --------------------------------------------------------------------------- reading


def _read_text(path: Path) -> str:
    """The file's text with LF line ends; binary or unreadable files are InputErrors."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found (expected a .bvh motion capture file)") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read file ({exc.strerror})") from None
    if not data.strip():
        raise InputError(f"{path}: line 1: file is empty (expected a BVH file)")
    if b"\x00" in data[:_SNIFF_BYTES]:
        raise InputError(f"{path}: line 1: binary data, not a BVH text file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")


class _Tokens:
    """Whitespace-separated tokens of the hierarchy, each with its 1-based line number."""

    def __init__(self, lines: list[str], source: str) -> None:
        self._lines = lines
        self.source = source
        self._next_line = 0
        self._pending: list[str] = []
        self.line = 0

    def _fill(self) -> bool:
        while not self._pending:
            if self._next_line >= len(self._lines):
                return False
            self._pending = self._lines[self._next_line].split()
            self._next_line += 1
            if self._pending:
                self.line = self._next_line
                self._pending.reverse()
        return True

    def error(self, message: str, line: int | None = None) -> InputError:
        """An InputError naming the file and the line."""
        where = self.line if line is None else line
        return InputError(f"{self.source}: line {max(where, 1)}: {message}")

    def next(self, what: str) -> str:
        """The next token; end of file is an error naming what was expected."""
        if not self._fill():
            raise self.error(f"unexpected end of file, expected {what}")
        return self._pending.pop()

    def peek_same_line(self) -> str | None:
        """The next token if it is on the current line, else None."""
        return self._pending[-1] if self._pending else None

    def at_end(self) -> bool:
        """True when no token is left."""
        return not self._fill()

    def rest_of_line(self) -> list[str]:
        """Tokens left on the current line (consumed)."""
        rest, self._pending = self._pending[::-1], []
        return rest

    @property
    def consumed_lines(self) -> int:
        """Number of lines read so far (the motion block starts after them)."""
        return self._next_line

    def number(self, what: str) -> float:
        """The next token as a finite float."""
        token = self.next(what)
        try:
            value = float(token)
        except ValueError:
            raise self.error(f"{what}: {token!r} is not a number") from None
        if not np.isfinite(value):
            raise self.error(f"{what}: {token!r} is not a finite number")
        return value

    def expect(self, keyword: str, context: str) -> None:
        """Consume ``keyword`` (case-insensitive) or raise naming what was found."""
        token = self.next(repr(keyword))
        if token.upper() != keyword.upper():
            raise self.error(f"expected {keyword!r} {context}, found {token[:40]!r}")


class _Skeleton:
    """The hierarchy being built while parsing."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.end_site: list[bool] = []
        self.lines: dict[str, int] = {}

    def add(self, name: str, parent: int, line: int, end_site: bool = False) -> int:
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append((0.0, 0.0, 0.0))
        self.channels.append(())
        self.end_site.append(end_site)
        self.lines[name] = line
        return len(self.names) - 1

    def end_site_name(self, parent: int) -> str:
        base = self.names[parent] + END_SITE_SUFFIX
        name, k = base, 1
        while name in self.lines:
            k += 1
            name = f"{base}{k}"
        return name


def _joint_name(tokens: _Tokens, keyword: str) -> str:
    """The joint name after ROOT/JOINT: the rest of its line (up to '{'), or the next token."""
    parts: list[str] = []
    while (token := tokens.peek_same_line()) is not None and token != "{":
        parts.append(tokens.next("joint name"))
    if not parts:
        token = tokens.next(f"a name after {keyword}")
        if token == "{":
            raise tokens.error(f"{keyword} has no name before '{{'")
        parts.append(token)
    return " ".join(parts)


def _is_count(token: str) -> bool:
    """True for a plain non-negative decimal integer."""
    return token.isascii() and token.isdigit()


def _offset(tokens: _Tokens, joint: str) -> tuple[float, float, float]:
    x = tokens.number(f"joint {joint!r}: OFFSET x")
    y = tokens.number(f"joint {joint!r}: OFFSET y")
    z = tokens.number(f"joint {joint!r}: OFFSET z")
    return (x, y, z)


def _channels(tokens: _Tokens, joint: str) -> tuple[str, ...]:
    count_token = tokens.next("channel count")
    if not _is_count(count_token):
        raise tokens.error(f"joint {joint!r}: CHANNELS count {count_token!r} is not an integer")
    names: list[str] = []
    for _ in range(int(count_token)):
        token = tokens.next(f"channel name of joint {joint!r}")
        name = _CANONICAL.get(token.lower())
        if name is None:
            raise tokens.error(
                f"joint {joint!r}: unknown channel {token[:40]!r} "
                f"(expected one of {', '.join(CHANNEL_NAMES)})"
            )
        if name in names:
            raise tokens.error(f"joint {joint!r}: channel {name!r} listed twice")
        names.append(name)
    return tuple(names)


def _end_site(tokens: _Tokens, skel: _Skeleton, parent: int, glued: bool) -> None:
    """Parse an End Site block ('End' or a glued 'EndSite' already consumed)."""
    line = tokens.line
    if not glued:
        tokens.expect("Site", "after 'End'")
    tokens.expect("{", "to open the End Site")
    tokens.expect("OFFSET", "in the End Site")
    index = skel.add(skel.end_site_name(parent), parent, line, end_site=True)
    skel.offsets[index] = _offset(tokens, skel.names[index])
    token = tokens.next("'}' closing the End Site")
    if token != "}":
        raise tokens.error(f"expected '}}' closing the End Site opened at line {line}")


def _joint(tokens: _Tokens, skel: _Skeleton, parent: int, keyword: str, depth: int = 1) -> None:
    """Parse one ROOT/JOINT block (the keyword is already consumed) and its children."""
    line = tokens.line
    if depth > MAX_DEPTH:
        raise tokens.error(f"the HIERARCHY nests deeper than {MAX_DEPTH} joints")
    if len(skel.names) >= MAX_JOINTS:
        raise tokens.error(f"the HIERARCHY has more than {MAX_JOINTS} joints")
    name = _joint_name(tokens, keyword)
    if name in skel.lines:
        raise tokens.error(f"duplicate joint name {name!r} (first at line {skel.lines[name]})")
    index = skel.add(name, parent, line)
    tokens.expect("{", f"after {keyword} {name}")
    seen: set[str] = set()
    while True:
        if tokens.at_end():
            raise tokens.error(f"unbalanced braces: joint {name!r} (line {line}) is never closed")
        token = tokens.next("joint contents")
        key = token.upper()
        if key == "}":
            break
        if key in ("OFFSET", "CHANNELS") and key in seen:
            raise tokens.error(f"joint {name!r}: {key} given twice")
        seen.add(key)
        if key == "OFFSET":
            skel.offsets[index] = _offset(tokens, name)
        elif key == "CHANNELS":
            skel.channels[index] = _channels(tokens, name)
        elif key == "JOINT":
            _joint(tokens, skel, index, "JOINT", depth + 1)
        elif key in ("END", "ENDSITE"):
            _end_site(tokens, skel, index, glued=key == "ENDSITE")
        elif key in ("MOTION", "ROOT"):
            raise tokens.error(
                f"unbalanced braces: joint {name!r} (line {line}) is not closed before {token}"
            )
        else:
            raise tokens.error(f"joint {name!r}: unexpected {token[:40]!r}")
    for required in ("OFFSET", "CHANNELS"):
        if required not in seen:
            raise tokens.error(f"joint {name!r} (line {line}) has no {required}")


def _hierarchy(tokens: _Tokens) -> _Skeleton:
    """Parse from HIERARCHY up to and including the MOTION keyword."""
    first = tokens.next("'HIERARCHY'")
    if first.upper() != "HIERARCHY":
        raise tokens.error(f"expected 'HIERARCHY', found {first[:40]!r}: not a BVH file")
    skel = _Skeleton()
    while True:
        if tokens.at_end():
            raise tokens.error("missing MOTION section (reached the end of the file)")
        token = tokens.next("ROOT or MOTION")
        key = token.upper()
        if key == "ROOT":
            _joint(tokens, skel, -1, "ROOT")
        elif key == "MOTION":
            break
        elif token == "}":
            raise tokens.error("unbalanced braces: '}' with no open joint")
        else:
            raise tokens.error(f"expected ROOT or MOTION, found {token[:40]!r}")
    if not skel.names:
        raise tokens.error("the HIERARCHY has no ROOT joint")
    return skel


def _label_value(tokens: _Tokens, label: str) -> str:
    """Read ``label:`` (words may be split or glued, any case) and return the value token."""
    text = ""
    want = label.replace(" ", "").lower()
    while ":" not in text:
        text += tokens.next(f"'{label}:'")
        if len(text) > len(want) + 1:
            break
    head, _, tail = text.partition(":")
    if head.lower() != want:
        raise tokens.error(f"expected '{label}:' in the MOTION header, found {text[:40]!r}")
    return tail if tail else tokens.next(f"the value of '{label}:'")


def _motion_header(tokens: _Tokens) -> tuple[int, float]:
    frames_token = _label_value(tokens, "Frames")
    if not _is_count(frames_token):
        raise tokens.error(f"Frames: {frames_token!r} is not a non-negative integer")
    n_frames = int(frames_token)
    if n_frames == 0:
        raise tokens.error("Frames: 0 (the file has zero frames; expected at least one)")
    if n_frames > MAX_FRAMES:
        raise tokens.error(f"Frames: {n_frames} (at most {MAX_FRAMES} frames per file)")
    time_token = _label_value(tokens, "Frame Time")
    try:
        frame_time = float(time_token)
    except ValueError:
        raise tokens.error(f"Frame Time: {time_token!r} is not a number") from None
    lo, hi = FRAME_TIME_RANGE
    if not (np.isfinite(frame_time) and lo <= frame_time <= hi):
        raise tokens.error(
            f"Frame Time: {time_token!r} (expected seconds per frame in [{lo:g}, {hi:g}], "
            f"i.e. {1 / hi:g} to {1 / lo:g} frames per second)"
        )
    if n_frames * frame_time > MAX_DURATION_S:
        raise tokens.error(
            f"Frames: {n_frames} x Frame Time: {time_token} = {n_frames * frame_time:.4g} s "
            f"(at most {MAX_DURATION_S:g} s per clip)"
        )
    if tokens.rest_of_line():
        raise tokens.error("unexpected values after Frame Time on the same line")
    return n_frames, frame_time


# --------------------------------------------------------------------------- motion block


def _frame_rows(lines: list[str], first: int) -> tuple[list[int], list[list[str]]]:
    """Non-empty lines from index ``first`` on: their 1-based numbers and their tokens."""
    numbers: list[int] = []
    rows: list[list[str]] = []
    for i in range(first, len(lines)):
        row = lines[i].split()
        if row:
            numbers.append(i + 1)
            rows.append(row)
    return numbers, rows


def _first_bad_token(rows: list[list[str]]) -> tuple[int, str]:
    """Row index and token of the first value that is not a number (slow path)."""
    for r, row in enumerate(rows):
        for token in row:
            try:
                float(token)
            except ValueError:
                return r, token
    return 0, ""


def _motion(
    lines: list[str], first: int, n_frames: int, n_channels: int, source: str
) -> FloatArray:
    """The (T, C) motion array, checking counts, numbers and finiteness per line."""
    numbers, rows = _frame_rows(lines, first)
    counts = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    wrong = np.flatnonzero(counts != n_channels)
    if wrong.size:
        r = int(wrong[0])
        raise InputError(
            f"{source}: line {numbers[r]}: frame {r + 1} has {counts[r]} values, expected "
            f"{n_channels} (one per channel declared in the HIERARCHY)"
        )
    if len(rows) < n_frames:
        last = numbers[-1] if numbers else first
        raise InputError(
            f"{source}: line {last}: truncated motion block: Frames: declares "
            f"{n_frames} frames but the file ends after {len(rows)} frame lines"
        )
    if len(rows) > n_frames:
        raise InputError(
            f"{source}: line {numbers[n_frames]}: more frame lines than the {n_frames} "
            "declared by Frames:"
        )
    try:
        flat = np.array(list(chain.from_iterable(rows)), dtype=np.float64)
    except ValueError:
        r, token = _first_bad_token(rows)
        raise InputError(
            f"{source}: line {numbers[r]}: frame {r + 1}: value {token[:40]!r} is not a number"
        ) from None
    motion = flat.reshape(n_frames, n_channels)
    finite = np.isfinite(motion).all(axis=1)
    if not finite.all():
        r = int(np.flatnonzero(~finite)[0])
        raise InputError(f"{source}: line {numbers[r]}: frame {r + 1} has a NaN or infinite value")
    return motion


def parse_bvh(path: str | Path) -> BvhClip:
    """Read a BVH file into a :class:`BvhClip`; any malformation raises InputError."""
    path = Path(path)
    source = str(path)
    lines = _read_text(path).split("\n")
    tokens = _Tokens(lines, source)
    skel = _hierarchy(tokens)
    n_frames, frame_time = _motion_header(tokens)
    n_channels = sum(len(c) for c in skel.channels)
    if n_channels == 0:
        raise tokens.error("the HIERARCHY declares no channels, so there is no motion to read")
    motion = _motion(lines, tokens.consumed_lines, n_frames, n_channels, source)
    return BvhClip(
        source=source,
        joint_names=tuple(skel.names),
        parents=np.array(skel.parents, dtype=np.int64),
        offsets=np.array(skel.offsets, dtype=np.float64).reshape(-1, 3),
        channels=tuple(skel.channels),
        is_end_site=np.array(skel.end_site, dtype=np.bool_),
        frame_time=frame_time,
        motion=motion,
    )


# --------------------------------------------------------------------------- kinematics


def axis_rotation(axis: str, angles_deg: FloatArray) -> FloatArray:
    """(T, 3, 3) right-handed rotations by ``angles_deg`` (T,) about axis 'X', 'Y' or 'Z'."""
    theta = np.radians(angles_deg)
    c, s = np.cos(theta), np.sin(theta)
    i = _AXIS_INDEX[axis]
    j, k = (i + 1) % 3, (i + 2) % 3
    out = np.zeros((*theta.shape, 3, 3))
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_to_matrix(angles_deg: FloatArray, order: str) -> FloatArray:
    """(T, 3, 3) from (T, k) Euler angles in degrees, intrinsic in ``order`` (e.g. 'ZXY')."""
    angles = np.asarray(angles_deg, dtype=np.float64)
    result = np.broadcast_to(np.eye(3), (*angles.shape[:-1], 3, 3)).copy()
    for n, axis in enumerate(order):
        result = result @ axis_rotation(axis, angles[..., n])
    return result


def _local_transform(
    clip: BvhClip, joint: int, scale: float
) -> tuple[FloatArray | None, FloatArray]:
    """Local rotation (T, 3, 3) or None when the joint has no rotation channel, and
    local translation: (T, 3) with position channels, else the (3,) offset."""
    names = clip.channels[joint]
    values = clip.joint_channels(joint)
    rot_cols = [n for n, c in enumerate(names) if c.endswith("rotation")]
    rotation = None
    if rot_cols:
        order = "".join(names[n][0] for n in rot_cols)
        rotation = euler_to_matrix(values[:, rot_cols], order)
    offset = clip.offsets[joint] * scale
    pos_cols = [n for n, c in enumerate(names) if c.endswith("position")]
    if not pos_cols:
        return rotation, offset
    translation = np.repeat(offset[None, :], clip.n_frames, axis=0)
    for n in pos_cols:
        translation[:, _AXIS_INDEX[names[n][0]]] = values[:, n] * scale
    return rotation, translation


def forward_kinematics(clip: BvhClip, scale: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """World positions (T, J, 3) and rotations (T, J, 3, 3) of every joint and End Site.

    In the BVH's own axes; lengths are multiplied by ``scale``. An End Site has
    the world rotation of its parent.
    """
    t, j_count = clip.n_frames, clip.n_joints
    positions = np.empty((t, j_count, 3))
    rotations = np.empty((t, j_count, 3, 3))
    for j in range(j_count):
        rotation, translation = _local_transform(clip, j, scale)
        parent = int(clip.parents[j])
        if parent < 0:
            rotations[:, j] = np.eye(3) if rotation is None else rotation
            positions[:, j] = translation
            continue
        parent_rot = rotations[:, parent]
        rotations[:, j] = parent_rot if rotation is None else parent_rot @ rotation
        moved = (parent_rot @ translation[..., None])[..., 0]
        positions[:, j] = positions[:, parent] + moved
    return positions, rotations


# --------------------------------------------------------------------------- world frame


def _axis_vector(axis: str, what: str) -> FloatArray:
    """Unit vector of a signed axis name such as '+z', '-x' or 'y'."""
    text = axis.strip().lower()
    sign = -1.0 if text.startswith("-") else 1.0
    letter = text.lstrip("+-")
    if letter not in ("x", "y", "z") or len(text) - len(letter) > 1:
        raise InputError(f"{what} {axis!r}: expected an axis such as 'y', '+z' or '-x'")
    vec = np.zeros(3)
    vec[_AXIS_INDEX[letter.upper()]] = sign
    return vec


def world_axes(up_axis: str, forward_axis: str | None = None) -> FloatArray:
    """(3, 3) rotation whose rows are the BVH-frame directions of world x (forward),
    y (left) and z (up). ``forward_axis`` defaults to '+z' for Y-up and '+x' for Z-up."""
    up = _axis_vector(up_axis, "up_axis")
    if forward_axis is None:
        forward_axis = "+z" if abs(up[1]) > 0 else "+x"
    forward = _axis_vector(forward_axis, "forward_axis")
    if abs(float(up @ forward)) > 0:
        raise InputError(
            f"forward_axis {forward_axis!r} is parallel to up_axis {up_axis!r}; "
            "expected an axis perpendicular to up"
        )
    left = np.cross(up, forward)
    return np.stack([forward, left, up])


def to_world(
    positions: FloatArray,
    up_axis: str,
    forward_axis: str | None = None,
    unit_scale: float = 1.0,
) -> FloatArray:
    """Positions (..., 3) from a BVH frame to gmpctl's world frame, in metres.

    ``unit_scale`` is metres per BVH unit; the result is right-handed with the
    BVH's ``forward_axis`` as world +x, ``up_axis`` as +z and up x forward as +y (left).
    """
    if not (np.isfinite(unit_scale) and unit_scale > 0.0):
        raise InputError(f"unit_scale {unit_scale!r}: expected a positive number of metres")
    axes = world_axes(up_axis, forward_axis)
    return np.asarray(positions, dtype=np.float64) @ (axes.T * unit_scale)


def rotations_to_world(
    rotations: FloatArray, up_axis: str, forward_axis: str | None = None
) -> FloatArray:
    """World rotations (..., 3, 3) re-expressed in gmpctl's axes: A @ R @ A.T.

    Both the reference frame and each joint's local axes are relabelled, so the
    BVH rest pose (identity) stays the identity.
    """
    axes = world_axes(up_axis, forward_axis)
    return axes @ np.asarray(rotations, dtype=np.float64) @ axes.T


def world_positions(clip: BvhClip, profile: SkeletonProfile) -> FloatArray:
    """(T, J, 3) joint positions in gmpctl's world frame, using a skeleton profile's
    up axis, forward axis and unit scale."""
    positions, _ = forward_kinematics(clip)
    return to_world(positions, profile.up_axis, profile.forward_axis, profile.unit_scale)


__all__ = [
    "CHANNEL_NAMES",
    "END_SITE_SUFFIX",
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
