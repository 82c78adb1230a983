"""Training the CVAE on windows of consecutive frames, with scheduled sampling.

Each training example is a window of ``window`` consecutive frames of one clip. Step
``k`` encodes ``(m_{k+1}, input_k)`` and decodes ``m_hat_{k+1}``; the next input is
``m_hat_{k+1}`` (detached) with the scheduled-sampling probability, else ``m_{k+1}``.
The loss (:mod:`gmpctl.prior.loss`) is averaged over the window's steps.

Determinism: the initial weights come from ``torch.manual_seed(seed)``; every epoch
draws its shuffling, latent noise and sampling coins from a generator seeded with
``(seed, epoch)``, so a run resumed from a checkpoint (model + optimiser state) gives
the same result as an uninterrupted one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.checkpoint import load_checkpoint
from gmpctl.core.errors import InputError
from gmpctl.core.runs import TENSORBOARD_DIR
from gmpctl.prior.loss import cvae_loss, kl_per_dim
from gmpctl.prior.model import ModelConfig, MotionCVAE
from gmpctl.prior.schedule import (
    SamplingSchedule,
    kl_weight,
    learning_rate,
    sampling_probability,
)

#: Per-dimension KL (nats, mean over the training transitions) above which a latent
#: dimension counts as active.
ACTIVE_KL = 0.01

CHECKPOINT_DIR = "checkpoints"


class TrainConfig(BaseModel):
    """Everything that decides a training run (recorded); the defaults are ``quick``'s."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    model: ModelConfig = Field(default_factory=ModelConfig, description="CVAE sizes.")
    epochs: int = Field(default=60, ge=1, description="Passes over all training windows.")
    batch_size: int = Field(default=256, ge=1, description="Windows per optimiser step.")
    window: int = Field(
        default=16, ge=2, description="Consecutive frames per training window (steps + 1)."
    )
    lr_start: float = Field(default=1e-3, gt=0, description="Learning rate at epoch 0 (Adam).")
    lr_end: float = Field(
        default=3e-5, gt=0, description="Learning rate at the last epoch (exponential decay)."
    )
    w_rec: float = Field(default=1.0, ge=0, description="Weight of the reconstruction MSE.")
    beta: float = Field(default=0.1, ge=0, description="Weight of the KL term.")
    free_bits: float = Field(
        default=0.75, ge=0, description="Free bits: nats per latent dim the KL term ignores."
    )
    kl_anneal: float = Field(
        default=0.2, ge=0, le=1, description="Fraction of epochs over which beta ramps from 0."
    )
    sampling: SamplingSchedule = Field(
        default_factory=SamplingSchedule, description="Scheduled sampling probability."
    )
    grad_clip: float = Field(default=10.0, gt=0, description="Gradient norm clip.")
    checkpoint_every: int = Field(default=10, ge=1, description="Checkpoint every N epochs.")


#: Named training settings; ``paper`` is the paper's optimiser schedule and weights.
PRESETS: dict[str, dict[str, Any]] = {
    "quick": {
        "epochs": 60,
        "window": 16,
        "batch_size": 256,
        "lr_start": 1e-3,
        "lr_end": 3e-5,
        "beta": 0.1,
        "free_bits": 0.75,
        "kl_anneal": 0.2,
        "sampling": {"start": 0.1, "end": 0.5, "p_max": 1.0},
    },
    "paper": {
        "epochs": 240,
        "lr_start": 1e-5,
        "lr_end": 1e-7,
        "w_rec": 1.0,
        "beta": 1.0,
        "free_bits": 0.0,
        "kl_anneal": 0.0,
    },
}


def preset_config(preset: str, **overrides: Any) -> TrainConfig:
    """The preset's config with ``overrides`` (top-level fields) applied."""
    if preset not in PRESETS:
        raise InputError(f"--preset {preset!r}: expected one of {', '.join(PRESETS)}")
    return TrainConfig.model_validate({**PRESETS[preset], **overrides})


