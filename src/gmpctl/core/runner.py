"""The skeleton every stage shares: plan the artifact (its id known before any work),
reuse an identical one or start a run (with its run folder for checkpoints and logs),
then build the artifact in a draft that is committed atomically.

A stage's ``run_*(inputs, config, store, opts: RunOptions, *, on_progress=None)`` is then::

    run = start(store, plan, force=opts.force, run_folder=plan.folder_name, resume=opts.resume)
    if isinstance(run, Artifact):
        return run, True            # an identical artifact exists
    ...train, with run.run_dir...
    with run.draft(seed=opts.seed, device=opts.device, force=opts.force) as draft:
        ...write files into draft, metrics into draft.metrics...
    return finish(draft)
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from gmpctl.core.runs import open_run_dir
from gmpctl.core.store import Artifact, ArtifactStore, Draft, Plan


@dataclass(frozen=True)
class RunOptions:
    """How a stage's ``run_*`` function runs, the same for every stage (what it computes
    is its config): the seed (recorded in the artifact), the torch device, whether to
    recompute an artifact that exists, whether to continue the run's checkpoint, and the
    artifact's name (None: the stage's default). A stage ignores what it has no use for:
    retargeting runs on the CPU and keeps no checkpoint."""

    seed: int = 0
    device: str = "cpu"
    force: bool = False
    resume: bool = False
    name: str | None = None


@dataclass
class Run:
    """A started stage run."""

    store: ArtifactStore
    plan: Plan
    run_dir: Path | None
    """``<store>/runs/<stage>/<folder>`` (None for a stage that keeps no run folder)."""
    began: float = field(default_factory=time.perf_counter)

    @property
    def seconds(self) -> float:
        """Wall time since the run started, s."""
        return time.perf_counter() - self.began

    @contextmanager
    def draft(self, *, seed: int | None, device: str | None, force: bool) -> Iterator[Draft]:
        """The artifact's draft (:meth:`ArtifactStore.draft`): committed when the block
        ends without an exception, removed otherwise."""
        with self.store.draft(self.plan, seed=seed, device=device, force=force) as d:
            yield d


def start(
    store: ArtifactStore,
    plan: Plan,
    *,
    force: bool = False,
    reuse: bool = True,
    run_folder: str | None = None,
    resume: bool = False,
) -> Artifact | Run:
    """The identical committed artifact when there is one (unless ``force`` or not
    ``reuse``), else a started :class:`Run`; ``run_folder`` opens (and, unless ``resume``,
    empties) ``<store>/runs/<stage>/<run_folder>``."""
    if reuse and not force:
        found = store.existing(plan)
        if found is not None:
            return found
    began = time.perf_counter()
    run_dir = open_run_dir(store.root, plan.stage, run_folder, resume) if run_folder else None
    return Run(store, plan, run_dir, began)


def finish(draft: Draft) -> tuple[Artifact, bool]:
    """The committed artifact of a draft, and whether another process had committed the
    same id first (so this one was reused)."""
    assert draft.artifact is not None
    return draft.artifact, draft.reused
