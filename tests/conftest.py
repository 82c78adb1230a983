"""Shared fixtures: a temporary store and a helper that writes a small artifact."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from gmpctl.core.runner import RunOptions
from gmpctl.core.store import Artifact, ArtifactStore

REPO = Path(__file__).resolve().parents[1]
SAMPLE_MOCAP = REPO / "data" / "mocap"


@pytest.fixture
def store(tmp_path: Path) -> ArtifactStore:
    return ArtifactStore(tmp_path / "store")


def make_artifact(
    store: ArtifactStore,
    name: str = "clip",
    kind: str = "motion",
    config: dict[str, Any] | None = None,
    inputs: list[Artifact] | None = None,
    content: str = "hello",
    force: bool = False,
) -> Artifact:
    plan = store.plan(
        kind=kind,
        name=name,
        stage="test",
        stage_version=1,
        config=config if config is not None else {"a": 1},
        inputs=inputs,
    )
    with store.draft(plan, seed=0, device="cpu", force=force) as draft:
        draft.file("data/payload.txt").write_text(content)
        draft.metrics["frames"] = 3
    assert draft.artifact is not None
    return draft.artifact


@pytest.fixture
def make_art(store: ArtifactStore) -> Callable[..., Artifact]:
    """Write a small artifact into the temporary store."""

    def make(**kw: Any) -> Artifact:
        return make_artifact(store, **kw)

    return make


# --------------------------------------------------------------- trained artifacts

PRIOR_CLIPS = ("100style_Neutral_FW_first1200.bvh", "cmu_daz_07_03.bvh")


@pytest.fixture(scope="session")
def prior_store(tmp_path_factory: pytest.TempPathFactory) -> tuple[ArtifactStore, Artifact]:
    """A store with the two clips retargeted and a small prior (latent 8) fitted on them."""
    from gmpctl.prior.figures import FigureConfig
    from gmpctl.prior.model import ModelConfig
    from gmpctl.prior.stage import FitPriorConfig, run_fit_prior
    from gmpctl.prior.train import preset_config
    from gmpctl.retarget.stage import RetargetConfig, run_retarget

    store = ArtifactStore(tmp_path_factory.mktemp("command") / "store")
    run_retarget([str(SAMPLE_MOCAP / c) for c in PRIOR_CLIPS], RetargetConfig(), store, workers=2)
    config = FitPriorConfig(
        train=preset_config("quick", epochs=12, model=ModelConfig(latent_dim=8, hidden=(128, 128))),
        figures=FigureConfig(rollouts=4, frames=100, edge_frames=20, divergence_starts=2),
    )
    art, _ = run_fit_prior([], config, store, opts=RunOptions(seed=0))
    return store, art


@pytest.fixture(scope="session")
def command_store(prior_store: tuple[ArtifactStore, Artifact]) -> tuple[ArtifactStore, Artifact]:
    """The prior store plus a command encoder briefly trained on it (backprop)."""
    from gmpctl.command.stage import preset_config, run_fit_command

    store, prior = prior_store
    config = preset_config(
        "quick",
        "backprop",
        "unitree_g1",
        backprop={"num_envs": 32, "horizon": 10, "iterations": 6, "checkpoint_every": 3},
        tracking={"rollouts": 3, "seconds": 2.0, "settle_s": 0.5, "naturalness_rollouts": 3},
    )
    art, _ = run_fit_command(prior.ref, config, store, opts=RunOptions(seed=0))
    return store, art
