"""``gmpctl eval``: JSON contract, human table, reuse, documented definitions, bad input."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gmpctl.core.motion import Motion
from gmpctl.core.store import ArtifactStore
from helpers import gmpctl as run_gmpctl
from helpers import one_json, write_clips

FPS = 50.0


def gmpctl(*args: str, store: Path) -> subprocess.CompletedProcess[str]:
    return run_gmpctl(*args, store=store, env={"COLUMNS": "160"}, timeout=120)


def walk(frames: int, seed: int, profile: str = "test_bot") -> Motion:
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * (1.0 + 0.05 * seed) * t + rng.uniform(0, 6)
    base = np.column_stack([t, np.zeros(frames), np.full(frames, 0.8)])
    swing = 0.1 * np.sin(phase[:, None] + np.array([0.0, 1.0, 2.0]))
    local = np.stack([swing, np.full((frames, 3), 0.1), np.full((frames, 3), -0.4)], axis=2)
    return Motion(
        fps=FPS,
        joint_names=("hip", "knee", "elbow"),
        keypoint_names=("head", "hand", "foot"),
        foot_names=("foot",),
        base_pos=base,
        base_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        joint_pos=0.4 * np.sin(phase[:, None] + np.array([0.0, 0.8, 2.0])),
        base_lin_vel=np.tile([1.0, 0.0, 0.0], (frames, 1)),
        base_ang_vel=np.zeros((frames, 3)),
        keypoint_pos=base[:, None, :] + local,
        foot_contact=np.zeros((frames, 1), dtype=bool),
        metadata={"profile": profile},
    )


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """motion:g1 (3 clips), motion:other (another robot), motion:blip (one frame)."""
    store = ArtifactStore(tmp_path_factory.mktemp("cli") / "store")
    write_clips(store, "g1", {f"walk{s}": walk(400, s) for s in (1, 2, 3)})
    write_clips(store, "other", {"walk1": walk(400, 1, profile="other_bot")})
    write_clips(store, "blip", {"blip": walk(1, 4)})
    return store.root


def test_json_is_one_object_with_figures_and_files(root: Path) -> None:
    res = gmpctl("eval", "motion:g1", "--reference", "motion:g1", "--json", store=root)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["ok"] is True and body["ref"].startswith("eval:g1@v")
    assert body["evaluated"] == "motion:g1@v1" and body["reference"] == "motion:g1@v1"
    figs = body["figures"]
    assert figs["JFID"] == pytest.approx(0.0, abs=1e-8)
    assert figs["KFID"] == pytest.approx(0.0, abs=1e-8)
    assert figs["JDTW"] == 0.0 and figs["KDTW"] == 0.0
    assert figs["MELV"] is None and "not applicable" in figs["MELV_note"]
    assert Path(body["plot"]).read_bytes()[:4] == b"\x89PNG"
    assert json.loads(Path(body["report"]).read_text())["figures"] == figs
    assert body["evaluated_clips"] == ["walk1", "walk2", "walk3"]


def test_rerun_is_reused_and_human_output_is_a_table(root: Path) -> None:
    args = ("eval", "motion:g1", "-r", "motion:g1", "--clip", "walk2", "--holdout")
    first = one_json(gmpctl(*args, "--metrics", "fid,dtw", "--json", store=root).stdout)
    again = one_json(gmpctl(*args, "--metrics", "dtw,fid", "--json", store=root).stdout)
    assert first["reused"] is False and again["reused"] is True and again["id"] == first["id"]
    assert first["evaluated_clips"] == ["walk2"]
    assert first["reference_clips"] == ["walk1", "walk3"]
    assert "MELV" not in first["figures"]
    human = gmpctl(*args, "--metrics", "fid,dtw", store=root)
    assert human.returncode == 0, human.stderr
    for needle in ("JFID", "KDTW_per_frame", "reused", "distributions.png"):
        assert needle in human.stdout
    forced = one_json(gmpctl(*args, "--metrics", "fid,dtw", "--force", "--json", store=root).stdout)
    assert forced["reused"] is False


def test_help_documents_the_definitions(root: Path) -> None:
    res = gmpctl("eval", "--help", store=root)
    assert res.returncode == 0
    text = " ".join(res.stdout.split())
    for needle in (
        "Tr(S_e + S_r - 2 (S_e S_r)^(1/2))",
        "12 s segments",
        "every 1 s",
        "closest to the mean command",
        "minimum DTW over all windows",
        "mean over segments",
        "w * exp(-4 ||v_xy - c_xy||^2)",
        "rewards.task.lin_vel_tracking.weight",
        "not applicable",
        "--holdout",
        "--reference-clip",
        "--exclude-reference-clip",
    ):
        assert needle in text, needle


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("eval", "motion:g1"), "--reference"),
        (("eval", "motion:other", "-r", "motion:g1"), "mismatched robot profiles"),
        (("eval", "motion:blip", "-r", "motion:g1"), "frame"),
        (("eval", "motion:g1", "-r", "motion:g1", "--metrics", "fid,speed"), "--metrics"),
        (("eval", "motion:g1", "-r", "motion:g1", "--clip", "jog"), "--clip 'jog'"),
        (("eval", "motion:g1", "-r", "motion:g1", "--device", "tpu"), "--device"),
        (("eval", "motion:nope", "-r", "motion:g1"), "not found"),
    ],
)
def test_bad_input_exits_2_with_one_line(root: Path, args: tuple[str, ...], needle: str) -> None:
    res = gmpctl(*args, store=root)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert res.stdout == ""


def test_config_file_sets_the_flags_and_flags_win(root: Path, tmp_path: Path) -> None:
    """--config holds eval's settings; a flag given on the command line overrides it."""
    cfg = tmp_path / "eval.toml"
    cfg.write_text('metrics = "fid"\nreference = "motion:g1"\nclip = ["walk1"]\n')
    res = gmpctl("eval", "motion:g1", "--config", str(cfg), "--json", store=root)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["evaluated_clips"] == ["walk1"] and body["reference"] == "motion:g1@v1"
    assert set(body["figures"]) == {"JFID", "KFID"}
    res = gmpctl("eval", "motion:g1", "--config", str(cfg), "--clip", "walk2", "--json", store=root)
    assert res.returncode == 0, res.stderr
    assert one_json(res.stdout)["evaluated_clips"] == ["walk2"]


