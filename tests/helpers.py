"""Helpers shared by the tests: the ``gmpctl`` command in a subprocess, and motions built
from arrays."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any


def gmpctl(
    *args: str,
    store: Path | None = None,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float = 300,
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m gmpctl ARGS`` with the store in ``$GMPCTL_STORE`` and no debug output."""
    full = {**os.environ, **(env or {})}
    if store is not None:
        full["GMPCTL_STORE"] = str(store)
    full.pop("GMPCTL_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "gmpctl", *args],
        capture_output=True,
        text=True,
        env=full,
        cwd=cwd,
        timeout=timeout,
    )


def one_json(stdout: str) -> dict[str, Any]:
    """The single JSON object a ``--json`` command must print (fails on anything else)."""
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, f"stdout must hold exactly one JSON object, got {stdout!r}"
    result: dict[str, Any] = json.loads(lines[0])
    return result


def write_clips(
    store: Any,
    name: str,
    clips: dict[str, Any],
    kind: str = "motion",
    inputs: list[Any] | None = None,
) -> Any:
    """An artifact holding ``clips`` (name -> Motion) as MCAP logs; without clips it holds a
    file that is not motion, so it is an artifact with no motion."""
    from gmpctl.core.motion_artifact import clip_path
    from gmpctl.core.motionlog import write_motion

    plan = store.plan(
        kind=kind, name=name, stage="test", stage_version=1, config={"n": name}, inputs=inputs
    )
    with store.draft(plan) as draft:
        for clip, motion in clips.items():
            write_motion(draft.file(clip_path(clip)), motion)
        if not clips:
            draft.file("weights.txt").write_text("not motion")
    assert draft.artifact is not None
    return draft.artifact


class Payload:
    """Pickles into a call that writes ``marker``: planted in a file a loader must not
    execute, it proves that nothing ran when ``marker`` stays absent."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:  # type: ignore[type-arg]
        return (Path.write_text, (self.marker, "ran"))


_CMU_DAZ = Path(__file__).resolve().parents[1] / "profiles" / "skeletons" / "cmu_daz.toml"


def edited_skeleton(folder: Path, change: dict[str, str]) -> Path:
    """The cmu_daz skeleton profile with some entries (``key = "value"`` lines) replaced,
    written to ``folder``: a deliberately wrong profile for the mapping checks."""
    import re

    text = _CMU_DAZ.read_text()
    for key, value in change.items():
        text, n = re.subn(rf'(?m)^{key} = ".*"$', f'{key} = "{value}"', text)
        assert n == 1, key
    path = folder / "edited.toml"
    path.write_text(text)
    return path


def swapped_legs(folder: Path) -> Path:
    """The cmu_daz skeleton profile with its left and right legs swapped."""
    import re

    joints = dict(re.findall(r'(?m)^(\w+) = "(.*)"$', _CMU_DAZ.read_text()))
    change = {}
    for j in ("hip", "knee", "ankle", "toe"):
        change[f"left_{j}"], change[f"right_{j}"] = joints[f"right_{j}"], joints[f"left_{j}"]
    return edited_skeleton(folder, change)


def motion_of(
    fps: float,
    joint_names: tuple[str, ...],
    keypoint_names: tuple[str, ...],
    base_pos: Any,
    base_quat: Any,
    joint_pos: Any,
    keypoint_pos: Any,
    foot_contact: Any = None,
    **fields: Any,
) -> Any:
    """A :class:`~gmpctl.core.motion.Motion` of the arrays, base velocities by finite
    differences, feet ``left_foot``/``right_foot`` (no contact unless given)."""
    import numpy as np

    from gmpctl.core.motion import Motion, finite_difference_velocities

    lin, ang = finite_difference_velocities(base_pos, base_quat, fps)
    n = len(base_pos)
    return Motion(
        fps=fps,
        joint_names=joint_names,
        keypoint_names=keypoint_names,
        foot_names=("left_foot", "right_foot"),
        base_pos=base_pos,
        base_quat=base_quat,
        joint_pos=joint_pos,
        base_lin_vel=lin,
        base_ang_vel=ang,
        keypoint_pos=keypoint_pos,
        foot_contact=np.zeros((n, 2), dtype=bool) if foot_contact is None else foot_contact,
        **{"metadata": {"profile": "toy"}, **fields},
    )
