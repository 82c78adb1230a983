"""The options every command shares, declared once."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from gmpctl.core.conventions import DEFAULT_PROFILE as _DEFAULT_PROFILE
from gmpctl.core.paths import DEFAULT_STORE, STORE_ENV
from gmpctl.core.refs import REF_HELP

StoreOpt = Annotated[
    Path,
    typer.Option("--store", envvar=STORE_ENV, help="Artifact store folder.", show_default=True),
]
DEFAULT_STORE_PATH = Path(DEFAULT_STORE)
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print exactly one JSON object on stdout, nothing else.")
]
DeviceOpt = Annotated[
    str, typer.Option("--device", help="Torch device: auto, cpu, cuda or cuda:N.")
]
SeedOpt = Annotated[int, typer.Option("--seed", help="Random seed.")]
ForceOpt = Annotated[
    bool, typer.Option("--force", help="Recompute even if an identical artifact exists.")
]
TorchThreadsOpt = Annotated[
    int,
    typer.Option(
        "--threads",
        min=0,
        help="Torch threads (0: every core). 1 by default: on a shared 2-core machine "
        "torch's worker threads spinning against other processes made fit-prior epochs "
        "5-30x slower.",
    ),
]


def set_torch_threads(threads: int) -> None:
    """Apply ``--threads`` (0: every core) before a torch stage runs."""
    import os

    import torch

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    torch.set_num_threads(threads or max(1, cores or 1))


DEFAULT_PROFILE = _DEFAULT_PROFILE
"""The robot of a call that names none (the one default; stages take theirs from lineage)."""

ProfileOpt = Annotated[
    str, typer.Option("--profile", help="Robot profile name (see `gmpctl profiles ls`) or file.")
]

PresetOpt = Annotated[
    str, typer.Option("--preset", help="Training preset: quick (CPU minutes) or paper.")
]
ResumeOpt = Annotated[
    bool, typer.Option("--resume", help="Continue from the run's newest checkpoint.")
]
NameOpt = Annotated[
    str | None,
    typer.Option("--name", help="Artifact name (default: its input's, or its robot's, name)."),
]
ConfigOpt = Annotated[
    Path | None,
    typer.Option(
        "--config",
        help="TOML file of the stage's settings (README, 'Conventions'): on top of the "
        "defaults and the preset, under the flags given.",
    ),
]


def input_ref(what: str, metavar: str = "[REF]") -> Any:
    """The typer argument of a stage's input artifact(s), the newest when none is given:
    ``what`` says which artifact (e.g. "Prior artifact to steer")."""
    return typer.Argument(
        help=f"{what} (default: the newest): {REF_HELP}.", metavar=metavar, show_default=False
    )
