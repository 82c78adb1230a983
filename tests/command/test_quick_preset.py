"""The issue's acceptance figures on the shipped data (slow: about 5 minutes on 2 cores)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from gmpctl.core.runner import RunOptions
from gmpctl.core.store import ArtifactStore

MOCAP = Path(__file__).resolve().parents[2] / "data" / "mocap"


@pytest.mark.slow
def test_quick_preset_tracks_the_commands(tmp_path: Path) -> None:
    from gmpctl.command.stage import preset_config, run_fit_command
    from gmpctl.prior.stage import FitPriorConfig, run_fit_prior
    from gmpctl.prior.train import preset_config as prior_preset
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    store = ArtifactStore(tmp_path / "store")
    run_retarget(sorted(str(p) for p in MOCAP.glob("*.bvh")), RetargetConfig(), store, workers=2)
    prior_config = FitPriorConfig(train=prior_preset("quick"), holdout=("*FW*",))
    run_fit_prior([], prior_config, store, opts=RunOptions(seed=0))
    began = time.perf_counter()
    art, _ = run_fit_command(None, preset_config("quick", "backprop", "unitree_g1"), store)
    assert time.perf_counter() - began < 15 * 60
    m = art.manifest.metrics
    assert m["tracking_targets_met"], m["tracking"]
    vx = {k: v["achieved_mean"] for k, v in m["tracking"].items() if v["component"] == "vx"}
    assert vx["vx=1.5,vy=0,yaw=0"] - vx["vx=0,vy=0,yaw=0"] > 1.2