@dataclass(frozen=True)
class Windows:
    """Normalised frames of all clips, and the valid window starts into them."""

    frames: torch.Tensor
    starts: torch.Tensor
    length: int

    @classmethod
    def build(cls, clips: Sequence[torch.Tensor], length: int) -> Windows:
        """Windows of ``length`` frames that stay inside one clip (stride 1)."""
        starts: list[torch.Tensor] = []
        offset = 0
        for clip in clips:
            n = int(clip.shape[0])
            if n >= length:
                starts.append(torch.arange(offset, offset + n - length + 1))
            offset += n
        if not starts:
            raise InputError(f"training data: no clip has {length} frames; expected longer clips")
        return cls(torch.cat(list(clips)), torch.cat(starts), length)

    def batch(self, index: torch.Tensor) -> torch.Tensor:
        """``(B, length, D)`` windows starting at ``self.starts[index]``."""
        rows = self.starts[index][:, None] + torch.arange(self.length)
        return self.frames[rows]


@dataclass
class TrainResult:
    """The trained model and its loss history (one dict per epoch)."""

    model: MotionCVAE
    history: list[dict[str, float]] = field(default_factory=list)
    resumed_from: int = 0
    seconds: float = 0.0


def epoch_generator(seed: int, epoch: int) -> torch.Generator:
    """The generator of one epoch's randomness (see the module docstring)."""
    return torch.Generator().manual_seed(seed * 1_000_003 + epoch)


