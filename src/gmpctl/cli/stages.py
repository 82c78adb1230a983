"""The pipeline stages as commands. Stages not built yet say so and exit non-zero."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

import typer

from gmpctl.cli.options import (
    DEFAULT_STORE_PATH,
    DeviceOpt,
    ForceOpt,
    JsonOpt,
    ProfileOpt,
    SeedOpt,
    StoreOpt,
)
from gmpctl.cli.output import Output
from gmpctl.core.device import check_device_spec
from gmpctl.core.errors import NotImplementedYet

Inputs = Annotated[
    list[str] | None, typer.Argument(help="Input files or artifact refs.", show_default=False)
]

_PENDING = {
    "train": "Train the PPO locomotion policy guided by the frozen prior",
}


def _pending(command: str):  # type: ignore[no-untyped-def]
    def run(
        inputs: Inputs = None,
        profile: ProfileOpt = "unitree_g1",
        store: StoreOpt = DEFAULT_STORE_PATH,
        device: DeviceOpt = "auto",
        seed: SeedOpt = 0,
        force: ForceOpt = False,
        as_json: JsonOpt = False,
    ) -> None:
        Output(as_json)
        check_device_spec(device)
        raise NotImplementedYet(f"gmpctl {command}: not implemented yet")

    run.__doc__ = f"{_PENDING[command]} (not implemented yet)."
    return run


#: Pipeline order, as listed by ``gmpctl --help``.
_ORDER = ("retarget", "fit-prior", "fit-command", "train", "eval", "play")


def register(app: typer.Typer) -> None:
    """Add every stage command to ``app``, built or not, in pipeline order."""
    from gmpctl.cli.command_cmd import fit_command
    from gmpctl.cli.eval_cmd import eval_
    from gmpctl.cli.play_cmd import play
    from gmpctl.cli.prior_cmd import fit_prior
    from gmpctl.cli.retarget_cmd import retarget

    built: dict[str, Callable[..., None]] = {
        "retarget": retarget,
        "fit-prior": fit_prior,
        "fit-command": fit_command,
        "eval": eval_,
        "play": play,
    }
    for command in _ORDER:
        if command in built:
            app.command(command)(built[command])
        else:
            app.command(command, help=_pending(command).__doc__)(_pending(command))
