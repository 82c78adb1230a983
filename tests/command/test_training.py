"""Both training methods: the encoder is the trained actor, runs are seeded, resume is exact."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gmpctl.command.backprop import BackpropConfig, train_backprop
from gmpctl.command.encoder import follow
from gmpctl.command.env import LatentEnv, RewardConfig
from gmpctl.command.ppo import PPOConfig, train_ppo
from gmpctl.core.commands import CommandConfig
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import Prior
from gmpctl.prior.stage import load_prior

PPO = PPOConfig(num_envs=16, steps_per_env=8, iterations=4, hidden=(32, 32), checkpoint_every=2)
BACKPROP = BackpropConfig(num_envs=16, horizon=6, iterations=4, hidden=(32, 32), checkpoint_every=2)


@pytest.fixture(scope="module")
def prior(prior_store: tuple[ArtifactStore, Artifact]) -> Prior:
    return load_prior(prior_store[1])


def env(prior: Prior, n: int = 16) -> LatentEnv:
    return LatentEnv(
        prior.model,
        prior.mean,
        prior.std,
        torch.from_numpy(prior.start_pool),
        prior.layout,
        num_envs=n,
        episode_frames=40,
        commands=CommandConfig.from_profile("unitree_g1"),
        reward=RewardConfig(),
        seed=0,
    )


def weights(encoder: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in encoder.parameters()])


def test_ppo_encoder_is_the_actors_mean(prior: Prior, tmp_path: Path) -> None:
    from rsl_rl.runners import OnPolicyRunner

    from gmpctl.command.ppo import encoder_from_runner, runner_config

    e = env(prior)
    runner = OnPolicyRunner(e, runner_config(PPO), log_dir=None, device="cpu")
    encoder = encoder_from_runner(runner, e, PPO.hidden)
    obs = e.get_observations()
    actor = runner.alg.get_policy()
    expected = actor(obs).clamp(-e.reward_config.action_clip, e.reward_config.action_clip)
    torch.testing.assert_close(encoder(e.command, e.state), expected)


@pytest.mark.parametrize("method", ["ppo", "backprop"])
def test_training_is_seeded_and_resume_is_exact(method: str, prior: Prior, tmp_path: Path) -> None:
    def run(folder: str, seed: int, iterations: int, resume: bool = False) -> torch.Tensor:
        run_dir = tmp_path / folder
        run_dir.mkdir(exist_ok=True)
        if method == "ppo":
            cfg = PPO.model_copy(update={"iterations": iterations})
            enc, hist, _ = train_ppo(env(prior), cfg, seed=seed, run_dir=run_dir, resume=resume)
        else:
            bp = BACKPROP.model_copy(update={"iterations": iterations})
            enc, hist, _ = train_backprop(env(prior), bp, seed=seed, run_dir=run_dir, resume=resume)
        assert int(hist[-1]["iteration"]) == iterations
        return weights(enc)

    a = run("a", 0, 4)
    b = run("b", 0, 4)
    c = run("c", 1, 4)
    torch.testing.assert_close(a, b)
    assert not torch.allclose(a, c)
    run("d", 0, 2)
    resumed = run("d", 0, 4, resume=True)
    torch.testing.assert_close(resumed, a)


def test_follow_is_deterministic_without_noise_and_seeded_with(
    prior: Prior, tmp_path: Path
) -> None:
    enc, _, _ = train_backprop(env(prior), BACKPROP, seed=0, run_dir=tmp_path, resume=False)
    start = torch.from_numpy(prior.start_pool[:3]).float()
    cmd = torch.tensor([1.0, 0.0, 0.0]).expand(20, 3)
    a = follow(prior.model, enc, prior.mean, prior.std, start, cmd)
    b = follow(prior.model, enc, prior.mean, prior.std, start, cmd)
    torch.testing.assert_close(a, b)
    torch.testing.assert_close(a[:, 0], start, rtol=1e-5, atol=1e-5)
    g = lambda: torch.Generator().manual_seed(2)  # noqa: E731
    n1 = follow(prior.model, enc, prior.mean, prior.std, start, cmd, noise=1.0, generator=g())
    n2 = follow(prior.model, enc, prior.mean, prior.std, start, cmd, noise=1.0, generator=g())
    torch.testing.assert_close(n1, n2)
    assert not torch.allclose(n1, a)