def window_loss(
    model: MotionCVAE,
    win: torch.Tensor,
    config: TrainConfig,
    beta: float,
    p_sample: float,
    gen: torch.Generator,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Loss of a ``(B, L, D)`` batch of windows, averaged over its ``L - 1`` steps."""
    steps = win.shape[1] - 1
    bsz = win.shape[0]
    noise = torch.randn(steps, bsz, model.latent_dim, generator=gen).to(win.device)
    coins = (torch.rand(steps, bsz, 1, generator=gen) < p_sample).to(win.device)
    cur = win[:, 0]
    total = torch.zeros((), device=win.device)
    rec = kl = 0.0
    for k in range(steps):
        target = win[:, k + 1]
        pred, mu, log_sigma = model(target, cur, noise[k])
        terms = cvae_loss(
            pred, target, mu, log_sigma, w_rec=config.w_rec, beta=beta, free_bits=config.free_bits
        )
        total = total + terms.total / steps
        rec += terms.reconstruction.item() / steps
        kl += terms.kl.item() / steps
        cur = torch.where(coins[k], pred.detach(), target)
    return total, {"loss": total.item(), "reconstruction": rec, "kl": kl}


def _checkpoints(run_dir: Path) -> list[Path]:
    return sorted((run_dir / CHECKPOINT_DIR).glob("epoch_*.pt"))


def save_checkpoint(
    run_dir: Path, epoch: int, model: MotionCVAE, optim: torch.optim.Optimizer, history: list[Any]
) -> Path:
    """Model and optimiser state after ``epoch`` (0-based), with the loss history."""
    path = run_dir / CHECKPOINT_DIR / f"epoch_{epoch + 1:05d}.pt"
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = ("loss", "reconstruction", "kl", "lr", "beta", "p_sample")
    table = torch.tensor([[h[k] for k in keys] for h in history], dtype=torch.float64)
    state = {
        "epoch": epoch + 1,
        "model": model.state_dict(),
        "optim": optim.state_dict(),
        "history": table,
    }
    torch.save(state, path.with_suffix(".part"))
    path.with_suffix(".part").replace(path)
    return path


def _load_checkpoint(
    path: Path, model: MotionCVAE, optim: torch.optim.Optimizer, device: str
) -> tuple[int, list[dict[str, float]]]:
    state = load_checkpoint(path, device)
    model.load_state_dict(state["model"])
    optim.load_state_dict(state["optim"])
    keys = ("loss", "reconstruction", "kl", "lr", "beta", "p_sample")
    history = [dict(zip(keys, row.tolist(), strict=True)) for row in state["history"]]
    return int(state["epoch"]), history


def _writer(run_dir: Path, purge_step: int) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # pragma: no cover - tensorboard is an optional extra
        return None
    return SummaryWriter(str(run_dir / TENSORBOARD_DIR), purge_step=purge_step)


EpochCallback = Callable[[int, dict[str, float]], None]


def train_prior(
    windows: Windows,
    config: TrainConfig,
    *,
    seed: int,
    device: str = "cpu",
    run_dir: Path | None = None,
    resume: bool = False,
    stop_after: int | None = None,
    on_epoch: EpochCallback | None = None,
) -> TrainResult:
    """Train a CVAE on ``windows``; checkpoints and TensorBoard logs go to ``run_dir``.

    ``resume`` continues from the newest checkpoint in ``run_dir`` (if any);
    ``stop_after`` ends after that many epochs in all (to test interruption).
    """
    torch.manual_seed(seed)
    model = MotionCVAE(int(windows.frames.shape[1]), config.model).to(device)
    optim = torch.optim.Adam(model.parameters(), lr=config.lr_start)
    start = 0
    history: list[dict[str, float]] = []
    found = _checkpoints(run_dir) if (run_dir is not None and resume) else []
    if found:
        start, history = _load_checkpoint(found[-1], model, optim, device)
    writer = _writer(run_dir, start) if run_dir is not None else None
    frames = windows.frames.to(device)
    data = Windows(frames, windows.starts, windows.length)
    last = config.epochs if stop_after is None else min(stop_after, config.epochs)
    began = time.perf_counter()
    for epoch in range(start, last):
        record = _train_epoch(model, optim, data, config, seed, epoch)
        history.append(record)
        if writer is not None:
            for key, value in record.items():
                writer.add_scalar(f"train/{key}", value, epoch + 1)
        if on_epoch is not None:
            on_epoch(epoch, record)
        done = epoch + 1
        if run_dir is not None and (done % config.checkpoint_every == 0 or done == last):
            save_checkpoint(run_dir, epoch, model, optim, history)
    if writer is not None:
        writer.close()
    model.eval()
    return TrainResult(model, history, start, time.perf_counter() - began)


def _train_epoch(
    model: MotionCVAE,
    optim: torch.optim.Optimizer,
    data: Windows,
    config: TrainConfig,
    seed: int,
    epoch: int,
) -> dict[str, float]:
    lr = learning_rate(config.lr_start, config.lr_end, epoch, config.epochs)
    beta = kl_weight(config.beta, config.kl_anneal, epoch, config.epochs)
    p_sample = sampling_probability(config.sampling, epoch, config.epochs)
    for group in optim.param_groups:
        group["lr"] = lr
    gen = epoch_generator(seed, epoch)
    order = torch.randperm(int(data.starts.shape[0]), generator=gen)
    sums = {"loss": 0.0, "reconstruction": 0.0, "kl": 0.0}
    batches = 0
    model.train()
    for chunk in order.split(config.batch_size):
        loss, parts = window_loss(model, data.batch(chunk), config, beta, p_sample, gen)
        optim.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
        optim.step()
        for key in sums:
            sums[key] += parts[key]
        batches += 1
    record = {key: value / batches for key, value in sums.items()}
    if not math.isfinite(record["loss"]):
        raise InputError(f"fit-prior: loss became {record['loss']} at epoch {epoch + 1}")
    return {**record, "lr": lr, "beta": beta, "p_sample": p_sample}


@torch.no_grad()
def latent_kl(model: MotionCVAE, frames: Sequence[torch.Tensor], device: str) -> torch.Tensor:
    """``(latent,)`` mean per-dimension KL (nats) over all consecutive training pairs."""
    model.eval()
    total = torch.zeros(model.latent_dim, dtype=torch.float64)
    count = 0
    for clip in frames:
        clip = clip.to(device)
        if clip.shape[0] < 2:
            continue
        mu, log_sigma = model.encode(clip[1:], clip[:-1])
        total += kl_per_dim(mu, log_sigma).sum(dim=0).double().cpu()
        count += int(clip.shape[0]) - 1
    return total / max(count, 1)
