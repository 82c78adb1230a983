"""Reading a BVH file: the HIERARCHY and MOTION sections, with one-line errors naming the line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.retarget.bvh.clip import (
    _CANONICAL,
    _SNIFF_BYTES,
    CHANNEL_NAMES,
    END_SITE_SUFFIX,
    FRAME_TIME_RANGE,
    MAX_DEPTH,
    MAX_DURATION_S,
    MAX_FRAMES,
    MAX_JOINTS,
    BvhClip,
)
from gmpctl.retarget.bvh.motion_block import read_motion_block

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
    motion = read_motion_block(lines, tokens.consumed_lines, n_frames, n_channels, source)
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