def test_config_file_with_an_unknown_field_exits_2(root: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "eval.toml"
    cfg.write_text("segment_secs = 3.0\n")
    res = gmpctl("eval", "motion:g1", "-r", "motion:g1", "--config", str(cfg), store=root)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "segment_secs" in lines[0] and str(cfg) in lines[0], res.stderr


def test_artifact_without_motion_exits_2_with_json_error(root: Path) -> None:
    made = one_json(gmpctl("eval", "motion:g1", "-r", "motion:g1", "--json", store=root).stdout)
    res = gmpctl("eval", made["ref"], "-r", "motion:g1", "--json", store=root)
    assert res.returncode == 2
    body = one_json(res.stdout)
    assert body["ok"] is False and body["exit_code"] == 2 and "no motion" in body["error"]
    res = gmpctl("eval", "motion:g1", "-r", made["ref"], store=root)
    assert res.returncode == 2 and "holds no motion" in res.stderr


# --------------------------------------------------------------- several REFs: side by side

FIGURES = ["JFID", "KFID", "JDTW", "KDTW", "JDTW_per_frame", "KDTW_per_frame", "MELV"]


@pytest.fixture(scope="module")
def compare_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """motion:ref (walk1-3) and three candidates: motion:same (walk1-3, figures ~0),
    motion:near (walk2-4), motion:far (walk8-9); motion:other (another robot)."""
    store = ArtifactStore(tmp_path_factory.mktemp("compare") / "store")
    write_clips(store, "ref", {f"walk{s}": walk(400, s) for s in (1, 2, 3)})
    write_clips(store, "same", {f"walk{s}": walk(400, s) for s in (1, 2, 3)})
    write_clips(store, "near", {f"walk{s}": walk(400, s) for s in (2, 3, 4)})
    write_clips(store, "far", {f"walk{s}": walk(400, s) for s in (8, 9)})
    write_clips(store, "other", {"walk1": walk(400, 1, profile="other_bot")})
    return store.root


def _without_reused(payload: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in payload.items() if k != "reused"}


def test_several_refs_give_one_object_with_a_row_per_ref(compare_root: Path) -> None:
    refs = ("motion:far", "motion:same", "motion:near")
    res = gmpctl("eval", *refs, "-r", "motion:ref", "--json", store=compare_root)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert set(body) == {"ok", "results", "table"} and body["ok"] is True
    results, table = body["results"], body["table"]
    canonical = [f"{r}@v1" for r in refs]
    assert [r["evaluated"] for r in results] == canonical
    assert all(r["reused"] is False and r["reference"] == "motion:ref@v1" for r in results)
    assert table["columns"] == FIGURES
    assert [row["ref"] for row in table["rows"]] == canonical
    singles = [
        one_json(gmpctl("eval", r, "-r", "motion:ref", "--json", store=compare_root).stdout)
        for r in refs
    ]
    for row, result, single in zip(table["rows"], results, singles, strict=True):
        assert single["reused"] is True
        assert _without_reused(result) == _without_reused(single)
        assert row["eval"] == single["ref"]
        assert {k: row[k] for k in FIGURES} == {k: single["figures"][k] for k in FIGURES}
    jfid = {row["ref"]: row["JFID"] for row in table["rows"]}
    assert jfid["motion:same@v1"] == pytest.approx(0.0, abs=1e-8)
    assert 0.0 < jfid["motion:near@v1"] < jfid["motion:far@v1"]
    lowest = min(singles, key=lambda s: s["figures"]["JFID"])["evaluated"]
    assert table["best"]["JFID"] == lowest == "motion:same@v1"
    assert table["best"]["KDTW"] == "motion:same@v1"
    assert table["best"]["MELV"] is None  # mocap has no command: MELV is null everywhere
    assert all(row["MELV"] is None for row in table["rows"])


def _cells(stdout: str, ref: str) -> list[str]:
    """The cells of the table row of ``ref`` in the human output."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("│") and ref in ln)
    return [cell.strip() for cell in line.strip("│").split("│")]


def test_several_refs_human_table_marks_the_best_row(compare_root: Path) -> None:
    res = gmpctl("eval", "motion:far", "motion:near", "-r", "motion:ref", store=compare_root)
    assert res.returncode == 0, res.stderr
    header = next(ln for ln in res.stdout.splitlines() if ln.startswith("┃"))
    assert [c.strip() for c in header.strip("┃").split("┃")] == ["ref", *FIGURES]
    far, near = _cells(res.stdout, "motion:far@v1"), _cells(res.stdout, "motion:near@v1")
    assert far[0] == "motion:far@v1" and near[0] == "motion:near@v1"
    # near is closer to the reference than far in every distance; MELV is n/a in both
    assert all(cell.endswith("*") for cell in near[1:-1]), near
    assert not any(cell.endswith("*") for cell in far), far
    assert near[-1] == far[-1] == "n/a"
    body = one_json(
        gmpctl(
            "eval", "motion:far", "motion:near", "-r", "motion:ref", "--json", store=compare_root
        ).stdout
    )
    assert body["table"]["best"]["JFID"] == "motion:near@v1"
    near_jfid = body["table"]["rows"][1]["JFID"]
    assert near[1] == f"{near_jfid:.4g} *"
    for needle in ("best of the column", "eval:far@v", "eval:near@v", "not applicable"):
        assert needle in res.stdout, needle


def _one_line_error(res: subprocess.CompletedProcess[str]) -> str:
    assert res.returncode == 2, res.stderr
    assert res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.stderr
    return lines[0]


def _eval_names(root: Path) -> set[str]:
    return {a.manifest.name for a in ArtifactStore(root).artifacts("eval")}


def test_name_with_several_refs_exits_2(compare_root: Path) -> None:
    args = ("eval", "motion:far", "motion:near", "-r", "motion:ref", "--name", "mine")
    line = _one_line_error(gmpctl(*args, store=compare_root))
    assert "--name" in line
    res = gmpctl(*args, "--json", store=compare_root)
    assert res.returncode == 2
    body = one_json(res.stdout)
    assert body["ok"] is False and body["exit_code"] == 2 and "--name" in body["error"]
    assert "mine" not in _eval_names(compare_root)


@pytest.mark.parametrize(
    "refs",
    [("motion:near", "motion:near"), ("motion:far", "motion:near", "motion:near@v1")],
)
def test_duplicate_ref_exits_2(compare_root: Path, refs: tuple[str, ...]) -> None:
    line = _one_line_error(gmpctl("eval", *refs, "-r", "motion:ref", store=compare_root))
    assert f"REF {refs[-1]!r}" in line and "once" in line, line


def test_bad_ref_among_several_is_named(compare_root: Path) -> None:
    args = ("eval", "motion:near", "motion:other", "-r", "motion:ref")
    line = _one_line_error(gmpctl(*args, store=compare_root))
    assert "REF 'motion:other'" in line and "mismatched robot profiles" in line, line
    res = gmpctl(*args, "--json", store=compare_root)
    body = one_json(res.stdout)
    assert res.returncode == 2 and body["ok"] is False and "REF 'motion:other'" in body["error"]
    line = _one_line_error(gmpctl("eval", "motion:near", "motion:nope", store=compare_root))
    assert "motion:nope" in line and "not found" in line


def test_comparison_table_best_is_lowest_distance_and_highest_melv() -> None:
    from gmpctl.cli.eval_cmd import comparison_table

    def result(ref: str, **figures: float | None) -> dict[str, object]:
        return {"ref": f"eval:{ref}@v1", "evaluated": f"rollout:{ref}@v1", "figures": figures}

    table = comparison_table(
        [
            result("a", JFID=0.5, JDTW=2.0, MELV=1.0),
            result("b", JFID=0.2, JDTW=float("nan"), MELV=2.5),
            result("c", JFID=0.2, JDTW=3.0, MELV=None),
        ]
    )
    assert table["columns"] == ["JFID", "JDTW", "MELV"]
    assert [row["ref"] for row in table["rows"]] == ["rollout:a@v1", "rollout:b@v1", "rollout:c@v1"]
    assert table["rows"][1] == {
        "ref": "rollout:b@v1",
        "eval": "eval:b@v1",
        "JFID": 0.2,
        "JDTW": None,
        "MELV": 2.5,
    }
    # JFID tie: the first row in REF order; NaN is no value; MELV: the highest
    assert table["best"] == {"JFID": "rollout:b@v1", "JDTW": "rollout:a@v1", "MELV": "rollout:b@v1"}
    none = comparison_table([result("a", MELV=None), result("b", MELV=None)])
    assert none["best"] == {"MELV": None}


def test_help_says_several_refs_give_a_side_by_side_table(root: Path) -> None:
    res = gmpctl("eval", "--help", store=root)
    assert res.returncode == 0
    text = " ".join(res.stdout.split())
    assert "[REF]..." in text
    assert "Several REFs give a side-by-side table" in text
    assert "--name takes one REF only" in text
