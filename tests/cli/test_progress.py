"""Progress on stderr: plain lines for logs and CI, nothing by default off a terminal."""

from __future__ import annotations

import pytest

from gmpctl.cli.output import Output
from gmpctl.cli.progress import PROGRESS_ENV, mode, progress


def _describe(record: dict[str, float]) -> str:
    return f"loss {record['loss']:.2f}"


def test_plain_mode_writes_one_flushed_line_per_update(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(PROGRESS_ENV, "plain")
    out = Output(as_json=True)  # progress never touches stdout, even with --json
    with progress(out, "fit-prior", 10, _describe, offset=1) as update:
        update(2, {"loss": 0.5})
        update(4, {"loss": 0.25})
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("fit-prior 3/10 ") and lines[0].endswith("loss 0.50")
    assert lines[1].startswith("fit-prior 5/10 ") and lines[1].endswith("loss 0.25")


@pytest.mark.parametrize("chosen", ["auto", "off", "nonsense"])
def test_off_a_terminal_auto_and_off_give_no_callback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], chosen: str
) -> None:
    monkeypatch.setenv(PROGRESS_ENV, chosen)
    out = Output(as_json=False)  # pytest's stderr is not a terminal
    assert mode(out) == "off"
    with progress(out, "train", 3, _describe) as update:
        assert update is None
    assert capsys.readouterr().err == ""
