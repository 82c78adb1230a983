"""Warm starts across observation layouts.

A policy trained on one task can start a run on another whose observation adds, drops or
resizes blocks (``--init-from``): e.g. the clock baseline, which walks, warm-starting a
GMP run, whose observation adds the reference frame and its gait preview. The networks'
first layer and the observation normalisers are rebuilt block by block (by the names in
:class:`~gmpctl.locomotion.observations.ObsLayout`): a block of the same name and size
keeps its weights and statistics; a new block's input weights start at zero (so the warm
-started networks act exactly as before until training uses it) and its normaliser
statistics are those of the task's first observations; a dropped block's weights go.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from gmpctl.core.errors import InputError

Blocks = Sequence[Sequence[Any]]  # [(name, size), ...] as policy.json's observation_layout

#: The checkpoint's state dict of each observation group's network.
NETWORKS = {"policy": "actor_state_dict", "critic": "critic_state_dict"}


def policy_layout(path: Path) -> dict[str, Blocks] | None:
    """The observation layout in a policy artifact's ``policy.json`` (None without one)."""
    if not path.is_file():
        return None
    try:
        layout = json.loads(path.read_text(encoding="utf-8"))["observation_layout"]
        return {g: [(str(n), int(k)) for n, k in layout[g]] for g in NETWORKS}
    except (ValueError, KeyError, TypeError):
        raise InputError(f"{path}: no valid observation_layout") from None


def _columns(blocks: Blocks) -> dict[str, range]:
    out, at = {}, 0
    for name, size in blocks:
        out[str(name)] = range(at, at + int(size))
        at += int(size)
    return out


def _width(blocks: Blocks) -> int:
    return sum(int(size) for _, size in blocks)


def new_blocks(source: Mapping[str, Blocks], target: Mapping[str, Blocks]) -> list[str]:
    """The target's policy blocks that the source lacks (by name and size)."""
    have = {(str(n), int(s)) for n, s in source["policy"]}
    return [str(n) for n, s in target["policy"] if (str(n), int(s)) not in have]


def remap_state(
    state: dict[str, Any],
    source: Mapping[str, Blocks],
    target: Mapping[str, Blocks],
    observations: dict[str, torch.Tensor],
    label: str,
) -> dict[str, Any]:
    """``state`` (an rsl-rl checkpoint) with its actor's and critic's inputs rebuilt from
    the ``source`` layout for the ``target`` one; ``observations`` (group -> ``(B, D)``)
    give the new blocks' normaliser statistics."""
    out = dict(state)
    for group, key in NETWORKS.items():
        out[key] = _remap_network(
            dict(state[key]), source[group], target[group], observations[group], label
        )
    return out


def _remap_network(
    net: dict[str, torch.Tensor], source: Blocks, target: Blocks, obs: torch.Tensor, label: str
) -> dict[str, torch.Tensor]:
    n_src, n_tgt = _width(source), _width(target)
    first = next((k for k, v in net.items() if k.endswith("weight") and v.ndim == 2), None)
    norm = [k for k in net if k.rsplit(".", 1)[-1] in ("_mean", "_var", "_std")]
    if first is None or net[first].shape[1] != n_src:
        raise InputError(f"{label}: its networks do not match its observation layout")
    src_cols, tgt_cols = _columns(source), _columns(target)
    keep_src, keep_tgt, fresh = [], [], []
    for name, cols in tgt_cols.items():
        if name in src_cols and len(src_cols[name]) == len(cols):
            keep_src += list(src_cols[name])
            keep_tgt += list(cols)
        else:
            fresh += list(cols)
    weight = net[first].new_zeros(net[first].shape[0], n_tgt)
    weight[:, keep_tgt] = net[first][:, keep_src]
    net[first] = weight
    mean, var = obs[:, fresh].mean(dim=0), obs[:, fresh].var(dim=0, unbiased=False)
    for k in norm:
        old = net[k]
        new = old.new_zeros(old.shape[0], n_tgt)
        new[:, keep_tgt] = old[:, keep_src]
        kind = k.rsplit(".", 1)[-1]
        new[:, fresh] = {"_mean": mean, "_var": var, "_std": var.sqrt()}[kind]
        net[k] = new
    return net
