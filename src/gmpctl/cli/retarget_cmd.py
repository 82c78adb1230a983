"""``gmpctl retarget``: human BVH motion capture -> robot motion artifact."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from gmpctl.cli.config_file import resolve_config
from gmpctl.cli.options import (
    DEFAULT_PROFILE,
    DEFAULT_STORE_PATH,
    DeviceOpt,
    ForceOpt,
    JsonOpt,
    NameOpt,
    ProfileOpt,
    SeedOpt,
    StoreOpt,
)
from gmpctl.cli.output import Output, artifact_result
from gmpctl.core.device import check_device_spec

_COLUMNS = (
    ("frames", "frames", "{:d}"),
    ("skate", "foot_skate", "{:.3f}"),
    ("src skate", "source_foot_skate", "{:.3f}"),
    ("float", "float", "{:.4f}"),
    ("penetr.", "penetration", "{:.4f}"),
    ("limits", "joint_limit_violations", "{:d}"),
    ("bone cos", "bone_cosine", "{:.3f}"),
    ("acc RMS", "smoothness", "{:.1f}"),
)


def _table(per_clip: dict[str, dict[str, Any]]) -> Table:
    table = Table("clip", *(c[0] for c in _COLUMNS), title="retarget quality (m, m/s, rad/s^2)")
    table.add_column("gates")
    for clip, q in per_clip.items():
        gates = ", ".join(f.split(" ", 1)[0] for f in q.get("flags", [])) or "ok"
        table.add_row(clip, *(_fmt(fmt, q[key]) for _, key, fmt in _COLUMNS), gates)
    return table


def _fmt(fmt: str, value: Any) -> str:
    from gmpctl.retarget import scalar

    number = scalar(value)
    return fmt.format(int(number)) if fmt == "{:d}" else fmt.format(number)


def _overrides(alpha: float | None, beta: float | None, gamma: float | None) -> dict[str, Any]:
    solver = {
        k: v for k, v in {"alpha": alpha, "beta": beta, "gamma": gamma}.items() if v is not None
    }
    return {"solver": solver} if solver else {}


def retarget(
    inputs: Annotated[list[str], typer.Argument(help="BVH files or glob patterns.")],
    profile: ProfileOpt = DEFAULT_PROFILE,
    skeleton: Annotated[
        str | None,
        typer.Option("--skeleton", help="Skeleton profile name or file (default: detect)."),
    ] = None,
    mirror: Annotated[
        bool, typer.Option("--mirror/--no-mirror", help="Also retarget each clip's mirror.")
    ] = True,
    workers: Annotated[
        int,
        typer.Option(
            "--workers", min=0, help="Worker processes; 0 = one per CPU core (at most 8)."
        ),
    ] = 0,
    name: NameOpt = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", help="TOML file with \\[preprocess] and \\[solver] tables (see README)."
        ),
    ] = None,
    alpha: Annotated[float | None, typer.Option(help="Weight of the bone-direction term.")] = None,
    beta: Annotated[float | None, typer.Option(help="Weight of the foot-contact term.")] = None,
    gamma: Annotated[float | None, typer.Option(help="Weight of the smoothness term.")] = None,
    strict: Annotated[
        bool,
        typer.Option(
            "--strict",
            help="Exit 2, committing nothing, if any clip misses a quality gate (see README).",
        ),
    ] = False,
    store: StoreOpt = DEFAULT_STORE_PATH,
    device: DeviceOpt = "cpu",
    seed: SeedOpt = 0,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Retarget human BVH motion capture to the robot (the paper's optimisation).

    Minimises alpha*L_vec + beta*L_foot + gamma*L_smo over the whole clip with
    Levenberg-Marquardt, joint limits as hard bounds and the feet kept above the floor.
    Writes one motion artifact with an MCAP log per clip (and mirror).
    """
    from gmpctl.core.runner import RunOptions
    from gmpctl.core.store import ArtifactStore
    from gmpctl.retarget import RetargetConfig, run_retarget

    out = Output(as_json)
    check_device_spec(device)
    overrides = {
        "profile": profile,
        "skeleton": skeleton,
        "mirror": mirror,
        **_overrides(alpha, beta, gamma),
    }
    cfg = resolve_config(RetargetConfig, config, overrides)
    n_workers = workers or min(os.cpu_count() or 1, 8)

    from rich.progress import Progress

    with Progress(console=out.err, disable=not out.interactive, transient=True) as bar:
        task = bar.add_task("retargeting", total=None)

        def on_clip(res: Any) -> None:
            bar.update(task, advance=res.frames, description=f"retargeted {res.name}")

        art, reused = run_retarget(
            inputs,
            cfg,
            ArtifactStore(store),
            opts=RunOptions(name=name, force=force, seed=seed),
            workers=n_workers,
            on_clip=on_clip,
            strict=strict,
        )
    m: dict[str, Any] = dict(art.manifest.metrics)
    flagged: dict[str, list[str]] = m.get("flagged", {})
    payload = {
        **artifact_result(art, reused),
        "clips": m["clips"],
        "frames": m["frames"],
        "wall_seconds": m["wall_seconds"],
        "frames_per_second": m["frames_per_second"],
        "worst": m["worst"],
        "per_clip": m["per_clip"],
        "flagged": flagged,
    }
    for clip, problems in flagged.items():
        out.warn(f"{clip} misses the quality gates: {'; '.join(problems)}")

    def human(con: Console) -> None:
        con.print(_table(m["per_clip"]))
        note = " (reused; --force recomputes)" if reused else ""
        con.print(f"{art.ref}  {m['frames']} frames, {m['frames_per_second']} frames/s{note}")
        con.print(f"  {art.path}")

    out.result(payload, human)
