"""Every config file shipped in configs/ validates against its stage's settings, so a README
command that names one does not fail on a renamed or removed field."""

from __future__ import annotations

from pathlib import Path

import pytest

from gmpctl.cli.config_file import read_toml, resolve_config
from gmpctl.command import FitCommandConfig, preset_config
from gmpctl.locomotion.stage import TrainStageConfig
from gmpctl.prior import FitPriorConfig

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.toml"))


def test_the_repo_ships_train_and_prior_configs() -> None:
    names = {p.name for p in CONFIGS}
    assert {"g1_clock.toml", "g1_none.toml", "g1_walk_preview.toml"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_a_shipped_config_validates(path: Path) -> None:
    data = read_toml(path)
    if "train" in data:  # a fit-prior config
        config = resolve_config(FitPriorConfig, path, {})
        assert config.model_dump()
        return
    if "backprop" in data or "reward" in data:  # a fit-command config
        base = preset_config("quick", "backprop", "unitree_g1").model_dump(mode="json")
        command = resolve_config(FitCommandConfig, path, {}, base=base)
        assert command.backprop.posterior_weight == data["backprop"]["posterior_weight"]
        return
    config = resolve_config(TrainStageConfig, path, {}, base={"profile": "unitree_g1"})
    assert config.task.model_dump() and config.ppo.num_envs > 0
    if path.name == "g1_walk_preview.toml":
        assert config.task.gait_preview == (4, 8, 12, 16)
    if path.name == "g1_none.toml":
        assert config.task.guidance == "none"
