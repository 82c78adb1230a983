"""Training: windows, determinism with a seed, checkpoint/resume equals an uninterrupted run."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gmpctl.core.errors import InputError
from gmpctl.prior.model import ModelConfig, MotionCVAE
from gmpctl.prior.sampling import generate
from gmpctl.prior.train import (
    PRESETS,
    TrainConfig,
    Windows,
    latent_kl,
    preset_config,
    train_prior,
)


def clips() -> list[torch.Tensor]:
    t = torch.arange(60, dtype=torch.float32) / 10
    a = torch.stack([torch.sin(t + k) for k in range(5)], 1)
    b = torch.stack([torch.cos(2 * t + k) for k in range(5)], 1)[:25]
    return [a, b]


TINY = TrainConfig(
    model=ModelConfig(latent_dim=3, hidden=(16,)),
    epochs=4,
    batch_size=16,
    window=4,
    checkpoint_every=1,
    free_bits=0.05,
    kl_anneal=0.5,
    sampling={"start": 0.0, "end": 0.5, "p_max": 1.0},
)


def _same(a: MotionCVAE, b: MotionCVAE) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return all(torch.equal(sa[k], sb[k]) for k in sa)


def test_windows_stay_inside_clips() -> None:
    w = Windows.build(clips(), 4)
    assert len(w.starts) == (60 - 3) + (25 - 3)
    assert int(w.starts.max()) == 60 + 25 - 4
    assert 57 not in w.starts.tolist()  # would cross from clip a into clip b
    assert w.batch(torch.tensor([0, 1])).shape == (2, 4, 5)
    with pytest.raises(InputError):
        Windows.build(clips(), 100)


def test_training_is_deterministic_with_a_seed() -> None:
    w = Windows.build(clips(), TINY.window)
    one = train_prior(w, TINY, seed=3)
    two = train_prior(w, TINY, seed=3)
    other = train_prior(w, TINY, seed=4)
    assert _same(one.model, two.model)
    assert one.history == two.history
    assert not _same(one.model, other.model)
    assert [h["p_sample"] for h in one.history] == [0.0, 0.5, 1.0, 1.0]


def test_resume_matches_an_uninterrupted_run(tmp_path: Path) -> None:
    w = Windows.build(clips(), TINY.window)
    full = train_prior(w, TINY, seed=1, run_dir=tmp_path / "full")
    partial = train_prior(w, TINY, seed=1, run_dir=tmp_path / "cut", stop_after=2)
    assert len(partial.history) == 2
    resumed = train_prior(w, TINY, seed=1, run_dir=tmp_path / "cut", resume=True)
    assert resumed.resumed_from == 2
    assert _same(full.model, resumed.model)
    for got, want in zip(resumed.history, full.history, strict=True):
        assert got == pytest.approx(want)
    assert sorted(p.name for p in (tmp_path / "cut" / "checkpoints").iterdir())[-1] == (
        "epoch_00004.pt"
    )
    assert any((tmp_path / "full" / "tensorboard").iterdir())


def test_presets_validate_and_record_the_paper_schedule() -> None:
    paper = preset_config("paper")
    assert (paper.lr_start, paper.lr_end, paper.epochs) == (1e-5, 1e-7, 240)
    assert (paper.w_rec, paper.beta) == (1.0, 1.0)
    assert paper.model.latent_dim == 32 and paper.model.hidden == (256, 256)
    assert preset_config("quick", epochs=3).epochs == 3
    assert set(PRESETS) >= {"quick", "paper"}
    with pytest.raises(InputError, match="--preset"):
        preset_config("nope")


def test_generation_is_batched_seeded_and_starts_anywhere() -> None:
    w = Windows.build(clips(), TINY.window)
    model = train_prior(w, TINY, seed=0).model
    mean, std = torch.zeros(5), torch.ones(5)
    start = w.frames[[0, 30, 70]]
    out = generate(model, mean, std, start, 20, generator=torch.Generator().manual_seed(0))
    again = generate(model, mean, std, start, 20, generator=torch.Generator().manual_seed(0))
    assert out.shape == (3, 20, 5) and torch.equal(out, again)
    assert torch.allclose(out[:, 0], start)
    same = generate(model, mean, std, start[[0, 0]], 10, temperature=0.0)
    assert torch.equal(same[0], same[1])  # temperature 0: the latent mean, deterministic
    diff = generate(model, mean, std, start[[0, 0]], 10, generator=torch.Generator())
    assert not torch.equal(diff[0], diff[1])
    kl = latent_kl(model, list(clips()), "cpu")
    assert kl.shape == (3,) and bool((kl >= 0).all())
    with pytest.raises(InputError):
        generate(model, mean, std, torch.zeros(2, 4), 5)
