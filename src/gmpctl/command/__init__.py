"""Stage 3, `gmpctl fit-command`: the command encoder that steers the frozen prior with
velocity commands.

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``CommandEncoder``, ``follow``, ``commanded_motions``,
``command_profile``, ``load_command``, ``preset_config``, ``run_fit_command``,
``training_profile``, ``command_layout``, ``FitCommandConfig``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "CommandEncoder": "encoder",
    "follow": "encoder",
    "commanded_motions": "evaluable",
    "command_profile": "stage",
    "load_command": "stage",
    "preset_config": "stage",
    "run_fit_command": "stage",
    "training_profile": "stage",
    "command_layout": "stage",
    "FitCommandConfig": "stage",
}
__all__ = [
    "CommandEncoder",
    "FitCommandConfig",
    "command_layout",
    "command_profile",
    "commanded_motions",
    "follow",
    "load_command",
    "preset_config",
    "run_fit_command",
    "training_profile",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.command.encoder import CommandEncoder, follow
    from gmpctl.command.evaluable import commanded_motions
    from gmpctl.command.stage import (
        FitCommandConfig,
        command_layout,
        command_profile,
        load_command,
        preset_config,
        run_fit_command,
        training_profile,
    )
