"""Run folders: TensorBoard event files travel into the artifact, nothing else does."""

from __future__ import annotations

from pathlib import Path

from gmpctl.core.runs import TENSORBOARD_DIR, copy_tensorboard


def test_only_event_files_are_copied_with_their_sub_folders(tmp_path: Path) -> None:
    board = tmp_path / "run" / TENSORBOARD_DIR
    (board / "sub").mkdir(parents=True)
    (board / "events.out.tfevents.1.a").write_bytes(b"x")
    (board / "sub" / "events.out.tfevents.2.b").write_bytes(b"yy")
    (board / "model_3.pt").write_bytes(b"zzz")  # amp-rsl-rl saves these next to its logs
    dest = tmp_path / "draft"

    def file(rel: str) -> Path:
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        return dest / rel

    assert copy_tensorboard(tmp_path / "run", file) == 2
    assert (dest / TENSORBOARD_DIR / "sub" / "events.out.tfevents.2.b").read_bytes() == b"yy"
    assert not (dest / TENSORBOARD_DIR / "model_3.pt").exists()
    assert copy_tensorboard(tmp_path / "missing", file) == 0
