"""The CLI contract: --json purity, exit codes, one-line errors, fast --help."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gmpctl import __version__
from helpers import gmpctl, one_json


def test_help_lists_every_command_and_imports_nothing_heavy() -> None:
    res = gmpctl("--help")
    assert res.returncode == 0
    for cmd in (
        "retarget",
        "fit-prior",
        "fit-command",
        "train",
        "eval",
        "play",
        "artifacts",
        "profiles",
    ):
        assert cmd in res.stdout
    code = (
        "import sys; from gmpctl.cli.app import app;"
        "heavy = {'torch', 'mujoco', 'pinocchio', 'scipy'} & set(sys.modules); print(sorted(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_version() -> None:
    res = gmpctl("--version")
    assert res.returncode == 0 and __version__ in res.stdout


def test_artifacts_subcommands_exist() -> None:
    res = gmpctl("artifacts", "--help")
    for sub in ("ls", "show", "lineage", "verify", "gc", "export", "import"):
        assert sub in res.stdout


def test_artifacts_ls_on_a_missing_folder_or_a_file_exits_2(tmp_path: Path) -> None:
    for store, message in ((tmp_path / "nowhere", "no such store"), (tmp_path / "f", "a file")):
        if message == "a file":
            store.write_text("x")
        res = gmpctl("artifacts", "ls", store=store)
        assert res.returncode == 2 and message in res.stderr
        assert res.stderr.count("\n") == 1


def test_artifacts_ls_json_on_empty_store(tmp_path: Path) -> None:
    res = gmpctl("artifacts", "ls", "--json", store=tmp_path)
    assert res.returncode == 0
    assert one_json(res.stdout) == {
        "ok": True,
        "store": str(tmp_path),
        "artifacts": [],
        "broken": [],
    }


def _store_with_artifact(tmp_path: Path) -> tuple[Path, str]:
    from gmpctl.core.store import ArtifactStore

    st = ArtifactStore(tmp_path / "store")
    plan = st.plan(kind="motion", name="clip", stage="t", stage_version=1, config={"x": 1})
    with st.draft(plan) as draft:
        draft.file("a.txt").write_text("a")
    assert draft.artifact is not None
    return st.root, draft.artifact.manifest.id


def test_show_lineage_verify_gc_json(tmp_path: Path) -> None:
    root, art_id = _store_with_artifact(tmp_path)
    shown = one_json(gmpctl("artifacts", "show", "motion:clip", "--json", store=root).stdout)
    assert shown["manifest"]["id"] == art_id
    tree = one_json(gmpctl("artifacts", "lineage", art_id[:10], "--json", store=root).stdout)
    assert tree["lineage"]["id"] == art_id
    ok = gmpctl("artifacts", "verify", "--json", store=root)
    assert ok.returncode == 0 and one_json(ok.stdout)["ok"] is True
    folder = next((root / "motion").iterdir())
    (folder / "a.txt").write_text("tampered")
    bad = gmpctl("artifacts", "verify", "--json", store=root)
    assert bad.returncode == 2
    assert "a.txt" in json.dumps(one_json(bad.stdout)["problems"])
    gc = gmpctl("artifacts", "gc", "--json", store=root)
    assert gc.returncode == 0 and one_json(gc.stdout)["removed"] == []


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("artifacts", "show", "motion:nope"), "not found"),
        (("artifacts", "show", "gadget:nope"), "unknown kind"),
        (("artifacts", "ls", "--kind", "gadget"), "--kind"),
        (("profiles", "show", "no_such_robot"), "no_such_robot"),
        (("train", "--device", "tpu"), "--device"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, args: tuple[str, ...], needle: str
) -> None:
    res = gmpctl(*args, store=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_bad_input_with_json_gives_error_object(tmp_path: Path) -> None:
    res = gmpctl("artifacts", "show", "motion:nope", "--json", store=tmp_path)
    assert res.returncode == 2
    body = one_json(res.stdout)
    assert body["ok"] is False and body["exit_code"] == 2


def test_corrupted_manifest_exits_2(tmp_path: Path) -> None:
    root, _ = _store_with_artifact(tmp_path)
    folder = next((root / "motion").iterdir())
    (folder / "manifest.json").write_text("{oops")
    res = gmpctl("artifacts", "show", str(folder), store=root)
    assert res.returncode == 2
    assert "corrupted manifest" in res.stderr and "Traceback" not in res.stderr


def test_unknown_option_is_usage_error(tmp_path: Path) -> None:
    res = gmpctl("artifacts", "ls", "--bogus", store=tmp_path)
    assert res.returncode == 2 and res.stdout == ""


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("train", "--num-envs", "0"), "--num-envs"),
        (("retarget", "--workers", "-1"), "--workers"),
        (("train", "--max-iterations", "0"), "--max-iterations"),
        (("retarget", "x.bvh", "--alpha", "abc"), "--alpha"),
        (("artifacts", "ls", "--bogus"), "--bogus"),
        (("no-such-command",), "no-such-command"),
        (("--progress", "loud", "artifacts", "ls"), "--progress"),
    ],
)
def test_usage_errors_give_one_line_and_with_json_one_object(
    tmp_path: Path, args: tuple[str, ...], needle: str
) -> None:
    plain = gmpctl(*args, store=tmp_path)
    assert plain.returncode == 2 and plain.stdout == ""
    lines = plain.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("error: "), lines
    res = gmpctl(*args, "--json", store=tmp_path)
    assert res.returncode == 2
    body = one_json(res.stdout)
    assert body["ok"] is False and body["exit_code"] == 2 and needle in body["error"]


def test_a_group_without_a_command_prints_its_help() -> None:
    res = gmpctl("artifacts")
    assert res.returncode == 2 and "gmpctl artifacts [OPTIONS] COMMAND" in res.stdout + res.stderr


BVH = Path(__file__).resolve().parents[2] / "data" / "mocap" / "cmu_daz_07_03.bvh"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--alpha", "inf"), "solver.alpha"),
        (("--gamma", "nan"), "solver.gamma"),
        (("--beta", "1e308"), "beta"),
        (("--name", "../evil"), "--name"),
        (("--config", "."), "a directory"),
    ],
)
def test_out_of_range_retarget_settings_exit_2_before_any_work(
    tmp_path: Path, args: tuple[str, ...], needle: str
) -> None:
    store = tmp_path / "store"
    res = gmpctl("retarget", str(BVH), *args, "--json", store=store, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines
    assert one_json(res.stdout)["exit_code"] == 2
    assert not (store / ".tmp").exists()  # refused before a draft was opened


def test_a_config_asking_for_absurd_rates_exits_2(tmp_path: Path) -> None:
    config = tmp_path / "c.toml"
    config.write_text("[preprocess]\nfps = 1e9\n")
    res = gmpctl("retarget", str(BVH), "--config", str(config), store=tmp_path / "s")
    assert res.returncode == 2 and "preprocess.fps" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_play_and_eval_refuse_non_finite_durations(tmp_path: Path) -> None:
    for args in (
        ("play", "motion:x", "--seconds", "inf", "--mcap", "x.mcap"),
        ("eval", "motion:x", "--segment-seconds", "nan"),
    ):
        res = gmpctl(*args, store=tmp_path)
        assert res.returncode == 2 and res.stderr.startswith("error: ") and res.stdout == ""


def test_the_users_environment_is_named_plainly() -> None:
    import errno

    from gmpctl.cli.app import _environment_error

    full = _environment_error(OSError(errno.ENOSPC, "No space left on device"))
    assert full is not None and "disk full" in full and "nothing was committed" in full
    denied = _environment_error(PermissionError(errno.EACCES, "denied", "/srv/store/motion"))
    assert denied is not None and "/srv/store/motion" in denied and "permission denied" in denied
    assert _environment_error(ValueError("x")) is None


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux's /sys")
def test_a_store_that_cannot_be_written_is_exit_1_with_its_path() -> None:
    res = gmpctl("retarget", str(BVH), "--store", "/sys/gmpctl-store")
    assert res.returncode == 1, res.stderr
    assert "/sys/gmpctl-store" in res.stderr and "internal error" not in res.stderr
