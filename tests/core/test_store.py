from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import make_artifact
from gmpctl.core.errors import InputError
from gmpctl.core.store import TMP_DIR, ArtifactStore
from gmpctl.core.upkeep import lineage, prunable, verify_artifact


def test_layout_and_reuse(store: ArtifactStore, make_art) -> None:
    art = make_art()
    assert art.path == store.root / "motion" / f"clip-{art.manifest.id[:12]}"
    assert (art.path / "manifest.json").is_file()
    again = make_art()
    assert again.manifest == art.manifest
    assert [a.ref for a in store.artifacts()] == ["motion:clip@v1"]


def test_versions_count_per_name_and_force_keeps_the_version(
    store: ArtifactStore, make_art
) -> None:
    v1 = make_art(config={"a": 1})
    v2 = make_art(config={"a": 2})
    forced = make_art(config={"a": 2}, force=True, content="recomputed")
    # the same id recomputed is the same artifact: its version (and v2's ref) stay valid
    assert (v1.manifest.version, v2.manifest.version, forced.manifest.version) == (1, 2, 2)
    assert forced.path == v2.path and store.resolve(v2.ref).manifest == forced.manifest
    assert (forced.path / "data/payload.txt").read_text() == "recomputed"
    assert [a.manifest.version for a in store.artifacts()] == [1, 2]
    v3 = make_art(config={"a": 3})
    assert v3.manifest.version == 3


def test_exception_inside_draft_leaves_nothing(store: ArtifactStore) -> None:
    plan = store.plan(kind="motion", name="x", stage="t", stage_version=1, config={})
    with pytest.raises(RuntimeError), store.draft(plan) as draft:
        draft.file("a.bin").write_bytes(b"123")
        raise RuntimeError("stage failed")
    assert store.artifacts() == []
    assert not (store.root / "motion").exists() or not any((store.root / "motion").iterdir())
    assert not any((store.root / TMP_DIR).iterdir())


_KILLED = """
import sys, time
from gmpctl.core.store import ArtifactStore
st = ArtifactStore(sys.argv[1])
plan = st.plan(kind="motion", name="killed", stage="t", stage_version=1, config={})
with st.draft(plan) as d:
    d.file("big.bin").write_bytes(b"x" * 1000)
    print("writing", flush=True)
    time.sleep(60)
"""


def test_killed_writer_leaves_no_artifact_and_gc_cleans(store: ArtifactStore) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-c", _KILLED, str(store.root)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert store.artifacts() == []
    garbage = store.garbage()
    assert len(garbage) == 1 and garbage[0].parent.name == TMP_DIR


def test_live_draft_is_not_garbage(store: ArtifactStore) -> None:
    plan = store.plan(kind="motion", name="live", stage="t", stage_version=1, config={})
    with store.draft(plan):
        assert store.garbage() == []


_WRITER = """
import sys, time
from gmpctl.core.store import ArtifactStore
root, index, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
st = ArtifactStore(root)
if mode == "distinct":
    plan = st.plan(kind="motion", name="shared", stage="t", stage_version=1, config={"i": index})
else:
    plan = st.plan(kind="prior", name="same", stage="t", stage_version=1, config={"k": 1})
force = mode == "force"
if force:
    plan = st.plan(kind="prior", name="forced", stage="t", stage_version=1, config={"k": 1})
reused = []
for _ in range(3):
    with st.draft(plan, force=force) as draft:
        draft.file("payload.txt").write_text(str(index if mode == "distinct" else 0) * 10_000)
        time.sleep(0.01 * (index % 3))
    reused.append(draft.reused)
print(draft.artifact.manifest.id, draft.artifact.ref, sum(reused))
"""


def _run_writers(root: Path, mode: str, n: int) -> list[str]:
    """The id each writer printed."""
    return [words[0] for words in _run_writers_full(root, mode, n)]


