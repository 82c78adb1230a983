"""Run folders of the training stages (``<store>/runs/<stage>/...``): the one owner of
where TensorBoard logs live and how they travel into the artifact."""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

#: TensorBoard logs, in the run folder and in the artifact.
TENSORBOARD_DIR = "tensorboard"
#: The folder under the store that holds every stage's run folders.
RUNS_DIR = "runs"
#: The pid of the process that last opened a run folder.
RUN_OWNER_FILE = ".gmpctl-run-owner"
#: A run folder written to this recently (s) counts as live whatever its owner file says
#: (runs checkpoint every minute or two; folders of older gmpctl versions have no owner).
RECENT_S = 600.0


def open_run_dir(root: Path, stage: str, folder: str, resume: bool) -> Path:
    """``<root>/runs/<stage>/<folder>``, emptied unless ``resume``, owned by this process
    (so that ``gmpctl artifacts gc --runs`` leaves it alone while the run is alive)."""
    run_dir = root / RUNS_DIR / stage / folder
    if not resume and run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / RUN_OWNER_FILE).write_text(f"{os.getpid()}\n", encoding="utf-8")
    return run_dir


@dataclass(frozen=True)
class RunFolder:
    """One run folder: its path, whether a live process owns it, its size in bytes."""

    path: Path
    live: bool
    size: int


def run_folders(root: Path) -> list[RunFolder]:
    """Every run folder of the store (``runs/<stage>/<folder>``; a train run's ``rank*``
    folders count as one), with its owner's liveness and its size."""
    base = root / RUNS_DIR
    out: list[RunFolder] = []
    for stage in sorted(base.iterdir()) if base.is_dir() else []:
        for folder in sorted(stage.iterdir()) if stage.is_dir() else []:
            if not folder.is_dir():
                continue
            files = [p for p in folder.rglob("*") if p.is_file()]
            newest = max((p.stat().st_mtime for p in files), default=0.0)
            owners = [p for p in files if p.name == RUN_OWNER_FILE]
            live = any(_alive(p) for p in owners) or time.time() - newest < RECENT_S
            out.append(RunFolder(folder, live, sum(p.stat().st_size for p in files)))
    return out


def _alive(owner: Path) -> bool:
    try:
        pid = int(owner.read_text(encoding="utf-8").strip())
    except (OSError, ValueError):
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def copy_tensorboard(run_dir: Path, file: Callable[[str], Path]) -> int:
    """Copy the run's TensorBoard event files into a draft (``file`` = ``Draft.file``);
    returns how many were copied."""
    board = run_dir / TENSORBOARD_DIR
    paths = sorted(board.rglob("*tfevents*")) if board.is_dir() else []
    for path in paths:
        shutil.copyfile(path, file(f"{TENSORBOARD_DIR}/{path.relative_to(board).as_posix()}"))
    return len(paths)
