"""Checkpoints are read tensor-only: a crafted file cannot run code and is an InputError."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gmpctl.core.checkpoint import load_checkpoint, resume_runner
from gmpctl.core.errors import InputError
from helpers import Payload


def test_a_planted_payload_does_not_run(tmp_path: Path) -> None:
    marker = tmp_path / "ran.txt"
    path = tmp_path / "checkpoint.pt"
    torch.save({"actor_state_dict": {}, "infos": Payload(marker)}, path)
    with pytest.raises(InputError, match=r"checkpoint\.pt: not a tensor-only checkpoint"):
        load_checkpoint(path)
    with pytest.raises(InputError, match="not a tensor-only checkpoint"):
        resume_runner(object(), path, "cpu")
    assert not marker.exists()


def test_plain_state_dicts_load_and_other_files_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "ok.pt"
    torch.save({"w": torch.ones(2), "infos": {"history": [{"a": 1.0}]}}, path)
    assert load_checkpoint(path)["w"].tolist() == [1.0, 1.0]
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(InputError, match=r"junk\.pt"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save([torch.ones(1)], tmp_path / "list.pt")
    with pytest.raises(InputError, match="expected a dict"):
        load_checkpoint(tmp_path / "list.pt")
    with pytest.raises(InputError, match="cannot read"):
        load_checkpoint(tmp_path / "missing.pt")
