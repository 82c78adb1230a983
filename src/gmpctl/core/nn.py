"""Small network builders shared by the stages' models."""

from __future__ import annotations

from torch import nn


def mlp(inputs: int, hidden: tuple[int, ...], outputs: int) -> nn.Sequential:
    """Linear layers of ``hidden`` sizes with ELU between them, then a linear output."""
    layers: list[nn.Module] = []
    size = inputs
    for width in hidden:
        layers += [nn.Linear(size, width), nn.ELU()]
        size = width
    layers.append(nn.Linear(size, outputs))
    return nn.Sequential(*layers)
