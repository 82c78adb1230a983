"""Progress of the training stages on stderr: a rich bar when stderr is a terminal, one
plain line per chunk/epoch/iteration with ``gmpctl --progress plain`` (logs, CI), or none.

The mode: ``gmpctl --progress {auto,bar,plain,off}`` or the ``GMPCTL_PROGRESS`` variable;
``auto`` (the default) is ``bar`` on a terminal and ``off`` otherwise."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from contextlib import nullcontext
from typing import Any

from gmpctl.cli.output import Output

Describe = Callable[[dict[str, float]], str]

#: Environment variable holding the progress mode (``gmpctl --progress`` sets it).
PROGRESS_ENV = "GMPCTL_PROGRESS"
MODES = ("auto", "bar", "plain", "off")


def mode(out: Output) -> str:
    """The progress mode in force: ``bar``, ``plain`` or ``off``."""
    chosen = os.environ.get(PROGRESS_ENV, "auto")
    if chosen not in MODES:
        chosen = "auto"
    if chosen == "auto":
        return "bar" if out.interactive else "off"
    return chosen


def progress(out: Output, label: str, total: int, describe: Describe, offset: int = 0) -> Any:
    """A context giving the callback ``(done, record)`` of a training loop, or ``None``
    when progress is off; ``done + offset`` is the position out of ``total``."""
    chosen = mode(out)
    if chosen == "off":
        return nullcontext(None)
    if chosen == "plain":
        return nullcontext(_Lines(label, total, describe, offset).update)
    return _Bar(out, label, total, describe, offset)


class _Lines:
    """One line per update on stderr, flushed: ``train 25/900 12 s  episode 3.1 s ...``."""

    def __init__(self, label: str, total: int, describe: Describe, offset: int):
        self.label, self.total, self.describe, self.offset = label, total, describe, offset
        self.began = time.perf_counter()

    def update(self, done: int, record: dict[str, float]) -> None:
        seconds = time.perf_counter() - self.began
        line = f"{self.label} {done + self.offset}/{self.total} {seconds:.0f} s  "
        sys.stderr.write(line + self.describe(record) + "\n")
        sys.stderr.flush()


class _Bar:
    def __init__(self, out: Output, label: str, total: int, describe: Describe, offset: int):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        self.progress = Progress(
            TextColumn(label),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.description}"),
            console=out.err,
            transient=True,
        )
        self.total, self.describe, self.offset = total, describe, offset
        self.task: Any = None

    def __enter__(self) -> Callable[[int, dict[str, float]], None]:
        self.progress.__enter__()
        self.task = self.progress.add_task("", total=self.total)
        return self.update

    def __exit__(self, *exc: Any) -> None:
        self.progress.__exit__(*exc)

    def update(self, done: int, record: dict[str, float]) -> None:
        self.progress.update(
            self.task, completed=done + self.offset, description=self.describe(record)
        )
