"""``gmpctl fit-command``, and ``gmpctl play`` / ``gmpctl eval`` of a command artifact."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import gmpctl, one_json

MOCAP = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from gmpctl.core.store import ArtifactStore
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    root = tmp_path_factory.mktemp("cli_command") / "store"
    clip = str(MOCAP / "cmu_daz_07_03.bvh")
    run_retarget([clip], RetargetConfig(), ArtifactStore(root), workers=2)
    res = gmpctl("fit-prior", "--epochs", "1", "--json", store=root)
    assert res.returncode == 0, res.stderr
    return root


@pytest.fixture(scope="module")
def command_ref(store: Path) -> str:
    args = ("fit-command", "--method", "backprop", "--iterations", "2", "--json")
    res = gmpctl(*args, store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["ok"] and body["method"] == "backprop" and body["iterations"] == 2
    assert body["ref"].startswith("command:unitree_g1") and body["reused"] is False
    assert set(body["tracking"]) >= {"vx=1,vy=0,yaw=0", "vx=1,vy=0,yaw=0.3"}
    assert body["naturalness"]["JFID_prior"] > 0
    again = one_json(gmpctl(*args, store=store).stdout)
    assert again["reused"] is True and again["ref"] == body["ref"]
    return str(body["ref"])


def test_bad_input_is_a_one_line_error(store: Path, tmp_path: Path) -> None:
    res = gmpctl("fit-command", "--method", "sgd", "--json", store=store)
    assert res.returncode == 2 and "--method" in one_json(res.stdout)["error"]
    res = gmpctl("fit-command", "--json", store=tmp_path / "empty")
    assert res.returncode == 2 and "no prior artifact" in one_json(res.stdout)["error"]
    res = gmpctl("fit-command", "motion:unitree_g1", "--json", store=store)
    assert res.returncode == 2 and "expected prior" in one_json(res.stdout)["error"]
    assert "Traceback" not in res.stderr


def test_play_follows_a_command_and_a_schedule(
    store: Path, command_ref: str, tmp_path: Path
) -> None:
    from gmpctl.core.motionlog import read_motion

    out = tmp_path / "cmd.mcap"
    res = gmpctl(
        "play",
        command_ref,
        "--command",
        "1.0,0,0",
        "--seconds",
        "2",
        "--mcap",
        str(out),
        "--json",
        store=store,
    )
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["frames"] == 100 and body["achieved_velocity"]["command_vx_mean"] == 1.0
    motion = read_motion(out)
    assert motion.command is not None and (motion.command[:, 0] == 1.0).all()
    sched = tmp_path / "sched.mcap"
    res = gmpctl(
        "play",
        command_ref,
        "--schedule",
        "0:0,0,0; 1:1,0,0.3",
        "--seconds",
        "2",
        "--mcap",
        str(sched),
        "--json",
        store=store,
    )
    assert res.returncode == 0, res.stderr
    cmd = read_motion(sched).command
    assert cmd is not None and cmd[0].tolist() == [0, 0, 0] and cmd[-1, 2] == pytest.approx(0.3)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--command", "fast"), "--command"),
        (("--schedule", "3:1,0,0"), "first at time 0"),
        (("--schedule", "0:0; 5:1", "--seconds", "4"), "--seconds"),
        (("--command", "1", "--schedule", "0:1"), "not both"),
    ],
)
def test_play_bad_commands_exit_2(
    store: Path, command_ref: str, tmp_path: Path, args: tuple[str, ...], match: str
) -> None:
    res = gmpctl(
        "play", command_ref, *args, "--mcap", str(tmp_path / "x.mcap"), "--json", store=store
    )
    assert res.returncode == 2 and match in one_json(res.stdout)["error"]
    assert not (tmp_path / "x.mcap").exists()


def test_command_option_needs_a_command_artifact(store: Path, tmp_path: Path) -> None:
    res = gmpctl(
        "play",
        "motion:unitree_g1",
        "--command",
        "1",
        "--mcap",
        str(tmp_path / "m.mcap"),
        "--json",
        store=store,
    )
    assert (
        res.returncode == 2 and "need a command or policy artifact" in one_json(res.stdout)["error"]
    )


def test_eval_runs_the_paper_protocol_on_generated_motion(store: Path, command_ref: str) -> None:
    res = gmpctl("eval", command_ref, "--metrics", "fid,melv", "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    metrics = body["figures"]
    assert metrics["JFID"] > 0 and metrics["KFID"] > 0
    assert metrics["MELV"] is not None


def test_config_file_sits_between_the_preset_and_the_flags(store: Path, tmp_path: Path) -> None:
    from gmpctl.core.store import ArtifactStore

    cfg = tmp_path / "command.toml"
    cfg.write_text(
        "[backprop]\niterations = 50\nnum_envs = 16\nhorizon = 8\n\n"
        "[tracking]\nrollouts = 2\nseconds = 2.0\nsettle_s = 0.5\nnaturalness_rollouts = 2\n"
    )
    args = ("fit-command", "--config", str(cfg), "--iterations", "2", "--json")
    res = gmpctl(*args, store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["iterations"] == 2  # the flag over the file
    recorded = ArtifactStore(store).resolve(body["ref"]).manifest.config
    assert recorded["backprop"]["num_envs"] == 16 and recorded["tracking"]["rollouts"] == 2
    assert recorded["reward"]["w_lin"] == 1.0  # the preset where the file says nothing
    cfg.write_text("[reward]\nw_lin = -1e999\n")
    bad = gmpctl("fit-command", "--config", str(cfg), "--json", store=store)
    assert bad.returncode == 2 and "reward.w_lin" in one_json(bad.stdout)["error"]
