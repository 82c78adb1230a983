"""Bundles: an artifact and its lineage carried to another store, verified on import."""

from __future__ import annotations

import io
import lzma
import tarfile
from pathlib import Path

import pytest

from conftest import make_artifact
from gmpctl.core.bundle import export_bundle, import_bundle
from gmpctl.core.errors import InputError
from gmpctl.core.store import ArtifactStore


def _chain(store: ArtifactStore) -> list:
    motion = make_artifact(store, name="m", kind="motion", content="motion")
    prior = make_artifact(store, name="p", kind="prior", inputs=[motion], content="prior")
    policy = make_artifact(store, name="w", kind="policy", inputs=[prior], content="policy")
    return [motion, prior, policy]


def test_export_then_import_gives_the_same_artifacts(tmp_path: Path) -> None:
    src = ArtifactStore(tmp_path / "a")
    motion, prior, policy = _chain(src)
    bundle = tmp_path / "b.tar.xz"
    arts = export_bundle(src, policy, bundle, leave_out=("motion",))
    assert {a.manifest.id for a in arts} == {policy.manifest.id, prior.manifest.id}
    again = tmp_path / "c.tar.xz"
    export_bundle(src, policy, again, leave_out=("motion",))
    assert bundle.read_bytes() == again.read_bytes()  # reproducible bytes
    dst = ArtifactStore(tmp_path / "dst")
    got = import_bundle(dst, bundle)
    assert sorted(a.manifest.id for a, new in got if new) == sorted(a.manifest.id for a in arts)
    back = dst.resolve("policy:w")
    assert back.manifest.id == policy.manifest.id
    assert back.file("data/payload.txt").read_text() == "policy"
    assert dst.by_id(motion.manifest.id) is None
    # a second import finds them present and changes nothing
    assert all(not new for _, new in import_bundle(dst, bundle))
    # a store whose artifact of the same id holds other bytes refuses the bundle
    other = ArtifactStore(tmp_path / "other")
    make_artifact(other, name="m", kind="motion", content="motion")
    make_artifact(other, name="p", kind="prior", inputs=[motion], content="PRIOR")
    with pytest.raises(InputError, match="whose files differ"):
        import_bundle(other, bundle)
    assert other.by_id(policy.manifest.id) is None


def _rewrite(bundle: Path, out: Path, edit) -> None:  # type: ignore[no-untyped-def]
    with tarfile.open(bundle, "r:xz") as tar:
        members = [(m, tar.extractfile(m).read()) for m in tar.getmembers()]  # type: ignore[union-attr]
    with lzma.open(out, "wb") as xz, tarfile.open(fileobj=xz, mode="w") as tar:
        for m, data in members:
            m, data = edit(m, data)
            if m is not None:
                m.size = len(data)
                tar.addfile(m, io.BytesIO(data))


def test_a_tampered_or_hostile_bundle_imports_nothing(tmp_path: Path) -> None:
    src = ArtifactStore(tmp_path / "a")
    policy = _chain(src)[-1]
    bundle = tmp_path / "b.tar.xz"
    export_bundle(src, policy, bundle)

    def flip(m, data):  # type: ignore[no-untyped-def]
        if m.name.endswith("payload.txt") and "/w-" in m.name:
            return m, b"Policy"
        return m, data

    def escape(m, data):  # type: ignore[no-untyped-def]
        if m.name.endswith("payload.txt") and "/w-" in m.name:
            m.name = "policy/../../evil.txt"
        return m, data

    def link(m, data):  # type: ignore[no-untyped-def]
        if m.name.endswith("payload.txt") and "/w-" in m.name:
            m.type, m.linkname = tarfile.SYMTYPE, "/etc/passwd"
            return m, b""
        return m, data

    for edit, message in (
        (flip, "sha256 differs"),
        (escape, "must be relative"),
        (link, "not a plain file"),
    ):
        bad = tmp_path / f"{edit.__name__}.tar.xz"
        _rewrite(bundle, bad, edit)
        dst = ArtifactStore(tmp_path / f"dst-{edit.__name__}")
        with pytest.raises(InputError, match=message):
            import_bundle(dst, bad)
        assert dst.artifacts() == []
        assert not (tmp_path / "evil.txt").exists()
    junk = tmp_path / "junk.tar.xz"
    junk.write_bytes(b"not a bundle")
    with pytest.raises(InputError, match="not a readable bundle"):
        import_bundle(ArtifactStore(tmp_path / "j"), junk)
