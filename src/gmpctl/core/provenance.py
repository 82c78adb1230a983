"""Where an artifact came from: gmpctl version, git state of the checkout, command line."""

from __future__ import annotations

import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

from gmpctl import __version__
from gmpctl.core.manifest import Provenance
from gmpctl.core.paths import checkout_root


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout


def git_state() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the checkout gmpctl runs from, or (None, None) outside one."""
    root = checkout_root()
    if root is None or not (root / ".git").exists():
        return None, None
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return commit.strip(), bool(status.strip()) if status is not None else None


#: Set to 1 (``gmpctl --no-verify``) to read artifact files without checking their hashes.
NO_VERIFY_ENV = "GMPCTL_NO_VERIFY"


def verification_enabled() -> bool:
    """Whether artifact files are checked against their manifests when read."""
    return os.environ.get(NO_VERIFY_ENV, "") not in ("1", "true", "yes")


def current_provenance(argv: list[str] | None = None) -> Provenance:
    commit, dirty = git_state()
    args = sys.argv if argv is None else argv
    command = shlex.join(["gmpctl", *args[1:]]) if args else "gmpctl"
    return Provenance(
        gmpctl_version=__version__,
        git_commit=commit,
        git_dirty=dirty,
        command=command,
        python=platform.python_version(),
        platform=f"{platform.system()}-{platform.machine()}",
        inputs_verified=verification_enabled(),
    )
