"""``gmpctl fit-command``: a prior artifact -> the command encoder that steers it."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from gmpctl.cli.config_file import resolve_config
from gmpctl.cli.options import (
    DEFAULT_STORE_PATH,
    ConfigOpt,
    DeviceOpt,
    ForceOpt,
    JsonOpt,
    NameOpt,
    PresetOpt,
    ResumeOpt,
    SeedOpt,
    StoreOpt,
    TorchThreadsOpt,
    input_ref,
    set_torch_threads,
)
from gmpctl.cli.output import Output, artifact_result
from gmpctl.cli.progress import progress
from gmpctl.core.device import check_device_spec
from gmpctl.core.errors import InputError

_METHODS = ("backprop", "ppo")


def _num(value: Any, fmt: str = ".3f") -> str:
    return "n/a" if value is None else format(value, fmt)


def _table(m: dict[str, Any]) -> Table:
    table = Table(
        "command",
        "scored",
        "MAE (1 s avg)",
        "MAE per frame",
        "achieved mean",
        title=f"fit-command ({m['method']}, {m['preset']}, {m['iterations']} iterations)",
    )
    for label, r in m["tracking"].items():
        table.add_row(
            label, r["component"], _num(r["mae"]), _num(r["mae_frame"]), _num(r["achieved_mean"])
        )
    return table


def fit_command(
    prior: Annotated[str | None, input_ref("Prior artifact to steer")] = None,
    preset: PresetOpt = "quick",
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="backprop (through decoder rollouts; the default, better measured) or ppo "
            "(rsl-rl PPO, the paper's).",
        ),
    ] = "backprop",
    iterations: Annotated[
        int | None, typer.Option("--iterations", min=1, help="Override the preset's iterations.")
    ] = None,
    resume: ResumeOpt = False,
    name: NameOpt = None,
    config_file: ConfigOpt = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    device: DeviceOpt = "cpu",
    seed: SeedOpt = 0,
    threads: TorchThreadsOpt = 1,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Fit the command encoder f(c, m) -> z that makes the frozen prior follow velocity
    commands (vx, vy, yaw rate).

    Trains on a batched kinematic environment made of the prior's decoder, with PPO
    (rsl-rl) or by back-propagating through decoder rollouts, then measures tracking
    (10 s per command after 1 s settling) and naturalness (JFID at 0.5/1.0/1.5 m/s
    against the unconditioned prior). Writes a command artifact with a tracking plot;
    checkpoints and TensorBoard logs go to <store>/runs/fit-command/.
    """
    from gmpctl.command import FitCommandConfig, preset_config, run_fit_command, training_profile
    from gmpctl.core.device import resolve_device
    from gmpctl.core.runner import RunOptions
    from gmpctl.core.store import ArtifactStore

    out = Output(as_json)
    set_torch_threads(threads)
    check_device_spec(device)
    if method not in _METHODS:
        raise InputError(f"--method {method!r}: expected one of {', '.join(_METHODS)}")
    arts = ArtifactStore(store)
    flags: dict[str, Any] = {method: {"iterations": iterations}} if iterations else {}
    base = preset_config(preset, method, training_profile(arts, prior))  # type: ignore[arg-type]
    config = resolve_config(
        FitCommandConfig, config_file, flags, "fit-command", base.model_dump(mode="json")
    )
    total = (config.ppo if method == "ppo" else config.backprop).iterations
    with progress(out, "fit-command", total, _describe) as on_iteration:
        art, reused = run_fit_command(
            prior,
            config,
            arts,
            opts=RunOptions(
                seed=seed, device=resolve_device(device), force=force, resume=resume, name=name
            ),
            on_iteration=on_iteration,
        )
    m: dict[str, Any] = dict(art.manifest.metrics)
    payload = {
        **artifact_result(art, reused),
        **{k: m[k] for k in ("preset", "method", "iterations", "tracking_targets_met")},
        "tracking": m["tracking"],
        "naturalness": m["naturalness"],
        "wall_seconds": m["wall_seconds"],
    }

    def human(con: Console) -> None:
        con.print(_table(m))
        nat = m["naturalness"]
        con.print(
            f"JFID command {_num(nat['JFID_command'], '.4g')} vs prior "
            f"{_num(nat['JFID_prior'], '.4g')} (ratio {_num(nat['ratio_command_to_prior'], '.2f')})"
        )
        note = " (reused; --force recomputes)" if reused else ""
        con.print(f"{art.ref}  {m['wall_seconds']} s{note}")
        con.print(f"  {art.path}")

    out.result(payload, human)


def _describe(record: dict[str, float]) -> str:
    skip = ("iteration", "steps_per_s")
    return "  ".join(f"{k} {v:.3g}" for k, v in record.items() if k not in skip)
