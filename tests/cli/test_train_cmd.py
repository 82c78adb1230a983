"""``gmpctl train``: a tiny run end to end, bad input, and data-parallel training (gloo)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gmpctl.core.store import Artifact, ArtifactStore
from helpers import gmpctl, one_json

TINY = ("--max-iterations", "2", "--num-envs", "8", "--threads", "1")


@pytest.fixture(scope="module")
def store(command_store: tuple[ArtifactStore, Artifact]) -> Path:
    return command_store[0].root


def test_train_writes_a_policy_artifact(store: Path) -> None:
    res = gmpctl("train", *TINY, "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["ok"] and body["guidance"] == "gmp" and body["iterations"] == 2
    art = ArtifactStore(store).resolve(body["ref"], "policy")
    files = {f.path for f in art.manifest.files}
    assert {"model.pt", "policy.pt", "policy.onnx", "policy.json"} <= files
    assert art.manifest.inputs[0].kind == "command"
    meta = json.loads(art.file("policy.json").read_text())
    assert meta["reference_command_artifact"] == art.manifest.inputs[0].id
    again = one_json(gmpctl("train", *TINY, "--json", store=store).stdout)
    assert again["reused"] is True


def test_amp_baseline_trains_on_amp_rsl_rl(store: Path) -> None:
    res = gmpctl("train", *TINY, "--guidance", "amp", "--json", store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["guidance"] == "amp" and body["iterations"] == 2
    final = body["final"]
    assert final["amp.style_reward"] > 0 and 0 <= final["amp.accuracy_expert"] <= 1
    art = ArtifactStore(store).resolve(body["ref"], "policy")
    meta = json.loads(art.file("policy.json").read_text())
    assert meta["reference_command_artifact"] is None  # no reference observation
    assert [b[0] for b in meta["observation_layout"]["policy"]][-1] == "last_action"


@pytest.mark.parametrize(
    ("args", "match"),
    [(("--guidance", "ppo"), "--guidance"), (("--anchor", "never"), "--anchor")],
)
def test_bad_options_exit_2(store: Path, args: tuple[str, ...], match: str) -> None:
    res = gmpctl("train", *args, "--json", store=store)
    assert res.returncode == 2 and match in one_json(res.stdout)["error"]


def test_no_command_artifact_is_a_clear_error(tmp_path: Path) -> None:
    res = gmpctl("train", "--json", store=tmp_path / "empty")
    assert res.returncode == 2 and "no command artifact" in one_json(res.stdout)["error"]


def test_torchrun_trains_data_parallel_on_two_cpu_processes(store: Path) -> None:
    env = {**os.environ, "GMPCTL_STORE": str(store), "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc-per-node",
        "2",
        "--master-port",
        "29517",
        "-m",
        "gmpctl",
        "train",
        "--guidance",
        "none",
        *TINY,
        "--name",
        "ddp",
        "--json",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    art = ArtifactStore(store).resolve("policy:ddp", "policy")
    assert art.manifest.metrics["world_size"] == 2


def test_play_and_eval_a_policy(store: Path, tmp_path: Path) -> None:
    from gmpctl.core.motionlog import read_motion

    assert gmpctl("train", *TINY, "--json", store=store).returncode == 0
    out = tmp_path / "roll.mcap"
    res = gmpctl(
        "play",
        "policy:unitree_g1-gmp",
        "--command",
        "0.5",
        "--seconds",
        "1",
        "--mcap",
        str(out),
        "--json",
        store=store,
    )
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert body["rollout"].startswith("rollout:unitree_g1-gmp-play")
    motion = read_motion(out)
    assert motion.command is not None and (motion.command[:, 0] == 0.5).all()
    rollout = ArtifactStore(store).resolve(body["rollout"], "rollout")
    assert {"clips/rollout.mcap", "clips/reference.mcap", "extras/rollout.json"} <= {
        f.path for f in rollout.manifest.files
    }
    res = gmpctl("eval", "policy:unitree_g1-gmp", "--metrics", "fid,melv", "--json", store=store)
    assert res.returncode == 0, res.stderr
    figures = one_json(res.stdout)["figures"]
    assert figures["JFID"] > 0 and figures["MELV"] is not None


def test_play_plots_velocity_tracking_of_a_policy_and_its_rollout(
    store: Path, tmp_path: Path
) -> None:
    assert gmpctl("train", *TINY, "--json", store=store).returncode == 0
    live = tmp_path / "live.png"
    args = ("--schedule", "0:0; 0.4:1.0", "--seconds", "0.8", "--plot", str(live), "--json")
    res = gmpctl("play", "policy:unitree_g1-gmp", *args, store=store)
    assert res.returncode == 0, res.stderr
    body = one_json(res.stdout)
    assert live.read_bytes()[:4] == b"\x89PNG" and body["tracking"]["seconds"] > 0.2
    again = tmp_path / "again.png"
    res = gmpctl("play", body["rollout"], "--plot", str(again), "--json", store=store)
    assert res.returncode == 0, res.stderr
    assert one_json(res.stdout)["tracking"] == body["tracking"]  # same rollout, same figure
    res = gmpctl(
        "play", "motion:unitree_g1", "--plot", str(tmp_path / "m.png"), "--json", store=store
    )
    assert res.returncode == 2 and "--plot" in one_json(res.stdout)["error"]


def test_config_file_sits_between_the_defaults_and_the_flags(store: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "train.toml"
    cfg.write_text(
        "threads = 1\n\n[task]\nreanchor_error = 2.5\n\n[ppo]\nnum_envs = 16\nepochs = 2\n"
    )
    res = gmpctl(
        "train",
        "--config",
        str(cfg),
        "--max-iterations",
        "1",
        "--num-envs",
        "8",
        "--json",
        store=store,
    )
    assert res.returncode == 0, res.stderr
    recorded = ArtifactStore(store).resolve(one_json(res.stdout)["ref"]).manifest.config
    assert recorded["ppo"]["num_envs"] == 8 and recorded["ppo"]["epochs"] == 2  # flag > file
    assert recorded["task"]["reanchor_error"] == 2.5 and recorded["threads"] == 1
    assert recorded["task"]["anchor"] == "drift"  # the command's default where neither says
    cfg.write_text("[ppo]\nnum_envz = 16\n")
    bad = gmpctl("train", "--config", str(cfg), "--json", store=store)
    assert bad.returncode == 2 and "ppo.num_envz" in one_json(bad.stdout)["error"]


@pytest.mark.parametrize(
    ("body", "flags", "named"),
    [
        # --init-from keeps the source's std; ppo.init_std in the file would do nothing
        (
            "[ppo]\ninit_std = 0.5\n",
            ("--init-from", "policy:nope"),
            ("ppo.init_std", "ppo.warm_start_std"),
        ),
        # the action is an offset from the GMP reference's joints: no reference, no action
        (
            '[task]\naction_base = "reference"\n',
            ("--guidance", "none"),
            ("action_base", "--guidance gmp"),
        ),
        # a preview of the gait source's steps needs a gait source
        (
            "[task]\ngait_preview = [5]\n",
            ("--guidance", "none"),
            ("gait_preview", "gait source", "'none'"),
        ),
    ],
)
def test_config_file_settings_that_cannot_work_are_errors(
    store: Path, tmp_path: Path, body: str, flags: tuple[str, ...], named: tuple[str, ...]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(body)
    res = gmpctl("train", *flags, "--config", str(cfg), "--json", store=store)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    err = one_json(res.stdout)["error"]
    assert all(word in err for word in named), err
