"""The encoder's achieved speed depends on the command: a command-ignoring encoder fails."""

from __future__ import annotations

import pytest
import torch

from gmpctl.command.backprop import BackpropConfig, train_backprop
from gmpctl.command.encoder import CommandEncoder
from gmpctl.command.figures import speed_response
from gmpctl.command.stage import make_env, preset_config
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import Prior
from gmpctl.prior.stage import load_prior

SPEEDS = (0.2, 1.2)


@pytest.fixture(scope="module")
def trained(
    prior_store: tuple[ArtifactStore, Artifact], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Prior, CommandEncoder]:
    prior = load_prior(prior_store[1])
    config = preset_config("quick", "backprop", "unitree_g1")
    bp = BackpropConfig(num_envs=128, horizon=40, iterations=240, checkpoint_every=240)
    env = make_env(prior, config, bp.num_envs, 0, "cpu")
    run_dir = tmp_path_factory.mktemp("follow")
    encoder, _, _ = train_backprop(env, bp, seed=0, run_dir=run_dir, resume=False)
    return prior, encoder


def test_achieved_speed_follows_the_command(trained: tuple[Prior, CommandEncoder]) -> None:
    prior, encoder = trained
    slow, fast = speed_response(prior, encoder, SPEEDS)
    # a tiny prior (two clips, 12 epochs) and 240 steps: clearly apart, if not on target
    # (0.43 -> 0.75 m/s here; 120 steps gave 0.70 -> 0.76 on this machine's float
    # rounding, an encoder that ignores the command stays within 0.05, below)
    assert fast - slow > 0.2, (slow, fast)


def test_a_command_ignoring_encoder_fails_the_check(trained: tuple[Prior, CommandEncoder]) -> None:
    prior, encoder = trained
    blind = CommandEncoder(
        encoder.feature_dim,
        encoder.latent_dim,
        (256, 256, 256),
        encoder.get_buffer("command_scale"),
        encoder.action_clip,
    )
    blind.load_state_dict(encoder.state_dict())
    with torch.no_grad():
        blind.net[0].weight[:, :3] = 0.0  # the command inputs
    slow, fast = speed_response(prior, blind, SPEEDS)
    assert abs(fast - slow) < 0.05
