"""Fuzzing the BVH reader and the preprocessing: every mutant of a real clip is either
read or refused with an InputError, never another exception (bounded in time for CI)."""

from __future__ import annotations

import contextlib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gmpctl.core.errors import InputError
from gmpctl.core.paths import sample_mocap_dir
from gmpctl.retarget.bvh import parse_bvh
from gmpctl.retarget.preprocess import preprocess_clip

_SOURCE = (sample_mocap_dir() / "cmu_daz_07_03.bvh").read_text().split("\n")
_MOTION = next(i for i, line in enumerate(_SOURCE) if line.strip().upper() == "MOTION")
_FRAMES = 40
BASE = [*_SOURCE[: _MOTION + 1], f"Frames: {_FRAMES}", _SOURCE[_MOTION + 2]]
BASE += _SOURCE[_MOTION + 3 : _MOTION + 3 + _FRAMES]

_TOKENS = st.sampled_from(
    [
        "{",
        "}",
        "ROOT",
        "JOINT",
        "End",
        "Site",
        "OFFSET",
        "CHANNELS",
        "MOTION",
        "Frames:",
        "Frame",
        "Time:",
        "0",
        "-1",
        "1e300",
        "nan",
        "inf",
        "3",
        "6",
        "Xrotation",
        "x",
        "",
        " ",
    ]
)


@st.composite
def mutants(draw: st.DrawFn) -> str:
    lines = list(BASE)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["replace", "delete", "insert", "duplicate", "number"]))
        i = draw(st.integers(0, len(lines) - 1))
        if kind == "delete" and len(lines) > 1:
            del lines[i]
        elif kind == "insert":
            lines.insert(i, " ".join(draw(st.lists(_TOKENS, max_size=4))))
        elif kind == "duplicate":
            lines[i:i] = lines[i : i + draw(st.integers(1, 5))]
        elif kind == "number":
            words = lines[i].split()
            if words:
                j = draw(st.integers(0, len(words) - 1))
                words[j] = draw(st.sampled_from(["0", "1e300", "-0.0", "1e-9", "nan", "100"]))
                lines[i] = " ".join(words)
        else:
            words = lines[i].split()
            if words:
                words[draw(st.integers(0, len(words) - 1))] = draw(_TOKENS)
                lines[i] = " ".join(words)
    return "\n".join(lines)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutants())
def test_the_parser_reads_or_refuses_every_mutant(tmp_path_factory, text: str) -> None:  # type: ignore[no-untyped-def]
    path: Path = tmp_path_factory.mktemp("fuzz") / "clip.bvh"
    path.write_text(text)
    with contextlib.suppress(InputError):
        parse_bvh(path)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutants())
def test_preprocessing_reads_or_refuses_every_mutant(tmp_path_factory, text: str) -> None:  # type: ignore[no-untyped-def]
    path: Path = tmp_path_factory.mktemp("fuzz") / "clip.bvh"
    path.write_text(text)
    with contextlib.suppress(InputError):
        preprocess_clip(path, "unitree_g1")
