"""One progress bar for the training stages: a rich bar on stderr when interactive."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from typing import Any

from gmpctl.cli.output import Output

Describe = Callable[[dict[str, float]], str]


def progress(out: Output, label: str, total: int, describe: Describe, offset: int = 0) -> Any:
    """A context giving the callback ``(done, record)`` of a training loop, or ``None``
    when not interactive; ``done + offset`` is the bar's position."""
    if not out.interactive:
        return nullcontext(None)
    return _Bar(out, label, total, describe, offset)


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
