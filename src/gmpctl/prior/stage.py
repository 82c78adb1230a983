"""The fit-prior stage: motion artifacts -> a ``prior`` artifact.

The artifact holds ``model.pt`` (CVAE state dict), ``normalisation.pt`` (feature mean
and std), ``start_frames.pt`` (raw training features, the pool generation starts from),
``layout.json`` (:class:`gmpctl.core.features.FeatureLayout`), the TensorBoard logs,
and in its manifest the config (preset included), final losses, active latent
dimensions and the generation figures (:mod:`gmpctl.prior.figures`). Checkpoints and
live TensorBoard logs go to ``<store>/runs/fit-prior/<artifact folder>/`` so that
``--resume`` can continue an interrupted run.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.checkpoint import load_checkpoint, load_tensors
from gmpctl.core.errors import InputError
from gmpctl.core.features import FeatureLayout, FloatArray
from gmpctl.core.motion import Motion
from gmpctl.core.motion_artifact import load_motions
from gmpctl.core.runner import RunOptions, finish, start
from gmpctl.core.runs import copy_tensorboard
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.data import PriorData, prepare
from gmpctl.prior.figures import (
    FigureConfig,
    Prior,
    latent_divergence,
    naturalness,
    speed_drift,
    stability,
)
from gmpctl.prior.model import MotionCVAE
from gmpctl.prior.train import (
    ACTIVE_KL,
    EpochCallback,
    TrainConfig,
    Windows,
    latent_kl,
    train_prior,
)

STAGE = "fit-prior"
#: Bump when the algorithm changes what it outputs for the same config.
STAGE_VERSION = 1

LOSS_CONVENTION = (
    "total = w_rec * MSE (mean over normalised features and batch) + beta * KL "
    "(sum over latent dims, mean over batch, nats; each dim's batch-mean KL floored at "
    "free_bits), averaged over the steps of each training window"
)


class FitPriorConfig(BaseModel):
    """Everything that decides the output of ``gmpctl fit-prior`` (recorded)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    preset: str = Field(default="quick", description="Preset the training settings start from.")
    train: TrainConfig = Field(default_factory=TrainConfig, description="Training settings.")
    holdout: tuple[str, ...] = Field(
        default=(), description="Glob patterns of clips held aside (with their mirrors)."
    )
    figures: FigureConfig = Field(
        default_factory=FigureConfig, description="How the generation figures are measured."
    )


def input_artifacts(store: ArtifactStore, refs: Sequence[str]) -> list[Artifact]:
    """The motion artifacts named, or the newest motion artifact."""
    if refs:
        return [store.resolve(r, "motion") for r in refs]
    arts = store.artifacts("motion")
    if not arts:
        raise InputError(
            f"store {store.root}: no motion artifact; run `gmpctl retarget` first or give a REF"
        )
    return [max(arts, key=lambda a: a.manifest.created_at)]


def _motions(arts: Sequence[Artifact]) -> dict[str, Motion]:
    motions: dict[str, Motion] = {}
    for art in arts:
        for name, motion in load_motions(art).items():
            if name in motions:
                raise InputError(f"clip {name!r} appears in two input artifacts; expected distinct")
            motions[name] = motion
    return motions


def _limits(layout: FeatureLayout) -> tuple[FloatArray, FloatArray]:
    from gmpctl.core.robot_model import joint_limits
    from gmpctl.core.robot_profile import load_robot_profile

    if not layout.profile:
        raise InputError("the motion's feature layout names no robot profile")
    return joint_limits(load_robot_profile(layout.profile))


def generation_figures(
    prior: Prior, data: PriorData, config: FigureConfig, seed: int
) -> dict[str, Any]:
    """Stability, speed drift, latent divergence and naturalness of long rollouts."""
    feats, _ = prior.rollouts(
        config.rollouts, config.frames, temperature=config.temperature, seed=seed
    )
    frames = data.train_frames()
    layout = data.layout
    edge = min(config.edge_frames, config.frames)
    train_speed = float(np.linalg.norm(frames[:, layout.slices["v_base"]][:, :2], axis=1).mean())
    return {
        "rollouts": config.rollouts,
        "frames": config.frames,
        "temperature": config.temperature,
        "stability": stability(
            feats, layout, _limits(layout), (frames.min(axis=0), frames.max(axis=0))
        ),
        "speed_drift": {**speed_drift(feats, layout, edge), "train_mean_m_s": train_speed},
        "latent_divergence": latent_divergence(prior, config, seed),
        "naturalness": naturalness(
            feats, layout, list(data.train.values()), list(data.holdout.values()), edge
        ),
    }


def plan_config(config: FitPriorConfig, data: PriorData, seed: int) -> dict[str, Any]:
    """The recorded (and hashed) config: settings, seed, clip split, feature layout."""
    return {
        **config.model_dump(mode="json"),
        "seed": seed,
        "train_clips": list(data.train),
        "holdout_clips": list(data.holdout),
        "layout": data.layout.to_dict(),
        "loss_convention": LOSS_CONVENTION,
    }


