"""The one hook by which an artifact kind becomes evaluable by ``gmpctl eval``.

An *evaluable* artifact yields motion to score: a function registered for its kind
turns it into an :class:`EvaluableMotion` (the motions, their names, the reference
artifact found through its lineage, and a label for people). The metric code
(:mod:`gmpctl.metrics.suite`, :mod:`gmpctl.evaluate.stage`) only ever sees that
result, so adding a kind never means editing it. The hook's types live in core, so a
stage that makes its kind evaluable imports core only, and the eval stage, above every
stage, finds the hooks by kind.

Built in: ``motion`` and ``rollout`` (both keep their motion as ``clips/<clip>.mcap``,
:mod:`gmpctl.core.motion_artifact`); their reference is the nearest ancestor of kind
``motion`` in their lineage (for a motion artifact: the motion it was made from; a
retargeted motion artifact has none, so ``gmpctl eval`` asks for ``--reference``).

Registering a kind from its own package (e.g. the prior, which generates motion)::

    # src/gmpctl/prior/evaluable.py
    from gmpctl.core.evaluable import (
        EvalOptions, EvaluableMotion, lineage_motion, register_evaluable,
    )

    def prior_motion(store, art, options: EvalOptions) -> EvaluableMotion:
        motions = generate(art, seed=options.seed, device=options.device)  # list[Motion]
        return EvaluableMotion(
            motions=motions,
            names=[f"sample{i}" for i in range(len(motions))],
            reference=lineage_motion(store, art),  # the mocap it was fitted on
            label=f"{art.ref} ({len(motions)} generated clip(s))",
        )

    register_evaluable("prior", prior_motion)

Discovery: when a kind is looked up that is not registered yet, every module
``gmpctl.<subpackage>.evaluable`` that exists is imported once (so the file above is
all a package needs; nothing is imported when the built-in kinds suffice).

Contract of a hook ``fn(store, artifact, options) -> EvaluableMotion``:

* ``motions`` non-empty, all of one robot (``Motion.metadata["profile"]`` set), each
  with a distinct entry in ``names``; ``options.clips`` (glob patterns, or ``None`` for
  all) *may* be used to produce only the matching clips; the stage applies it again.
* ``reference``: the artifact to compare with when the user gives no ``--reference``,
  or ``None`` when the lineage has none. It must hold clips in the motion layout.
* Raise :class:`~gmpctl.core.errors.InputError` for unusable input.
* Hooks run before the stage's reuse check (they name the reference). A hook that is
  expensive (sampling a prior, rolling out a policy) should store its motion as an
  artifact of its own (e.g. a ``rollout``) and reuse it, so reruns stay cheap.
"""

from __future__ import annotations

import fnmatch
import importlib
import os
import pkgutil
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from gmpctl.core.errors import InputError
from gmpctl.core.motion import Motion
from gmpctl.core.motion_artifact import clip_files, load_motions
from gmpctl.core.store import Artifact, ArtifactStore

REFERENCE_KIND = "motion"


@dataclass(frozen=True)
class EvalOptions:
    """What the user asked for, passed to every hook."""

    clips: tuple[str, ...] | None = None
    """Glob patterns of the clips to evaluate (``None``: all)."""
    seed: int = 0
    """Random seed for hooks that sample motion."""
    device: str = "cpu"
    """Torch device for hooks that run a network."""


@dataclass(frozen=True)
class EvaluableMotion:
    """Motion to evaluate, as a hook returns it."""

    motions: list[Motion]
    reference: Artifact | None
    label: str
    names: list[str] = field(default_factory=list)
    """One name per motion (empty: ``clip0``, ``clip1``, ...)."""

    def named(self) -> dict[str, Motion]:
        """Name -> motion; checks that names and motions agree."""
        names = self.names or [f"clip{i}" for i in range(len(self.motions))]
        if len(names) != len(self.motions) or len(set(names)) != len(names):
            raise InputError(
                f"{self.label}: {len(self.motions)} motions named {names}; "
                "expected one distinct name per motion"
            )
        return dict(zip(names, self.motions, strict=True))


EvaluableFn = Callable[[ArtifactStore, Artifact, EvalOptions], EvaluableMotion]

_REGISTRY: dict[str, EvaluableFn] = {}
_DISCOVERED: list[bool] = []


