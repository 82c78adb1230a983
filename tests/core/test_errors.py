"""gmpctl.core.errors: the repo scripts' bad-input contract (one line, exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gmpctl.core.errors import InputError, run_script

ROOT = Path(__file__).resolve().parents[2]


def test_run_script_turns_input_error_into_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    def main() -> None:
        raise InputError("artifact ref 'motion:x' not found")

    with pytest.raises(SystemExit) as exit_info:
        run_script(main)
    assert exit_info.value.code == 2
    assert capsys.readouterr().err == "error: artifact ref 'motion:x' not found\n"


def test_run_script_leaves_other_failures_alone() -> None:
    def main() -> None:
        raise RuntimeError("a bug")

    with pytest.raises(RuntimeError):
        run_script(main)


def test_a_script_names_a_missing_ref_in_one_line(tmp_path: Path) -> None:
    script = str(ROOT / "scripts" / "retarget_gait.py")
    done = subprocess.run(
        [sys.executable, script, "motion:nope", "--store", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "motion:nope" in lines[0] and "Traceback" not in done.stderr
