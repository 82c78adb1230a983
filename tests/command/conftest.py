"""A tiny prior on two real retargeted clips, shared by the command-encoder tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from gmpctl.core.store import Artifact, ArtifactStore

MOCAP = Path(__file__).resolve().parents[2] / "data" / "mocap"
CLIPS = ("100style_Neutral_FW_first1200.bvh", "cmu_daz_07_03.bvh")


@pytest.fixture(scope="session")
def prior_store(tmp_path_factory: pytest.TempPathFactory) -> tuple[ArtifactStore, Artifact]:
    """A store with the two clips retargeted and a small prior (latent 8) fitted on them."""
    from gmpctl.prior.figures import FigureConfig
    from gmpctl.prior.model import ModelConfig
    from gmpctl.prior.stage import FitPriorConfig, run_fit_prior
    from gmpctl.prior.train import preset_config
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    store = ArtifactStore(tmp_path_factory.mktemp("command") / "store")
    run_retarget([str(MOCAP / c) for c in CLIPS], RetargetConfig(), store, workers=2)
    config = FitPriorConfig(
        train=preset_config("quick", epochs=12, model=ModelConfig(latent_dim=8, hidden=(128, 128))),
        figures=FigureConfig(rollouts=4, frames=100, edge_frames=20, divergence_starts=2),
    )
    art, _ = run_fit_prior([], config, store, seed=0)
    return store, art
