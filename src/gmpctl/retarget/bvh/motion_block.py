"""The MOTION block of a BVH file: one row of channel values per frame, checked line by
line (counts, numbers, finiteness) with one-line errors naming the line."""

from __future__ import annotations

from itertools import chain

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.retarget.bvh.clip import FloatArray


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


def read_motion_block(
    lines: list[str], first: int, n_frames: int, n_channels: int, source: str
) -> FloatArray:
    """The (T, C) motion array, checking counts, numbers and finiteness per line. The
    numbers are read by numpy's C parser (the block's lines as one string); if it refuses
    them, by Python's float, whose error names the line."""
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
        flat = np.fromstring(" ".join(lines[i - 1] for i in numbers), dtype=np.float64, sep=" ")
    except ValueError:
        flat = np.empty(0)
    try:
        if flat.size != n_frames * n_channels:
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
