"""The fit-prior stage on real retargeted clips: artifact contents, reuse, eval hook."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.core.evaluable import EvalOptions, to_evaluable
from gmpctl.core.features import FeatureLayout
from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import FigureConfig
from gmpctl.prior.model import ModelConfig
from gmpctl.prior.stage import FitPriorConfig, load_prior, run_fit_prior
from gmpctl.prior.train import preset_config

TINY = FitPriorConfig(
    preset="quick",
    train=preset_config("quick", epochs=2, model=ModelConfig(latent_dim=4, hidden=(32,))),
    holdout=("*FW*",),
    figures=FigureConfig(rollouts=4, frames=120, edge_frames=40, divergence_starts=2),
)


@pytest.fixture(scope="module")
def prior(motion_store: tuple[ArtifactStore, Artifact]) -> Artifact:
    store, _ = motion_store
    art, reused = run_fit_prior([], TINY, store, opts=RunOptions(seed=0))
    assert not reused
    return art


def test_artifact_records_layout_losses_and_figures(
    prior: Artifact, motion_store: tuple[ArtifactStore, Artifact]
) -> None:
    m = prior.manifest
    assert m.kind == "prior" and m.inputs[0].id == motion_store[1].manifest.id
    assert m.config["preset"] == "quick" and m.config["seed"] == 0
    assert sorted(m.config["holdout_clips"]) == [
        "100style_Neutral_FW_first1200",
        "100style_Neutral_FW_first1200-mirror",
    ]
    assert "free_bits" in m.config["loss_convention"]
    layout = json.loads(prior.file("layout.json").read_text())
    assert layout["dim"] == len(layout["names"]) == FeatureLayout.from_dict(layout).dim
    metrics = m.metrics
    assert set(metrics["final_losses"]) == {"loss", "reconstruction", "kl"}
    assert 0 <= metrics["active_latent_dims"] <= 4
    gen = metrics["generation"]
    assert gen["stability"]["nan_values"] == 0
    assert 0.0 <= gen["stability"]["joint_within_limits_5pct"] <= 1.0
    assert {"first_m_s", "last_m_s", "drift_m_s"} <= set(gen["speed_drift"])
    assert gen["latent_divergence"]["joint_rms_rad"]["end"] > 0
    nat = gen["naturalness"]
    assert nat["JFID_generated"] > 0 and nat["JFID_holdout_real"] > 0
    assert any(f.path.startswith("tensorboard/") for f in m.files)


def test_rerun_reuses_and_holdout_must_match(
    prior: Artifact, motion_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, _ = motion_store
    again, reused = run_fit_prior([], TINY, store, opts=RunOptions(seed=0))
    assert reused and again.manifest.id == prior.manifest.id
    bad = TINY.model_copy(update={"holdout": ("nothing*",)})
    with pytest.raises(InputError, match="--holdout"):
        run_fit_prior([], bad, store, opts=RunOptions(seed=0))


def test_loaded_prior_generates_motion_and_is_evaluable(
    prior: Artifact, motion_store: tuple[ArtifactStore, Artifact]
) -> None:
    store, motion = motion_store
    gen = load_prior(prior)
    feats, _ = gen.rollouts(3, 30, temperature=1.0, seed=5)
    assert feats.shape == (3, 30, gen.layout.dim) and np.isfinite(feats).all()
    result = to_evaluable(store, prior, EvalOptions(seed=0))
    assert result.reference is not None and result.reference.manifest.id == motion.manifest.id
    assert len(result.motions) == 16 and result.motions[0].n_frames == 1000
    assert result.motions[0].metadata["profile"] == "unitree_g1"
    with pytest.raises(InputError, match="expected a prior"):
        load_prior(motion)