def run_fit_prior(
    refs: Sequence[str],
    config: FitPriorConfig,
    store: ArtifactStore,
    opts: RunOptions = RunOptions(),
    *,
    on_epoch: EpochCallback | None = None,
) -> tuple[Artifact, bool]:
    """Fit the prior; returns the artifact and whether an identical one was reused."""
    arts = input_artifacts(store, refs)
    data = prepare(_motions(arts), config.holdout)
    plan = store.plan(
        kind="prior",
        name=opts.name or data.layout.profile or "prior",
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config=plan_config(config, data, opts.seed),
        inputs=arts,
    )
    run = start(store, plan, force=opts.force, run_folder=plan.folder_name, resume=opts.resume)
    if isinstance(run, Artifact):
        return run, True
    run_dir = run.run_dir
    assert run_dir is not None
    clips = data.normalised()
    result = train_prior(
        Windows.build(clips, config.train.window),
        config.train,
        seed=opts.seed,
        device=opts.device,
        run_dir=run_dir,
        resume=opts.resume,
        on_epoch=on_epoch,
    )
    train_seconds = run.seconds
    kl = latent_kl(result.model, clips, opts.device)
    prior = _prior(result.model, data, opts.device)
    figs = generation_figures(prior, data, config.figures, opts.seed)
    with run.draft(seed=opts.seed, device=opts.device, force=opts.force) as draft:
        _write_files(draft.file, prior, data, run_dir)
        draft.metrics.update(
            _metrics(
                config, result.history, kl, figs, train_seconds, run.began, result.resumed_from
            )
        )
    return finish(draft)


def _prior(model: MotionCVAE, data: PriorData, device: str) -> Prior:
    mean = torch.from_numpy(data.norm.mean).float().to(device)
    std = torch.from_numpy(data.norm.std).float().to(device)
    return Prior(model, mean, std, data.layout, data.train_frames())


def _write_files(file: Callable[[str], Path], prior: Prior, data: PriorData, run_dir: Path) -> None:
    torch.save(prior.model.state_dict(), file("model.pt"))
    norm = {
        "mean": torch.from_numpy(data.norm.mean),
        "std": torch.from_numpy(data.norm.std),
    }
    torch.save(norm, file("normalisation.pt"))
    torch.save(torch.from_numpy(prior.start_pool).float(), file("start_frames.pt"))
    layout = {**data.layout.to_dict(), "names": data.layout.names, "units": data.layout.units}
    file("layout.json").write_text(json.dumps(layout, indent=2) + "\n", encoding="utf-8")
    copy_tensorboard(run_dir, file)


def _metrics(
    config: FitPriorConfig,
    history: list[dict[str, float]],
    kl: torch.Tensor,
    figs: dict[str, Any],
    train_seconds: float,
    began: float,
    resumed_from: int,
) -> dict[str, Any]:
    final = history[-1]
    return {
        "preset": config.preset,
        "epochs": len(history),
        "resumed_from_epoch": resumed_from,
        "final_losses": {k: final[k] for k in ("loss", "reconstruction", "kl")},
        "beta": config.train.beta,
        "free_bits": config.train.free_bits,
        "loss_convention": LOSS_CONVENTION,
        "scheduled_sampling": config.train.sampling.model_dump(),
        "active_latent_dims": int((kl > ACTIVE_KL).sum()),
        "active_threshold_nats": ACTIVE_KL,
        "latent_kl_per_dim": [round(float(v), 5) for v in kl],
        "generation": figs,
        "train_seconds": round(train_seconds, 2),
        "wall_seconds": round(time.perf_counter() - began, 2),
    }


def load_prior(art: Artifact, device: str = "cpu") -> Prior:
    """The generator of a prior artifact."""
    if art.manifest.kind != "prior":
        raise InputError(f"{art.ref}: a {art.manifest.kind} artifact; expected a prior")
    layout = FeatureLayout.from_dict(
        json.loads(art.file("layout.json").read_text(encoding="utf-8"))
    )
    train = TrainConfig.model_validate(art.manifest.config["train"])
    model = MotionCVAE(layout.dim, train.model)
    weights = load_checkpoint(art.file("model.pt"), label=f"{art.ref}: model.pt")
    try:
        model.load_state_dict(weights)
    except RuntimeError as exc:
        raise InputError(
            f"{art.ref}: model.pt does not fit the recorded model config "
            f"({str(exc).splitlines()[0][:160]})"
        ) from None
    model.to(device).eval()
    norm = load_checkpoint(art.file("normalisation.pt"), label=f"{art.ref}: normalisation.pt")
    pool = load_tensors(art.file("start_frames.pt"), label=f"{art.ref}: start_frames.pt")
    if not isinstance(pool, torch.Tensor) or "mean" not in norm or "std" not in norm:
        raise InputError(f"{art.ref}: normalisation.pt or start_frames.pt has the wrong contents")
    return Prior(
        model,
        norm["mean"].float().to(device),
        norm["std"].float().to(device),
        layout,
        pool.double().numpy(),
    )