def _run_writers_full(root: Path, mode: str, n: int) -> list[list[str]]:
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WRITER, str(root), str(i), mode],
            stdout=subprocess.PIPE,
            text=True,
        )
        for i in range(n)
    ]
    return [p.communicate(timeout=120)[0].split() for p in procs]


def test_concurrent_writers_do_not_corrupt(store: ArtifactStore) -> None:
    ids = _run_writers(store.root, "distinct", 8)
    same = _run_writers(store.root, "same", 4)
    arts = store.artifacts("motion")
    assert sorted(a.manifest.version for a in arts) == list(range(1, 9))
    assert {a.manifest.id for a in arts} == set(ids)
    assert all(verify_artifact(a) == [] for a in store.artifacts())
    assert len(set(same)) == 1 and len(store.artifacts("prior")) == 1
    assert store.garbage() == []


def test_concurrent_writers_print_refs_that_stay_valid_and_report_reuse(
    store: ArtifactStore,
) -> None:
    forced = _run_writers_full(store.root, "force", 4)
    assert {ref for _, ref, _ in forced} == {"prior:forced@v1"}  # every printed ref resolves
    assert store.resolve("prior:forced@v1").manifest.id == forced[0][0]
    assert all(reused == "0" for *_, reused in forced)  # --force: each computed its own
    plain = _run_writers_full(store.root, "same", 4)
    # 4 writers x 3 drafts of one id: the first commit writes it, every later one finds it
    # and says so (reused); none is a new version
    assert sum(int(r) for *_, r in plain) == 11
    assert {ref for _, ref, _ in plain} == {"prior:same@v1"}


def test_verify_catches_changed_missing_and_extra_files(make_art) -> None:
    art = make_art()
    assert verify_artifact(art) == []
    (art.path / "data/payload.txt").write_text("jello")
    (art.path / "stray.txt").write_text("?")
    problems = verify_artifact(art)
    assert any("sha256 differs" in p for p in problems)
    assert any("stray.txt" in p for p in problems)
    (art.path / "data/payload.txt").unlink()
    assert any("missing" in p for p in verify_artifact(art))


def test_verify_catches_edited_config(make_art) -> None:
    art = make_art()
    path = art.path / "manifest.json"
    raw = json.loads(path.read_text())
    raw["config"]["a"] = 99
    path.write_text(json.dumps(raw))
    reloaded = ArtifactStore(art.path.parents[1]).resolve(str(art.path))
    assert any("id does not match" in p for p in verify_artifact(reloaded))


def test_refs(store: ArtifactStore, make_art) -> None:
    v1 = make_art(config={"a": 1})
    v2 = make_art(config={"a": 2})
    assert store.resolve("motion:clip").manifest.id == v2.manifest.id
    assert store.resolve("motion:clip@latest").manifest.id == v2.manifest.id
    assert store.resolve("motion:clip@v1").manifest.id == v1.manifest.id
    assert store.resolve(v1.manifest.id[:8]).manifest.id == v1.manifest.id
    assert store.resolve(f"motion:{v1.manifest.id[:8]}").manifest.id == v1.manifest.id
    assert store.resolve(str(v1.path)).manifest.id == v1.manifest.id
    assert store.resolve(str(v1.path / "manifest.json")).manifest.id == v1.manifest.id


@pytest.mark.parametrize(
    ("ref", "kind", "message"),
    [
        ("motion:nope", None, "not found"),
        ("motion:clip@v9", None, "no version v9"),
        ("motion:clip@9", None, "must be 'latest' or vN"),
        ("widget:clip", None, "unknown kind"),
        ("motion:clip", "prior", "expected prior"),
        ("", None, "empty"),
    ],
)
def test_bad_refs_are_input_errors(
    store: ArtifactStore, make_art, ref: str, kind: str | None, message: str
) -> None:
    make_art()
    with pytest.raises(InputError, match=message):
        store.resolve(ref, kind)


