"""Bundles: an artifact and its lineage in one file, to carry between stores.

``export_bundle`` writes an artifact and every ancestor the store holds (optionally
leaving out some kinds, e.g. the motion at the root) into one ``.tar.xz``: members
``<kind>/<folder>/<file>``, only the files the manifests list plus the manifests, in a
fixed order with fixed metadata, so the same artifacts give the same bundle bytes.

``import_bundle`` reads one back into a store: every member must be a plain file at a
safe path of a known kind (no links, devices or paths that leave the folder; total size
bounded); the bundle is unpacked into a draft folder of the store, every artifact in it
is verified exactly as ``gmpctl artifacts verify`` does (file hashes, sizes, id, folder
name, no unlisted files), and only when all of them pass are they moved into place
(those whose id the store already holds are left as they are). A bundle that fails any
check is an :class:`~gmpctl.core.errors.InputError` and nothing is imported.
"""

from __future__ import annotations

import io
import lzma
import os
import shutil
import tarfile
import uuid
from pathlib import Path, PurePosixPath

from gmpctl.core.errors import InputError
from gmpctl.core.locking import file_lock
from gmpctl.core.manifest import ARTIFACT_KINDS, MANIFEST_NAME, check_relative_path, load_manifest
from gmpctl.core.store import LOCK_FILE, TMP_DIR, Artifact, ArtifactStore

#: Largest bundle content accepted on import (bytes, unpacked).
MAX_BUNDLE_BYTES = 1 << 30
#: Most members accepted on import.
MAX_MEMBERS = 10_000


def ancestors(store: ArtifactStore, art: Artifact) -> list[Artifact]:
    """``art`` and every ancestor the store holds, each once, ``art`` first."""
    out: list[Artifact] = []
    seen: set[str] = set()
    todo = [art]
    while todo:
        a = todo.pop(0)
        if a.manifest.id in seen:
            continue
        seen.add(a.manifest.id)
        out.append(a)
        todo += [p for p in (store.by_id(i.id) for i in a.manifest.inputs) if p is not None]
    return out


def export_bundle(
    store: ArtifactStore, art: Artifact, dest: Path, *, leave_out: tuple[str, ...] = ()
) -> list[Artifact]:
    """Write ``art`` and its ancestors (but kinds in ``leave_out``) to ``dest``
    (``.tar.xz``); returns the artifacts written."""
    arts = [a for a in ancestors(store, art) if a is art or a.manifest.kind not in leave_out]
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    with lzma.open(part, "wb", preset=9) as xz, tarfile.open(fileobj=xz, mode="w") as tar:
        for a in sorted(arts, key=lambda x: (x.manifest.kind, x.path.name)):
            rels = sorted([MANIFEST_NAME, *(f.path for f in a.manifest.files)])
            for rel in rels:
                data = (a.path / rel).read_bytes()
                info = tarfile.TarInfo(f"{a.manifest.kind}/{a.path.name}/{rel}")
                info.size, info.mode, info.mtime = len(data), 0o644, 0
                tar.addfile(info, io.BytesIO(data))
    os.replace(part, dest)
    return arts


def _member_path(name: str, bundle: Path) -> PurePosixPath:
    pure = PurePosixPath(name)
    parts = pure.parts
    if len(parts) < 3 or parts[0] not in ARTIFACT_KINDS:
        raise InputError(
            f"{bundle}: member {name!r}: expected <kind>/<artifact folder>/<file> with a kind "
            f"of {', '.join(ARTIFACT_KINDS)}"
        )
    try:
        check_relative_path("/".join(parts[2:])) if parts[2] != MANIFEST_NAME else None
        check_relative_path(parts[1])
    except ValueError as exc:
        raise InputError(f"{bundle}: member {name!r}: {exc}") from None
    if parts[1].startswith("."):
        raise InputError(f"{bundle}: member {name!r}: artifact folders may not start with '.'")
    return pure


