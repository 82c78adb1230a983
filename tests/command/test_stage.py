"""The fit-command stage end to end on a tiny prior: artifact, reuse, loading, eval hook."""

from __future__ import annotations

import numpy as np
import pytest

from gmpctl.command.stage import load_command, preset_config, run_fit_command
from gmpctl.core.errors import InputError
from gmpctl.core.evaluable import EvalOptions, to_evaluable
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore

TINY = {
    "backprop": {"num_envs": 32, "horizon": 10, "iterations": 6, "checkpoint_every": 3},
    "tracking": {"rollouts": 3, "seconds": 2.0, "settle_s": 0.5, "naturalness_rollouts": 3},
}


@pytest.fixture(scope="module")
def command(command_store: tuple[ArtifactStore, Artifact]) -> Artifact:
    return command_store[1]


def test_artifact_records_prior_config_and_figures(
    command: Artifact, prior_store: tuple[ArtifactStore, Artifact]
) -> None:
    m = command.manifest
    assert m.kind == "command" and m.inputs[0].id == prior_store[1].manifest.id
    assert m.config["method"] == "backprop" and m.config["seed"] == 0
    assert m.config["commands"]["vx"] == [0.0, 1.5]
    files = {f.path for f in m.files}
    assert {"encoder.pt", "encoder.json", "tracking.png"} <= files
    assert command.file("tracking.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    tracking = m.metrics["tracking"]
    assert {r["component"] for r in tracking.values()} == {"vx", "vy", "yaw"}
    assert all(r["mae"] is not None and r["mae"] >= 0 for r in tracking.values())
    assert m.metrics["iterations"] == 6
    assert m.metrics["naturalness"]["JFID_prior"] > 0
    assert isinstance(m.metrics["tracking_targets_met"], bool)


def test_rerun_reuses_and_bad_inputs_are_named(
    command: Artifact, prior_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, prior = prior_store
    config = preset_config("quick", "backprop", "unitree_g1", **TINY)
    again, reused = run_fit_command(prior.ref, config, store, opts=RunOptions(seed=0))
    assert reused and again.manifest.id == command.manifest.id
    with pytest.raises(InputError, match="--preset"):
        preset_config("huge", "ppo", "unitree_g1")
    with pytest.raises(InputError, match="is a command artifact; expected prior"):
        run_fit_command(command.ref, config, store, opts=RunOptions(seed=0))


def test_loaded_encoder_generates_commanded_motion_that_eval_scores(
    command: Artifact, prior_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, prior = prior_store
    model = load_command(store, command)
    assert model.prior_artifact.manifest.id == prior.manifest.id
    result = to_evaluable(store, command, EvalOptions(seed=0))
    assert len(result.motions) == 24  # 8 rollouts at each of the paper's 3 speeds
    speeds = sorted({float(m.command[0, 0]) for m in result.motions if m.command is not None})
    assert speeds == [0.5, 1.0, 1.5]
    assert all(m.n_frames == 600 and np.isfinite(m.joint_pos).all() for m in result.motions)
    assert result.reference is not None and result.reference.manifest.kind == "motion"
