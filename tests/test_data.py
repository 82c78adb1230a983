"""The shipped motion capture: every BVH file is listed in its folder's SHA256SUMS with the
right hash, every listed file exists, and every folder says where its files come from."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "data" / "mocap"


@pytest.mark.parametrize("folder", [DATA, DATA / "more"], ids=["mocap", "more"])
def test_checksums_cover_every_file(folder: Path) -> None:
    listed = {}
    for line in (folder / "SHA256SUMS").read_text().splitlines():
        digest, name = line.split(maxsplit=1)
        listed[name.strip()] = digest
    files = {p.name for p in folder.glob("*.bvh")}
    assert files and set(listed) == files
    for name, digest in listed.items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
    source = (folder / "SOURCE.txt").read_text()
    assert "mocap.cs.cmu.edu" in source
