"""The kinematic environment: batching, resets, command resampling, rewards, state."""

from __future__ import annotations

import pytest
import torch

from gmpctl.command.env import LatentEnv, RewardConfig
from gmpctl.core.commands import CommandConfig
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import Prior
from gmpctl.prior.stage import load_prior


@pytest.fixture(scope="module")
def prior(prior_store: tuple[ArtifactStore, Artifact]) -> Prior:
    return load_prior(prior_store[1])


def make(
    prior: Prior, n: int, *, frames: int = 500, seed: int = 0, **commands: object
) -> LatentEnv:
    return LatentEnv(
        prior.model,
        prior.mean,
        prior.std,
        torch.from_numpy(prior.start_pool),
        prior.layout,
        num_envs=n,
        episode_frames=frames,
        commands=CommandConfig.from_profile("unitree_g1", **commands),
        reward=RewardConfig(),
        seed=seed,
    )


def test_one_batched_step_equals_per_rollout_steps(prior: Prior) -> None:
    batched = make(prior, 6)
    z = torch.randn(6, batched.num_actions, generator=torch.Generator().manual_seed(3))
    singles = []
    for i in range(6):
        env = make(prior, 1)
        env.state[:] = batched.state[i]
        env.velocity[:] = batched.velocity[i]
        env.command[:] = batched.command[i]
        singles.append(env)
    _, reward, done, _ = batched.step(z)
    for i, env in enumerate(singles):
        _, r, d, _ = env.step(z[i : i + 1])
        assert not d.any() and not done[i]
        torch.testing.assert_close(env.state[0], batched.state[i], rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(env.velocity[0], batched.velocity[i], rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(r[0], reward[i], rtol=1e-5, atol=1e-5)


def test_step_decodes_the_next_frame_with_the_frozen_decoder(prior: Prior) -> None:
    env = make(prior, 4)
    before = env.state.clone()
    z = torch.zeros(4, env.num_actions)
    obs, _, _, _ = env.step(z)
    torch.testing.assert_close(env.state, prior.model.decode(z, before))
    assert obs["policy"].shape == (4, 3 + prior.layout.dim)
    assert obs["critic"].shape == (4, 6 + prior.layout.dim)
    assert all(not p.requires_grad for p in env.model.parameters())


def test_resets_start_from_training_frames_and_time_out(prior: Prior) -> None:
    env = make(prior, 8, frames=5)
    pool = env.pool
    assert all(((pool - s).abs().sum(dim=1) < 1e-6).any() for s in env.state)
    dones = [env.step(torch.zeros(8, env.num_actions))[2] for _ in range(5)]
    assert not torch.stack(dones[:4]).any() and dones[4].all()
    assert (env.episode_length_buf == 0).all()


def test_commands_change_mid_episode_within_ranges(prior: Prior) -> None:
    env = make(prior, 64, resample_s=(0.1, 0.3))
    seen = [env.command.clone()]
    for _ in range(40):
        env.step(torch.zeros(64, env.num_actions))
        seen.append(env.command.clone())
    cmds = torch.stack(seen)
    changes = (cmds[1:] != cmds[:-1]).any(dim=-1).sum(dim=0)
    assert (changes >= 1).all() and changes.float().mean() >= 2.5  # new commands in 0.8 s
    low, high = env.command_config.low, env.command_config.high
    assert (cmds >= low).all() and (cmds <= high).all()
    assert ((cmds == 0).all(dim=-1)).any()  # standing is among them


def test_tracking_reward_prefers_the_commanded_velocity(prior: Prior) -> None:
    env = make(prior, 2)
    env.velocity[:] = torch.tensor([[1.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    env.command[:] = torch.tensor([1.0, 0.0, 0.0])
    terms = env.rewards(torch.zeros(2, env.num_actions))
    assert terms["lin"][0] == pytest.approx(1.0) and terms["lin"][1] < 0.01
    big = env.rewards(torch.full((2, env.num_actions), 2.0))
    assert (big["latent"] < terms["latent"]).all()


def test_leaving_the_data_range_terminates(prior: Prior) -> None:
    env = make(prior, 3)
    env.state[1, env.index.guarded.start] = env.guard_hi[0] + 1.0
    assert env.out_of_range().tolist() == [False, True, False]


def test_state_dict_restores_an_exact_continuation(prior: Prior) -> None:
    env = make(prior, 8, seed=4, resample_s=(0.1, 0.2))
    for _ in range(3):
        env.step(torch.zeros(8, env.num_actions))
    saved = env.state_dict()
    z = torch.randn(8, env.num_actions, generator=torch.Generator().manual_seed(0)) * 0.5
    first = [env.step(z)[1] for _ in range(12)]
    other = make(prior, 8, seed=99, resample_s=(0.1, 0.2))
    other.load_state_dict(saved)
    second = [other.step(z)[1] for _ in range(12)]
    for a, b in zip(first, second, strict=True):
        torch.testing.assert_close(a, b)