def register_evaluable(kind: str, fn: EvaluableFn, *, replace: bool = False) -> None:
    """Make artifacts of ``kind`` evaluable through ``fn`` (see the module docstring)."""
    if kind in _REGISTRY and not replace and _REGISTRY[kind] is not fn:
        raise ValueError(f"evaluable kind {kind!r} is already registered")
    _REGISTRY[kind] = fn


def _discover() -> None:
    """Import every ``gmpctl.<subpackage>.evaluable`` module once (they register)."""
    if _DISCOVERED:
        return
    _DISCOVERED.append(True)
    import gmpctl

    for info in pkgutil.iter_modules(gmpctl.__path__):
        if not info.ispkg or info.name in ("core", "evaluate"):
            continue
        folders = [os.path.join(root, info.name) for root in gmpctl.__path__]
        if any(m.name == "evaluable" for m in pkgutil.iter_modules(folders)):
            importlib.import_module(f"gmpctl.{info.name}.evaluable")


def evaluable_kinds() -> list[str]:
    """Every kind that can be evaluated, after discovery."""
    _discover()
    return sorted(_REGISTRY)


def evaluable_fn(art: Artifact) -> EvaluableFn:
    """The hook for ``art``'s kind, or an ``InputError`` saying the artifact has no motion."""
    kind = art.manifest.kind
    if kind not in _REGISTRY:
        _discover()
    if kind not in _REGISTRY:
        raise InputError(
            f"{art.ref}: {kind} artifacts hold no motion to evaluate; "
            f"expected an artifact of kind {', '.join(sorted(_REGISTRY))}"
        )
    return _REGISTRY[kind]


def to_evaluable(store: ArtifactStore, art: Artifact, options: EvalOptions) -> EvaluableMotion:
    """Run the hook registered for ``art``'s kind."""
    result = evaluable_fn(art)(store, art, options)
    if not result.motions:
        raise InputError(f"{art.ref}: no motion to evaluate; expected at least one clip")
    return result


def lineage_motion(store: ArtifactStore, art: Artifact) -> Artifact | None:
    """The nearest ancestor of kind ``motion`` of ``art`` (breadth first; not ``art``)."""
    seen = {art.manifest.id}
    queue = deque(art.manifest.inputs)
    while queue:
        ref = queue.popleft()
        if ref.id in seen:
            continue
        seen.add(ref.id)
        parent = store.by_id(ref.id)
        if parent is None:
            continue
        if parent.manifest.kind == REFERENCE_KIND:
            return parent
        queue.extend(parent.manifest.inputs)
    return None


def select_names(
    names: Sequence[str], patterns: Sequence[str] | None, label: str, what: str = "--clip"
) -> list[str]:
    """Names matching any of the glob ``patterns`` (all when ``None``), in ``names`` order.

    Every pattern must match at least one name.
    """
    if patterns is None:
        return list(names)
    for pattern in patterns:
        if not fnmatch.filter(names, pattern):
            raise InputError(
                f"{what} {pattern!r}: no clip of {label} matches (clips: {', '.join(names)})"
            )
    return [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]


def generated_motion(
    store: ArtifactStore,
    art: Artifact,
    options: EvalOptions,
    named: Sequence[tuple[str, Motion]],
    what: str,
) -> EvaluableMotion:
    """The hook result of a kind that generates its motion (a prior's samples, a command
    encoder's references, a policy's rollouts): ``named`` (name, motion) pairs, those
    ``options.clips`` selects, scored against the motion in ``art``'s lineage; the label
    reads ``"<ref> (<n> <what>)"``."""
    keep = set(select_names([n for n, _ in named], options.clips, art.ref))
    pairs = [(n, m) for n, m in named if n in keep]
    return EvaluableMotion(
        motions=[m for _, m in pairs],
        names=[n for n, _ in pairs],
        reference=lineage_motion(store, art),
        label=f"{art.ref} ({len(pairs)} {what})",
    )


def clip_layout_motion(
    store: ArtifactStore, art: Artifact, options: EvalOptions
) -> EvaluableMotion:
    """The hook of kinds stored as ``clips/<clip>.mcap`` (motion, rollout)."""
    wanted = select_names(list(clip_files(art)), options.clips, art.ref)
    motions = load_motions(art, wanted)
    return EvaluableMotion(
        motions=list(motions.values()),
        names=list(motions),
        reference=lineage_motion(store, art),
        label=f"{art.ref} ({len(motions)} clip(s))",
    )


register_evaluable("motion", clip_layout_motion)
register_evaluable("rollout", clip_layout_motion)
