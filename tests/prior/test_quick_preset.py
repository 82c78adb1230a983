"""The issue's acceptance figures on the shipped data (slow: about 3 minutes on 2 cores)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from gmpctl.core.runner import RunOptions
from gmpctl.core.store import ArtifactStore
from gmpctl.prior.stage import FitPriorConfig, run_fit_prior
from gmpctl.prior.train import preset_config

MOCAP = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.mark.slow
def test_quick_preset_meets_the_acceptance_figures(tmp_path: Path) -> None:
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    store = ArtifactStore(tmp_path / "store")
    files = sorted(str(p) for p in MOCAP.glob("*.bvh"))
    run_retarget(files, RetargetConfig(), store, workers=2)
    config = FitPriorConfig(preset="quick", train=preset_config("quick"), holdout=("*FW*",))
    began = time.perf_counter()
    art, _ = run_fit_prior([], config, store, opts=RunOptions(seed=0))
    assert time.perf_counter() - began < 600
    m = art.manifest.metrics
    gen = m["generation"]
    assert gen["rollouts"] == 64 and gen["frames"] == 1000
    assert gen["stability"]["nan_values"] == 0
    assert gen["stability"]["joint_within_limits_5pct"] >= 0.99
    assert gen["stability"]["feature_mean_in_train_range"] >= 0.97
    assert m["active_latent_dims"] >= 4
    assert gen["latent_divergence"]["joint_rms_rad"]["1s"] > 0.01
    nat = gen["naturalness"]
    assert nat["JFID_generated"] <= 2.0 * nat["JFID_holdout_real"]
