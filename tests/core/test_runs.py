"""Run folders: owned by the process that runs them; gc --runs removes only idle ones."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from gmpctl.core.runs import RUN_OWNER_FILE, open_run_dir, run_folders
from helpers import gmpctl, one_json


def _age(folder: Path, seconds: float) -> None:
    for p in folder.rglob("*"):
        if p.is_file():
            t = p.stat().st_mtime - seconds
            os.utime(p, (t, t))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_open_run_dir_owns_empties_and_keeps_on_resume(tmp_path: Path) -> None:
    run = open_run_dir(tmp_path, "fit-prior", "p-1", resume=False)
    (run / "checkpoint.pt").write_bytes(b"x")
    assert (run / RUN_OWNER_FILE).read_text().strip() == str(os.getpid())
    assert (open_run_dir(tmp_path, "fit-prior", "p-1", resume=True) / "checkpoint.pt").exists()
    assert not (open_run_dir(tmp_path, "fit-prior", "p-1", resume=False) / "checkpoint.pt").exists()
    [folder] = run_folders(tmp_path)
    assert folder.live and folder.path == run


def test_gc_runs_removes_killed_and_finished_runs_only(tmp_path: Path) -> None:
    live = open_run_dir(tmp_path, "train", "live-1/rank0", resume=False)
    killed = open_run_dir(tmp_path, "train", "killed-1/rank0", resume=False)
    (killed / "checkpoint.pt").write_bytes(b"\0" * 1000)
    (killed / RUN_OWNER_FILE).write_text(f"{_dead_pid()}\n")
    legacy = tmp_path / "runs" / "fit-command" / "old-1"  # an older gmpctl: no owner file
    legacy.mkdir(parents=True)
    (legacy / "checkpoint.pt").write_bytes(b"\0" * 10)
    recent = tmp_path / "runs" / "fit-command" / "recent-1"  # no owner, written just now
    recent.mkdir(parents=True)
    (recent / "checkpoint.pt").write_bytes(b"\0")
    for folder in (killed, legacy):
        _age(folder.parent if folder.name == "rank0" else folder, 3600)
    (tmp_path / "motion").mkdir()

    listed = one_json(gmpctl("artifacts", "gc", "--json", store=tmp_path).stdout)
    assert listed["removed"] == []
    kept = {Path(k["path"]).name: k for k in listed["runs_kept"]}
    assert set(kept) == {"live-1", "killed-1", "old-1", "recent-1"}
    assert kept["killed-1"]["live"] is False and kept["killed-1"]["bytes"] >= 1000

    dry = one_json(
        gmpctl("artifacts", "gc", "--runs", "--dry-run", "--json", store=tmp_path).stdout
    )
    assert sorted(Path(p).name for p in dry["removed"]) == ["killed-1", "old-1"]
    assert killed.exists()

    done = one_json(gmpctl("artifacts", "gc", "--runs", "--json", store=tmp_path).stdout)
    assert sorted(Path(p).name for p in done["removed"]) == ["killed-1", "old-1"]
    assert not killed.parent.exists() and not legacy.exists()
    assert live.exists() and recent.exists()  # this test process is alive: its run stays
