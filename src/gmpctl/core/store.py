"""The artifact store: ``<root>/<kind>/<name>-<shortid>/`` folders with a manifest and files.

Writes are atomic: a stage fills a draft folder under ``<root>/.tmp``; on
success the file hashes are taken, the manifest is written last and the draft
is renamed into place under a store-wide lock. An interrupted run leaves only
a draft, which is invisible to every reader and removed by ``gc``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from gmpctl.core.errors import InputError
from gmpctl.core.hashing import artifact_key, sha256_file
from gmpctl.core.locking import file_lock
from gmpctl.core.manifest import (
    ARTIFACT_KINDS,
    MANIFEST_NAME,
    SCHEMA_VERSION,
    FileEntry,
    InputRef,
    Manifest,
    MetricValue,
    check_relative_path,
    load_manifest,
    name_problem,
)
from gmpctl.core.provenance import current_provenance, verification_enabled

_VERIFIED: set[tuple[str, int, int, str]] = set()

TMP_DIR = ".tmp"
TRASH_DIR = ".trash"
LOCK_FILE = ".lock"
OWNER_FILE = ".gmpctl-draft-owner"


@dataclass(frozen=True)
class Artifact:
    """A committed artifact: its manifest and its folder."""

    manifest: Manifest
    path: Path

    @property
    def ref(self) -> str:
        return self.manifest.ref

    def file(self, rel: str) -> Path:
        """Absolute path of a listed file, checked against its manifest entry (size and
        sha256; skipped with ``gmpctl --no-verify``): every stage reads its inputs through
        here, so a changed, truncated or deleted file is an InputError naming the artifact
        and the file, before any of it is used. Refuses paths that leave the artifact."""
        rel = _safe_rel(rel)
        entries = {f.path: f for f in self.manifest.files}
        if rel not in entries:
            listed = ", ".join(entries) or "none"
            raise InputError(f"{self.ref}: no file {rel!r} in the artifact (files: {listed})")
        path = self.path / rel
        if verification_enabled():
            _check_file(self, path, entries[rel])
        return path

    def as_input(self, role: str = "input") -> InputRef:
        m = self.manifest
        return InputRef(kind=m.kind, id=m.id, name=m.name, version=m.version, role=role)

    def summary(self) -> dict[str, Any]:
        m = self.manifest
        return {
            "ref": m.ref,
            "id": m.id,
            "kind": m.kind,
            "name": m.name,
            "version": m.version,
            "created_at": m.created_at.isoformat(),
            "path": str(self.path),
            "metrics": m.metrics,
        }


def _check_file(art: Artifact, path: Path, entry: FileEntry) -> None:
    hint = "(`gmpctl artifacts verify` lists every difference; `gmpctl --no-verify` skips this)"
    try:
        st = path.stat()
    except OSError:
        raise InputError(f"{art.ref}: {entry.path}: missing from {art.path} {hint}") from None
    key = (str(path), st.st_size, st.st_mtime_ns, entry.sha256)
    if key in _VERIFIED:
        return
    if st.st_size != entry.size:
        raise InputError(
            f"{art.ref}: {entry.path}: {st.st_size} bytes, its manifest says {entry.size} {hint}"
        )
    if sha256_file(path) != entry.sha256:
        raise InputError(f"{art.ref}: {entry.path}: sha256 differs from its manifest {hint}")
    _VERIFIED.add(key)


def _safe_rel(rel: str) -> str:
    try:
        return check_relative_path(rel)
    except ValueError as exc:
        raise InputError(str(exc)) from None


@dataclass(frozen=True)
class Plan:
    """What a stage is about to produce; its id is known before any work is done."""

    kind: str
    name: str
    stage: str
    stage_version: int
    config: dict[str, Any]
    inputs: tuple[InputRef, ...]
    id: str

    @property
    def folder_name(self) -> str:
        return f"{self.name}-{self.id[:12]}"


@dataclass
class Draft:
    """A folder a stage writes into; becomes an artifact on ``commit``."""

    store: ArtifactStore
    plan: Plan
    path: Path
    seed: int | None
    device: str | None
    force: bool
    metrics: dict[str, MetricValue] = field(default_factory=dict)
    artifact: Artifact | None = None
    reused: bool = False
    """Set on commit: another process committed the same id first (without --force), so
    this draft was dropped and ``artifact`` is that process's."""

    def file(self, rel: str) -> Path:
        """Path to write ``rel`` at (parent folders created)."""
        target = self.path / _safe_rel(rel)
        target.parent.mkdir(parents=True, exist_ok=True)
        return target