def test_artifact_file_refuses_escape(make_art) -> None:
    art = make_art()
    assert art.file("data/payload.txt").read_text() == "hello"
    with pytest.raises(InputError):
        art.file("../../etc/passwd")
    with pytest.raises(InputError, match="no file"):
        art.file("data/other.txt")


def test_draft_refuses_escape(store: ArtifactStore) -> None:
    plan = store.plan(kind="motion", name="x", stage="t", stage_version=1, config={})
    with pytest.raises(InputError), store.draft(plan) as draft:
        draft.file("../evil.txt")
    assert not (store.root / TMP_DIR / "evil.txt").exists()


def test_lineage_and_prune(store: ArtifactStore, make_art) -> None:
    motion_v1 = make_art(config={"a": 1})
    motion_v2 = make_art(config={"a": 2})
    prior = make_art(kind="prior", name="p", inputs=[motion_v1])
    tree = lineage(store, prior)
    assert tree["inputs"][0]["id"] == motion_v1.manifest.id
    assert prunable(store) == []  # v1 is old but used by the prior
    make_art(config={"a": 3})
    assert [a.manifest.id for a in prunable(store)] == [motion_v2.manifest.id]


def test_input_change_changes_id(make_art) -> None:
    a = make_art(config={"a": 1})
    b = make_art(config={"a": 2})
    p1 = make_art(kind="prior", name="p", inputs=[a])
    p2 = make_art(kind="prior", name="p", inputs=[b])
    assert p1.manifest.id != p2.manifest.id


def test_broken_manifest_is_listed_not_fatal(store: ArtifactStore, make_art) -> None:
    art = make_art()
    (art.path / "manifest.json").write_text("{broken")
    assert store.artifacts() == []
    assert len(store.broken()) == 1
    with pytest.raises(InputError, match="corrupted manifest"):
        store.resolve(str(art.path))


def test_symlinks_are_refused(store: ArtifactStore, tmp_path: Path) -> None:
    plan = store.plan(kind="motion", name="x", stage="t", stage_version=1, config={})
    (tmp_path / "target").write_text("t")
    with pytest.raises(InputError, match="links"), store.draft(plan) as draft:
        draft.file("link").symlink_to(tmp_path / "target")
    assert store.artifacts() == []


def test_named_or_newest(store: ArtifactStore, make_art) -> None:
    with pytest.raises(InputError, match="no prior artifact; run it first or give a REF"):
        store.named_or_newest(None, "prior", "run it first")
    old = make_art(name="old", kind="prior")
    new = make_art(name="new", kind="prior")
    make_art(name="newer", kind="motion")  # another kind does not count
    assert store.named_or_newest(None, "prior", "x").manifest.id == new.manifest.id
    assert store.named_or_newest("prior:old", "prior", "x").manifest.id == old.manifest.id


def test_reading_a_changed_file_is_refused_naming_artifact_and_file(
    store: ArtifactStore, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gmpctl.core.provenance import NO_VERIFY_ENV, current_provenance

    art = make_artifact(store, content="weights")
    assert art.file("data/payload.txt").read_text() == "weights"
    (art.path / "data/payload.txt").write_text("weightz")  # same size, other bytes
    with pytest.raises(InputError, match=r"data/payload.txt: sha256 differs"):
        art.file("data/payload.txt")
    (art.path / "data/payload.txt").write_text("w")
    with pytest.raises(InputError, match=r"1 bytes, its manifest says 7"):
        art.file("data/payload.txt")
    (art.path / "data/payload.txt").unlink()
    with pytest.raises(InputError, match=r"data/payload.txt: missing"):
        art.file("data/payload.txt")
    assert current_provenance().inputs_verified is True
    monkeypatch.setenv(NO_VERIFY_ENV, "1")  # gmpctl --no-verify
    assert art.file("data/payload.txt") == art.path / "data/payload.txt"
    assert current_provenance().inputs_verified is False
