"""Run folders of the training stages (``<store>/runs/<stage>/...``): the one owner of
where TensorBoard logs live and how they travel into the artifact."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

#: TensorBoard logs, in the run folder and in the artifact.
TENSORBOARD_DIR = "tensorboard"


def copy_tensorboard(run_dir: Path, file: Callable[[str], Path]) -> int:
    """Copy the run's TensorBoard event files into a draft (``file`` = ``Draft.file``);
    returns how many were copied."""
    board = run_dir / TENSORBOARD_DIR
    paths = sorted(board.rglob("*tfevents*")) if board.is_dir() else []
    for path in paths:
        shutil.copyfile(path, file(f"{TENSORBOARD_DIR}/{path.relative_to(board).as_posix()}"))
    return len(paths)
