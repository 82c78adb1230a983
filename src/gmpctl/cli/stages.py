"""The pipeline stages as commands, registered in pipeline order. A part of a stage that
is not built yet raises ``NotImplementedYet`` (exit 1)."""

from __future__ import annotations

from collections.abc import Callable

import typer

#: Pipeline order, as listed by ``gmpctl --help``.
_ORDER = ("retarget", "fit-prior", "fit-command", "train", "eval", "play")


def register(app: typer.Typer) -> None:
    """Add every stage command to ``app`` in pipeline order."""
    from gmpctl.cli.command_cmd import fit_command
    from gmpctl.cli.eval_cmd import eval_
    from gmpctl.cli.play_cmd import play
    from gmpctl.cli.prior_cmd import fit_prior
    from gmpctl.cli.retarget_cmd import retarget
    from gmpctl.cli.train_cmd import train

    built: dict[str, Callable[..., None]] = {
        "retarget": retarget,
        "fit-prior": fit_prior,
        "fit-command": fit_command,
        "train": train,
        "eval": eval_,
        "play": play,
    }
    for command in _ORDER:
        app.command(command)(built[command])
