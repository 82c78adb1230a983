"""Warm starts across observation layouts against hand-built networks."""

from __future__ import annotations

import json

import pytest
import torch

from gmpctl.core.errors import InputError
from gmpctl.locomotion.warm_start import new_blocks, policy_layout, remap_state

SOURCE = {"policy": [("a", 2), ("b", 1)], "critic": [("a", 2), ("b", 1), ("p", 1)]}
TARGET = {"policy": [("a", 2), ("c", 3), ("b", 1)], "critic": [("a", 2), ("c", 3), ("b", 1)]}


def _net(width: int, seed: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "obs_normalizer._mean": torch.randn(1, width, generator=g),
        "obs_normalizer._var": torch.rand(1, width, generator=g) + 0.5,
        "obs_normalizer._std": torch.rand(1, width, generator=g) + 0.5,
        "obs_normalizer.count": torch.tensor(1000),
        "distribution.std_param": torch.ones(2),
        "mlp.0.weight": torch.randn(4, width, generator=g),
        "mlp.0.bias": torch.randn(4, generator=g),
    }


def _first_layer(net: dict[str, torch.Tensor], x: torch.Tensor) -> torch.Tensor:
    z = (x - net["obs_normalizer._mean"]) / (net["obs_normalizer._std"] + 0.01)
    return z @ net["mlp.0.weight"].T + net["mlp.0.bias"]


def test_shared_blocks_keep_their_weights_and_new_ones_start_silent() -> None:
    state = {"actor_state_dict": _net(3, 0), "critic_state_dict": _net(4, 1), "iter": 7}
    obs = {"policy": torch.randn(64, 6) * 3 + 1, "critic": torch.randn(64, 6)}
    out = remap_state(state, SOURCE, TARGET, obs, "init.pt")
    actor, critic = out["actor_state_dict"], out["critic_state_dict"]
    assert out["iter"] == 7 and actor["mlp.0.weight"].shape == (4, 6)
    # a and b keep their columns (b moves from column 2 to 5); c's weights are zero
    torch.testing.assert_close(
        actor["mlp.0.weight"][:, [0, 1, 5]], state["actor_state_dict"]["mlp.0.weight"]
    )
    assert actor["mlp.0.weight"][:, 2:5].abs().sum() == 0
    # so the rebuilt actor acts as before on the shared inputs, whatever c holds
    x = torch.randn(5, 6)
    before = _first_layer(state["actor_state_dict"], x[:, [0, 1, 5]])
    torch.testing.assert_close(_first_layer(actor, x), before)
    # c's normaliser statistics come from the task's observations; a's and b's are kept
    torch.testing.assert_close(actor["obs_normalizer._mean"][0, 2:5], obs["policy"][:, 2:5].mean(0))
    var = obs["policy"][:, 2:5].var(0, unbiased=False)
    torch.testing.assert_close(actor["obs_normalizer._var"][0, 2:5], var)
    torch.testing.assert_close(actor["obs_normalizer._std"][0, 2:5], var.sqrt())
    torch.testing.assert_close(
        actor["obs_normalizer._mean"][0, [0, 1, 5]],
        state["actor_state_dict"]["obs_normalizer._mean"][0],
    )
    assert actor["obs_normalizer.count"] == 1000
    # the critic's dropped block p goes
    torch.testing.assert_close(
        critic["mlp.0.weight"][:, [0, 1, 5]], state["critic_state_dict"]["mlp.0.weight"][:, :3]
    )
    assert new_blocks(SOURCE, TARGET) == ["c"]


def test_a_network_that_does_not_match_its_layout_is_an_input_error() -> None:
    state = {"actor_state_dict": _net(5, 0), "critic_state_dict": _net(4, 1)}
    obs = {"policy": torch.zeros(2, 6), "critic": torch.zeros(2, 6)}
    with pytest.raises(InputError, match=r"init\.pt: its networks do not match"):
        remap_state(state, SOURCE, TARGET, obs, "init.pt")


def test_policy_layout_reads_policy_json(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "policy.json"
    assert policy_layout(path) is None
    path.write_text(
        json.dumps({"observation_layout": {"policy": [["a", 2]], "critic": [["a", 2]]}})
    )
    assert policy_layout(path) == {"policy": [("a", 2)], "critic": [("a", 2)]}
    path.write_text(json.dumps({"observation_layout": {"policy": "x"}}))
    with pytest.raises(InputError, match="no valid observation_layout"):
        policy_layout(path)
