"""How every command talks: one JSON object on stdout with --json, human text otherwise.

With ``--json`` stdout carries exactly one JSON object (the result, or the
error) and nothing else. Progress and chatter go to stderr and only when
stderr is a terminal. Without ``--json`` the result is printed for people.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from typing import Any

from rich.console import Console

_state: dict[str, bool] = {"json": False}


def json_mode() -> bool:
    return _state["json"]


class Output:
    """The output channel of one command invocation."""

    def __init__(self, as_json: bool) -> None:
        _state["json"] = as_json
        self.as_json = as_json
        self.err = Console(stderr=True, quiet=not sys.stderr.isatty())
        self.out = Console(width=None if sys.stdout.isatty() else 160)

    @property
    def interactive(self) -> bool:
        return not self.err.quiet

    def note(self, message: str) -> None:
        """Chatter for people watching (stderr, terminal only)."""
        self.err.print(message)

    def warn(self, message: str) -> None:
        """A warning for every caller, terminal or not (stderr, one line)."""
        print(f"warning: {message}", file=sys.stderr)

    def result(
        self, payload: dict[str, Any], human: Callable[[Console], None] | None = None
    ) -> None:
        """The command's result: JSON on stdout, or ``human`` rendering for people."""
        if self.as_json:
            emit_json(payload)
        elif human is not None:
            human(self.out)
        else:
            self.out.print_json(data=payload)


def _finite(value: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def emit_json(payload: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(_finite(payload), default=str, allow_nan=False) + "\n")
    sys.stdout.flush()


def artifact_result(art: Any, reused: bool) -> dict[str, Any]:
    """The head every stage's JSON result starts with: which artifact, where, reused or not."""
    return {
        "ok": True,
        "ref": art.ref,
        "id": art.manifest.id,
        "path": str(art.path),
        "reused": reused,
    }
