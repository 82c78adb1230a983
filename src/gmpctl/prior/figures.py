"""The generation figures of a prior: stability, base-speed drift, latent divergence and
naturalness (JFID) of long auto-regressive rollouts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.features import MIN_STD, FeatureLayout, features_to_motion
from gmpctl.core.motion import Motion
from gmpctl.prior.model import MotionCVAE
from gmpctl.prior.sampling import generate

FloatArray = npt.NDArray[np.float64]

#: Joint limits are widened by this fraction of each joint's range for the stability check.
LIMIT_MARGIN = 0.05

#: Slack (feature units) of the training-range check, so that features constant in the
#: training data (e.g. the base keypoint's offset, 0) count as in range up to the
#: normalisation floor.
RANGE_TOLERANCE = MIN_STD


class FigureConfig(BaseModel):
    """How the generation figures are measured."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    rollouts: int = Field(default=64, ge=2, description="Rollouts from random start frames.")
    frames: int = Field(default=1000, ge=10, description="Frames per rollout (50 fps: 20 s).")
    temperature: float = Field(default=1.0, ge=0, description="Latent sampling temperature.")
    edge_frames: int = Field(
        default=200, ge=1, description="Frames at the start and end compared for drift."
    )
    divergence_starts: int = Field(
        default=16, ge=1, description="Start frames for the latent-divergence figure."
    )


@dataclass(frozen=True)
class Prior:
    """A trained prior ready to generate: model, normalisation, layout, start-frame pool."""

    model: MotionCVAE
    mean: torch.Tensor
    std: torch.Tensor
    layout: FeatureLayout
    start_pool: FloatArray

    def rollouts(
        self, n: int, frames: int, *, temperature: float, seed: int, starts: Sequence[int] = ()
    ) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """``(n, frames, D)`` raw features and the ``(n,)`` start indices into the pool."""
        gen = torch.Generator().manual_seed(seed)
        if starts:
            index = torch.as_tensor(list(starts), dtype=torch.long)
        else:
            index = torch.randint(0, self.start_pool.shape[0], (n,), generator=gen)
        start = torch.from_numpy(self.start_pool[index.numpy()]).float()
        out = generate(
            self.model, self.mean, self.std, start, frames, temperature=temperature, generator=gen
        )
        return out.double().cpu().numpy(), index.numpy().astype(np.int64)


def to_motions(features: FloatArray, layout: FeatureLayout, label: str = "sample") -> list[Motion]:
    """One motion per finite rollout of ``(R, T, D)`` features."""
    return [
        features_to_motion(f, layout, metadata={"source": f"{label}{i}"})
        for i, f in enumerate(features)
        if np.isfinite(f).all()
    ]


def stability(
    features: FloatArray,
    layout: FeatureLayout,
    limits: tuple[FloatArray, FloatArray],
    train_range: tuple[FloatArray, FloatArray],
) -> dict[str, Any]:
    """NaN count, joint samples within widened limits, feature means within training range."""
    finite = np.isfinite(features)
    lower, upper = limits
    margin = LIMIT_MARGIN * (upper - lower)
    q = features[..., layout.slices["q"]]
    inside = (q >= lower - margin) & (q <= upper + margin)
    means = np.nanmean(np.where(finite, features, np.nan), axis=1)
    lo, hi = train_range
    in_range = (means >= lo - RANGE_TOLERANCE) & (means <= hi + RANGE_TOLERANCE)
    return {
        "nan_values": int((~finite).sum()),
        "rollouts_with_nan": int((~finite.all(axis=(1, 2))).sum()),
        "joint_within_limits_5pct": float(inside.mean()),
        "feature_mean_in_train_range": float(in_range.mean()),
    }


def base_speed(features: FloatArray, layout: FeatureLayout) -> FloatArray:
    """``(R, T)`` horizontal base speed, m/s."""
    v = features[..., layout.slices["v_base"]]
    speed: FloatArray = np.linalg.norm(v[..., :2], axis=-1)
    return speed


def speed_drift(features: FloatArray, layout: FeatureLayout, edge: int) -> dict[str, float]:
    """Mean horizontal base speed over the first and last ``edge`` frames, and the change."""
    speed = base_speed(features, layout)
    first, last = float(np.nanmean(speed[:, :edge])), float(np.nanmean(speed[:, -edge:]))
    return {"first_m_s": first, "last_m_s": last, "drift_m_s": last - first}


def latent_divergence(prior: Prior, config: FigureConfig, seed: int) -> dict[str, Any]:
    """RMS joint-angle difference (rad) between two rollouts from the same start frame
    with different latent samples, at 1 s, 5 s and the full horizon (mean over starts)."""
    gen = torch.Generator().manual_seed(seed + 7)
    picks = torch.randint(0, prior.start_pool.shape[0], (config.divergence_starts,), generator=gen)
    starts = [int(i) for i in picks for _ in range(2)]
    feats, _ = prior.rollouts(
        len(starts), config.frames, temperature=config.temperature, seed=seed + 11, starts=starts
    )
    q = feats[..., prior.layout.slices["q"]]
    diff = np.sqrt(np.mean((q[0::2] - q[1::2]) ** 2, axis=-1))
    fps = prior.layout.fps
    marks = {"1s": int(fps), "5s": int(5 * fps), "end": config.frames - 1}
    return {
        "joint_rms_rad": {
            k: float(np.nanmean(diff[:, min(t, config.frames - 1)])) for k, t in marks.items()
        },
        "random_frame_pairs_rms_rad": _random_pair_rms(prior, gen),
        "starts": config.divergence_starts,
        "note": "two latent samples per start frame; temperature as configured; "
        "random_frame_pairs: two random training frames, for scale",
    }


def _random_pair_rms(prior: Prior, gen: torch.Generator, pairs: int = 1000) -> float:
    """Mean RMS joint-angle difference (rad) of random pairs of training frames."""
    picks = torch.randint(0, prior.start_pool.shape[0], (2, pairs), generator=gen).numpy()
    q = prior.start_pool[:, prior.layout.slices["q"]]
    return float(np.sqrt(np.mean((q[picks[0]] - q[picks[1]]) ** 2, axis=-1)).mean())


def jfid(evaluated: Sequence[Motion], reference: Sequence[Motion]) -> float:
    """JFID as ``gmpctl eval`` computes it (:func:`gmpctl.metrics.suite.evaluate_motion`)."""
    from gmpctl.metrics.suite import evaluate_motion

    return float(evaluate_motion(evaluated, reference, metrics={"fid"})["JFID"])


def naturalness(
    features: FloatArray,
    layout: FeatureLayout,
    train: Sequence[Motion],
    holdout: Sequence[Motion],
    edge: int,
) -> dict[str, Any]:
    """JFID of the rollouts (all frames, first and last ``edge`` frames) against the
    training clips, and of the held-aside real clips against the same training clips."""
    motions = to_motions(features, layout)
    if not motions:
        return {"JFID_generated": None, "JFID_holdout_real": None}
    first = [m.slice(0, edge) for m in motions]
    last = [m.slice(-edge, None) for m in motions]
    result: dict[str, Any] = {
        "JFID_generated": jfid(motions, train),
        "JFID_generated_first": jfid(first, train),
        "JFID_generated_last": jfid(last, train),
        "JFID_holdout_real": jfid(list(holdout), train) if holdout else None,
        "reference": "training clips of the prior (held-aside clips excluded)",
    }
    if result["JFID_holdout_real"]:
        result["ratio_generated_to_holdout"] = (
            result["JFID_generated"] / result["JFID_holdout_real"]
        )
    return result