def import_bundle(store: ArtifactStore, bundle: Path) -> list[tuple[Artifact, bool]]:
    """Import every artifact of ``bundle``; returns each with whether it was new."""
    from gmpctl.core.upkeep import verify_artifact

    if not bundle.is_file():
        raise InputError(f"{bundle}: no such bundle file")
    draft = store.root / TMP_DIR / f"import-{uuid.uuid4().hex[:12]}"
    draft.mkdir(parents=True)
    try:
        _unpack(bundle, draft)
        arts: list[Artifact] = []
        for kind_dir in sorted(p for p in draft.iterdir() if p.is_dir()):
            for folder in sorted(p for p in kind_dir.iterdir() if p.is_dir()):
                art = Artifact(load_manifest(folder / MANIFEST_NAME), folder)
                if art.manifest.kind != kind_dir.name:
                    raise InputError(
                        f"{bundle}: {kind_dir.name}/{folder.name}: its manifest says kind "
                        f"{art.manifest.kind!r}"
                    )
                problems = verify_artifact(art)
                if problems:
                    raise InputError(
                        f"{bundle}: {kind_dir.name}/{folder.name}: {problems[0]}"
                        + (f" (+{len(problems) - 1} more)" if len(problems) > 1 else "")
                    )
                arts.append(art)
        if not arts:
            raise InputError(f"{bundle}: holds no artifact")
        out: list[tuple[Artifact, bool]] = []
        with file_lock(store.root / LOCK_FILE):
            present = {a.manifest.id: store.by_id(a.manifest.id) for a in arts}
            for art in arts:  # every check before anything moves
                m, have = art.manifest, present[art.manifest.id]
                if have is not None and _hashes(have) != _hashes(art):
                    raise InputError(
                        f"{bundle}: {m.ref} ({m.id[:12]}): the store holds an artifact with "
                        "this id whose files differ (the same stage and config gave other "
                        "bytes there); import into another store (--store)"
                    )
                target = store.root / m.kind / art.path.name
                if have is None and target.exists():
                    raise InputError(f"{bundle}: {target} exists and is not artifact {m.id[:12]}")
            for art in arts:
                m, have = art.manifest, present[art.manifest.id]
                if have is not None:
                    out.append((have, False))
                    continue
                target = store.root / m.kind / art.path.name
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(art.path, target)
                out.append((Artifact(m, target), True))
        return out
    finally:
        shutil.rmtree(draft, ignore_errors=True)


def _hashes(art: Artifact) -> dict[str, str]:
    return {f.path: f.sha256 for f in art.manifest.files}


def _unpack(bundle: Path, into: Path) -> None:
    total = 0
    try:
        with tarfile.open(bundle, mode="r:*") as tar:
            members = tar.getmembers()
            if len(members) > MAX_MEMBERS:
                raise InputError(f"{bundle}: {len(members)} members; at most {MAX_MEMBERS}")
            for member in members:
                if member.isdir():
                    d = PurePosixPath(member.name)
                    if d.is_absolute() or ".." in d.parts:
                        raise InputError(f"{bundle}: member {member.name!r} leaves the bundle")
                    continue
                if not member.isfile():
                    raise InputError(
                        f"{bundle}: member {member.name!r} is not a plain file (links, devices "
                        "and other special members are refused)"
                    )
                pure = _member_path(member.name, bundle)
                total += member.size
                if total > MAX_BUNDLE_BYTES:
                    raise InputError(f"{bundle}: more than {MAX_BUNDLE_BYTES} bytes unpacked")
                target = into.joinpath(*pure.parts)
                target.parent.mkdir(parents=True, exist_ok=True)
                source = tar.extractfile(member)
                assert source is not None
                with open(target, "wb") as fh:
                    shutil.copyfileobj(source, fh)
    except (tarfile.TarError, lzma.LZMAError, EOFError, OSError) as exc:
        raise InputError(f"{bundle}: not a readable bundle ({exc})") from None
