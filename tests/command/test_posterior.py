"""The posterior term: real frame pairs, their stride-level commands and posterior means."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from gmpctl.command.backprop import BackpropConfig, train_backprop
from gmpctl.command.env import LatentEnv
from gmpctl.command.posterior import posterior_targets
from gmpctl.command.stage import FitCommandConfig, make_env, training_motions
from gmpctl.core.commands import CommandConfig
from gmpctl.core.features import FeatureLayout, motion_to_features
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import Prior
from gmpctl.prior.stage import load_prior

COMMANDS = CommandConfig.from_profile("unitree_g1")


@pytest.fixture(scope="module")
def prior_and_motions(prior_store: tuple[ArtifactStore, Artifact]) -> tuple[Prior, list]:
    store, art = prior_store
    return load_prior(art), training_motions(store, art)


def latent_env(prior: Prior, n: int) -> LatentEnv:
    return make_env(prior, FitCommandConfig(commands=COMMANDS, episode_s=0.8), n, 0, "cpu")


def test_targets_are_the_pairs_their_stride_velocity_and_the_posterior_mean(
    prior_and_motions: tuple[Prior, list],
) -> None:
    prior, motions = prior_and_motions
    targets = posterior_targets(prior, motions, COMMANDS)
    assert len(targets) == sum(m.n_frames - 1 for m in motions)
    m = motions[0]
    feats = motion_to_features(m)
    t = 40  # a frame well inside the first clip
    norm = lambda f: (torch.from_numpy(f).float() - prior.mean.float()) / prior.std.float()  # noqa: E731
    torch.testing.assert_close(targets.current[t], norm(feats[t]))
    mu, _ = prior.model.encode(norm(feats[t + 1])[None], norm(feats[t])[None])
    torch.testing.assert_close(targets.mu[t], mu[0])
    # the command: the heading-frame velocity averaged over +-0.5 s (25 frames each side)
    vel = feats[:, FeatureLayout.of(m).command_index]
    expected = np.clip(
        vel[t - 25 : t + 26].mean(axis=0), COMMANDS.low.numpy(), COMMANDS.high.numpy()
    )
    np.testing.assert_allclose(targets.command[t].numpy(), expected, rtol=1e-5, atol=1e-5)


def test_the_posterior_term_pulls_the_encoder_to_the_datas_latents(
    prior_and_motions: tuple[Prior, list], tmp_path: Path
) -> None:
    prior, motions = prior_and_motions
    targets = posterior_targets(prior, motions, COMMANDS)

    def gap(weight: float) -> float:
        env = latent_env(prior, 16)
        cfg = BackpropConfig(
            num_envs=16, horizon=4, iterations=30, hidden=(32, 32), posterior_weight=weight
        )
        run_dir = tmp_path / f"w{weight}"
        run_dir.mkdir()
        enc, hist, _ = train_backprop(
            env, cfg, seed=0, run_dir=run_dir, resume=False, targets=targets
        )
        if weight > 0:
            assert "loss_posterior" in hist[-1]
        with torch.no_grad():
            z = enc(targets.command, targets.current)
        return float(((z - targets.mu) ** 2).mean())

    assert gap(20.0) < 0.5 * gap(0.0)
    with pytest.raises(ValueError, match="posterior targets"):
        train_backprop(
            latent_env(prior, 4),
            BackpropConfig(num_envs=4, iterations=1, posterior_weight=1.0),
            seed=0,
            run_dir=tmp_path,
            resume=False,
        )


def test_drop_leaves_out_the_pairs_outside_the_command_ranges_and_clip_relabels_them(
    prior_and_motions: tuple[Prior, list],
) -> None:
    from gmpctl.command.posterior import COMMAND_HALF_WINDOW_S, POSTERIOR_RANGE_MARGIN
    from gmpctl.core.features import stride_velocity

    prior, motions = prior_and_motions
    # a forward range the clips' walks leave, so that some pairs lie outside it
    narrow = CommandConfig.from_profile("unitree_g1", vx=(0.0, 0.5))
    clipped = posterior_targets(prior, motions, narrow, "clip")
    dropped = posterior_targets(prior, motions, narrow, "drop")
    low, high = narrow.low.numpy(), narrow.high.numpy()
    keep = []
    for m in motions:
        feats = motion_to_features(m)
        vel = stride_velocity(feats, FeatureLayout.of(m), COMMAND_HALF_WINDOW_S)[:-1]
        keep.append(
            ((vel >= low - POSTERIOR_RANGE_MARGIN) & (vel <= high + POSTERIOR_RANGE_MARGIN)).all(1)
        )
    keep_all = np.concatenate(keep)
    assert 0 < keep_all.sum() < len(keep_all)  # the case is not vacuous
    assert len(clipped) == len(keep_all)
    assert len(dropped) == int(keep_all.sum())
    # the kept pairs are the clipped ones at the kept places, labels within the ranges
    torch.testing.assert_close(dropped.current, clipped.current[torch.from_numpy(keep_all)])
    torch.testing.assert_close(dropped.mu, clipped.mu[torch.from_numpy(keep_all)])
    assert (dropped.command >= narrow.low).all() and (dropped.command <= narrow.high).all()
    # what clip does to a fast pair: it becomes a target of the range's top speed
    fast = ~keep_all & (clipped.command[:, 0].numpy() == 0.5)
    assert fast.any()


def test_the_out_of_range_setting_keeps_earlier_ids_at_its_default() -> None:
    from gmpctl.command.stage import recorded_config

    base = FitCommandConfig(commands=COMMANDS)
    assert "posterior_range" not in recorded_config(base, 0)["backprop"]
    drop = FitCommandConfig(commands=COMMANDS, backprop=BackpropConfig(posterior_range="drop"))
    assert recorded_config(drop, 0)["backprop"]["posterior_range"] == "drop"
    with pytest.raises(ValueError):
        BackpropConfig(posterior_range="keep")  # type: ignore[arg-type]


def test_vx_balance_gives_every_forward_speed_bin_the_same_share(
    prior_and_motions: tuple[Prior, list],
) -> None:
    from gmpctl.command.posterior import POSTERIOR_BALANCE_BIN

    prior, motions = prior_and_motions
    targets = posterior_targets(prior, motions, COMMANDS)
    weights = targets.vx_balance_weights
    assert weights.shape == (len(targets),) and (weights > 0).all()
    bins = torch.floor(targets.command[:, 0] / POSTERIOR_BALANCE_BIN + 1e-6).long()
    totals = torch.stack([weights[bins == b].sum() for b in bins.unique()])
    assert len(totals) >= 5  # the clips walk at several speeds: the case is not vacuous
    torch.testing.assert_close(totals, torch.ones_like(totals))  # each bin the same share
    counts = torch.stack([(bins == b).sum() for b in bins.unique()])
    assert counts.max() > 2 * counts.min()  # and uniform drawing would not give it

    # the training step's draw: balanced, the rare bins come as often as the common ones
    def shares(balance: str) -> torch.Tensor:
        pick = targets.draw(20000, balance, torch.Generator().manual_seed(0))  # type: ignore[arg-type]
        return torch.stack([(bins[pick] == b).float().mean() for b in bins.unique()])

    balanced, uniform = shares("vx"), shares("none")
    assert float(balanced.max() - balanced.min()) < 0.05
    assert float(uniform.max() - uniform.min()) > 0.1
    base = FitCommandConfig(commands=COMMANDS)
    from gmpctl.command.stage import recorded_config

    assert "posterior_balance" not in recorded_config(base, 0)["backprop"]
    bal = FitCommandConfig(commands=COMMANDS, backprop=BackpropConfig(posterior_balance="vx"))
    assert recorded_config(bal, 0)["backprop"]["posterior_balance"] == "vx"
