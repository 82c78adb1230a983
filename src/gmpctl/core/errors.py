"""The one exception family of gmpctl.

Every failure that a user can cause (bad file, bad field, bad reference) is an
``InputError``: the CLI prints its message as one line and exits with code 2.
Anything else derived from ``GmpctlError`` is an internal failure (exit 1).
"""

from __future__ import annotations

import sys
from collections.abc import Callable


class GmpctlError(Exception):
    """Base class of every error gmpctl raises on purpose."""

    exit_code: int = 1


class InputError(GmpctlError):
    """Bad usage or bad input: says what was wrong, where, and what would be valid."""

    exit_code = 2


class NotImplementedYet(GmpctlError):
    """A pipeline stage that exists as a command but is not built yet."""

    exit_code = 1


def run_script(main: Callable[[], None]) -> None:
    """Run a repo script's ``main`` under the CLI's contract for bad input: an
    :class:`InputError` (a wrong artifact ref, a missing file) prints one line to stderr
    and exits with code 2 instead of a traceback."""
    try:
        main()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