class ArtifactStore:
    """Reads and writes artifacts under one root folder."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)

    # ------------------------------------------------------------------ writing
    def plan(
        self,
        *,
        kind: str,
        name: str,
        stage: str,
        stage_version: int,
        config: dict[str, Any],
        inputs: list[Artifact] | None = None,
        roles: list[str] | None = None,
    ) -> Plan:
        if kind not in ARTIFACT_KINDS:
            raise InputError(f"artifact kind {kind!r} unknown; expected one of {ARTIFACT_KINDS}")
        problem = name_problem(name)  # before any work, not at the commit after it
        if problem:
            raise InputError(f"--name: {problem}")
        arts = inputs or []
        refs = tuple(
            a.as_input(r) for a, r in zip(arts, roles or ["input"] * len(arts), strict=True)
        )
        key = artifact_key(kind, name, stage, stage_version, config, [r.id for r in refs])
        return Plan(kind, name, stage, stage_version, config, refs, key)

    def existing(self, plan: Plan) -> Artifact | None:
        """The committed artifact with this plan's id, if any (for reuse without --force)."""
        folder = self.root / plan.kind / plan.folder_name
        if not (folder / MANIFEST_NAME).is_file():
            return None
        return Artifact(load_manifest(folder / MANIFEST_NAME), folder)

    @contextlib.contextmanager
    def draft(
        self, plan: Plan, *, seed: int | None = None, device: str | None = None, force: bool = False
    ) -> Iterator[Draft]:
        """Build an artifact atomically; on any exception the draft is removed."""
        tmp = self.root / TMP_DIR / f"{plan.folder_name}.{uuid.uuid4().hex[:8]}"
        tmp.mkdir(parents=True)
        (tmp / OWNER_FILE).write_text(f"{os.getpid()}\n", encoding="utf-8")
        draft = Draft(self, plan, tmp, seed, device, force)
        try:
            yield draft
            draft.artifact = self._commit(draft)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    def _file_entries(self, folder: Path) -> list[FileEntry]:
        entries = []
        for p in sorted(folder.rglob("*")):
            if p.is_symlink():
                raise InputError(f"{p}: artifacts may not contain links")
            if p.is_file() and p.name != OWNER_FILE:
                rel = p.relative_to(folder).as_posix()
                entries.append(FileEntry(path=rel, sha256=sha256_file(p), size=p.stat().st_size))
        return entries

    def _next_version(self, kind: str, name: str) -> int:
        versions = [a.manifest.version for a in self.artifacts(kind) if a.manifest.name == name]
        return max(versions, default=0) + 1

    def _commit(self, draft: Draft) -> Artifact:
        (draft.path / OWNER_FILE).unlink()
        files = self._file_entries(draft.path)
        plan = draft.plan
        target = self.root / plan.kind / plan.folder_name
        with file_lock(self.root / LOCK_FILE):
            present = (target / MANIFEST_NAME).is_file()
            if present and not draft.force:
                draft.reused = True
                return Artifact(load_manifest(target / MANIFEST_NAME), target)
            # recomputing an id keeps its version: refs printed for it stay valid
            version = (
                load_manifest(target / MANIFEST_NAME).version
                if present
                else self._next_version(plan.kind, plan.name)
            )
            manifest = Manifest(
                schema_version=SCHEMA_VERSION,
                kind=plan.kind,  # type: ignore[arg-type]
                id=plan.id,
                name=plan.name,
                version=version,
                stage=plan.stage,
                stage_version=plan.stage_version,
                created_at=datetime.now(timezone.utc),
                provenance=current_provenance(),
                config=plan.config,
                inputs=list(plan.inputs),
                files=files,
                metrics=draft.metrics,
                seed=draft.seed,
                device=draft.device,
            )
            _write_atomic(draft.path / MANIFEST_NAME, manifest.to_json())
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.exists():
                trash = self.root / TRASH_DIR / f"{plan.folder_name}.{uuid.uuid4().hex[:8]}"
                trash.parent.mkdir(parents=True, exist_ok=True)
                os.replace(target, trash)
            os.replace(draft.path, target)
        shutil.rmtree(self.root / TRASH_DIR, ignore_errors=True)
        return Artifact(manifest, target)

    # ------------------------------------------------------------------ reading
    def artifacts(self, kind: str | None = None) -> list[Artifact]:
        """Every valid artifact (of one kind), oldest first; unreadable ones are skipped."""
        return [a for a, _ in self._scan(kind) if a is not None]

    def broken(self, kind: str | None = None) -> list[tuple[Path, str]]:
        """Folders whose manifest cannot be read, with the reason."""
        return [(p, err) for a, (p, err) in self._scan(kind) if a is None]

    def _scan(self, kind: str | None) -> list[tuple[Artifact | None, tuple[Path, str]]]:
        kinds = [kind] if kind else list(ARTIFACT_KINDS)
        found: list[tuple[Artifact | None, tuple[Path, str]]] = []
        for k in kinds:
            base = self.root / k
            if not base.is_dir():
                continue
            for folder in sorted(base.iterdir()):
                if folder.name.startswith(".") or not folder.is_dir():
                    continue
                try:
                    art = Artifact(load_manifest(folder / MANIFEST_NAME), folder)
                    found.append((art, (folder, "")))
                except InputError as exc:
                    found.append((None, (folder, str(exc))))
        found.sort(key=lambda t: t[0].manifest.created_at.timestamp() if t[0] else 0.0)
        return found

    def resolve(self, ref: str, kind: str | None = None) -> Artifact:
        from gmpctl.core.refs import resolve_ref

        return resolve_ref(self, ref, kind)

    def named_or_newest(self, ref: str | None, kind: str, hint: str) -> Artifact:
        """The artifact ``ref`` names (of ``kind``), or the newest of ``kind``; ``hint``
        says how to make one when there is none."""
        if ref:
            return self.resolve(ref, kind)
        arts = self.artifacts(kind)
        if not arts:
            raise InputError(f"store {self.root}: no {kind} artifact; {hint} or give a REF")
        return max(arts, key=lambda a: a.manifest.created_at)

    def by_id(self, artifact_id: str) -> Artifact | None:
        for art in self.artifacts():
            if art.manifest.id == artifact_id:
                return art
        return None

    # ------------------------------------------------------------------ upkeep
    def garbage(self, max_age_s: float = 0.0) -> list[Path]:
        """Abandoned drafts (owner process gone, or older than max_age_s if > 0) and trash."""
        out: list[Path] = []
        tmp = self.root / TMP_DIR
        if tmp.is_dir():
            for d in sorted(tmp.iterdir()):
                if _abandoned(d, max_age_s):
                    out.append(d)
        trash = self.root / TRASH_DIR
        if trash.is_dir():
            out.extend(sorted(trash.iterdir()))
        return out


def _abandoned(draft: Path, max_age_s: float) -> bool:
    owner = draft / OWNER_FILE
    try:
        pid = int(owner.read_text(encoding="utf-8").strip())
    except (OSError, ValueError):
        return True
    if max_age_s > 0 and time.time() - owner.stat().st_mtime > max_age_s:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
