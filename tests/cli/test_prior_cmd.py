"""``gmpctl fit-prior``, and ``gmpctl play`` / ``gmpctl eval`` of a prior artifact."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import gmpctl, one_json

MOCAP = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from gmpctl.core.store import ArtifactStore
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    root = tmp_path_factory.mktemp("cli_prior") / "store"
    clip = str(MOCAP / "100style_Neutral_TR1_first1200.bvh")
    run_retarget([clip], RetargetConfig(), ArtifactStore(root), workers=2)
    return root


@pytest.fixture(scope="module")
def prior_ref(store: Path) -> str:
    res = gmpctl("fit-prior", "--epochs", "1", "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["ok"] and body["preset"] == "quick" and body["epochs"] == 1
    assert body["reused"] is False and body["ref"].startswith("prior:unitree_g1")
    gen = body["generation"]
    assert gen["rollouts"] == 64 and gen["frames"] == 1000
    assert gen["naturalness"]["JFID_holdout_real"] is None  # nothing held aside
    return str(body["ref"])


def test_rerun_is_reused(store: Path, prior_ref: str) -> None:
    body = one_json(gmpctl("fit-prior", "--epochs", "1", "--json", store=store).stdout)
    assert body["reused"] is True and body["ref"] == prior_ref


def test_bad_input_is_a_one_line_error(store: Path, tmp_path: Path) -> None:
    res = gmpctl("fit-prior", "--preset", "huge", "--json", store=store)
    assert res.returncode == 2 and "--preset" in one_json(res.stdout)["error"]
    res = gmpctl("fit-prior", "--json", store=tmp_path / "empty")
    assert res.returncode == 2 and "no motion artifact" in one_json(res.stdout)["error"]
    res = gmpctl("fit-prior", "--holdout", "*", "--json", store=store)
    assert res.returncode == 2 and "every clip" in one_json(res.stdout)["error"]


def test_play_generates_frames_from_a_prior(store: Path, prior_ref: str, tmp_path: Path) -> None:
    out = tmp_path / "gen.mcap"
    res = gmpctl("play", prior_ref, "--frames", "60", "--mcap", str(out), "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["frames"] == 60 and out.is_file()


def test_eval_scores_generated_motion(store: Path, prior_ref: str) -> None:
    res = gmpctl("eval", prior_ref, "--metrics", "fid", "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["figures"]["JFID"] > 0
    assert body["reference"].startswith("motion:unitree_g1")


def test_config_file_sits_between_the_preset_and_the_flags(store: Path, tmp_path: Path) -> None:
    from gmpctl.core.store import ArtifactStore

    cfg = tmp_path / "prior.toml"
    cfg.write_text(
        "[train]\nepochs = 5\nbatch_size = 64\n\n[figures]\nrollouts = 4\nframes = 120\n"
    )
    res = gmpctl("fit-prior", "--config", str(cfg), "--epochs", "1", "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["epochs"] == 1 and body["generation"]["rollouts"] == 4  # flag > file > preset
    recorded = ArtifactStore(store).resolve(body["ref"]).manifest.config
    assert recorded["train"]["batch_size"] == 64 and recorded["train"]["lr_start"] == 1e-3
    cfg.write_text("[train]\nepoch = 5\n")
    bad = gmpctl("fit-prior", "--config", str(cfg), "--json", store=store)
    assert bad.returncode == 2 and "train.epoch" in one_json(bad.stdout)["error"]
