"""The one way gmpctl reads a checkpoint or a weights file: tensors and plain containers
only (``torch.load(weights_only=True)``), so that no code in a file, however crafted,
can run; and the one way an rsl-rl runner is restored from such a file (never through
the runners' own ``load``, which unpickles)."""

from __future__ import annotations

import pickle
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from gmpctl.core.errors import InputError


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return (text.splitlines()[0] if text else type(exc).__name__)[:160]


def load_tensors(path: Path, device: str = "cpu", label: str | None = None) -> Any:
    """Whatever tensor or container of tensors ``path`` holds, read as tensors only."""
    return load_checkpoint(path, device, label, expect_dict=False)


def load_checkpoint(
    path: Path, device: str = "cpu", label: str | None = None, *, expect_dict: bool = True
) -> Any:
    """The dict in ``path``, read as tensors only; anything else is an
    :class:`~gmpctl.core.errors.InputError` naming ``label`` (default: the path)."""
    name = label or str(path)
    try:
        state = torch.load(path, weights_only=True, map_location=device)
    except (
        pickle.UnpicklingError,
        RuntimeError,
        EOFError,
        ValueError,
        TypeError,
        struct.error,
    ) as exc:
        raise InputError(f"{name}: not a tensor-only checkpoint ({_first_line(exc)})") from None
    except OSError as exc:
        raise InputError(f"{name}: cannot read: {exc.strerror or _first_line(exc)}") from None
    if expect_dict and not isinstance(state, dict):
        raise InputError(f"{name}: expected a dict of state dicts, found {type(state).__name__}")
    return state


def resume_runner(runner: Any, path: Path, device: str) -> dict[str, Any]:
    """Restore an rsl-rl ``OnPolicyRunner`` (or amp-rsl-rl's ``AMPOnPolicyRunner``) from
    a checkpoint its ``save`` wrote, read by :func:`load_checkpoint`; returns its
    ``infos``."""
    state = load_checkpoint(path, device)
    alg = runner.alg
    try:
        if hasattr(alg, "discriminator"):  # amp-rsl-rl: its models one by one
            alg.actor.load_state_dict(state["actor_state_dict"])
            alg.critic.load_state_dict(state["critic_state_dict"])
            alg.discriminator.load_state_dict(state["discriminator_state_dict"])
            alg.optimizer.load_state_dict(state["optimizer_state_dict"])
        else:
            alg.load(state, None, True)
        runner.current_learning_iteration = int(state["iter"])
        infos = dict(state["infos"])
    except (KeyError, RuntimeError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: not a checkpoint of this run ({_first_line(exc)})") from None
    return infos


def init_weights(
    runner: Any,
    path: Path,
    device: str,
    adapt: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> None:
    """Start an rsl-rl ``OnPolicyRunner``'s actor and critic (observation normalisers
    included) from the checkpoint ``path``; the optimiser and iteration stay fresh.
    ``adapt`` rewrites the checkpoint's state first (e.g. for another observation
    layout)."""
    state = load_checkpoint(path, device)
    alg = runner.alg
    if hasattr(alg, "discriminator"):
        raise InputError(f"{path}: warm starts are not supported for the AMP runner")
    if adapt is not None:
        state = adapt(state)
    try:
        alg.load(state, {"actor": True, "critic": True}, True)
    except (KeyError, RuntimeError, TypeError, ValueError) as exc:
        raise InputError(
            f"{path}: its networks do not fit this task ({_first_line(exc)})"
        ) from None
