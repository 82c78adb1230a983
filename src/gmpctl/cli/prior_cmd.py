"""``gmpctl fit-prior``: motion artifacts -> the generative motion prior (CVAE)."""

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


def _figure_rows(m: dict[str, Any]) -> list[tuple[str, str]]:
    gen = m["generation"]
    st, dr, nat = gen["stability"], gen["speed_drift"], gen["naturalness"]
    div = gen["latent_divergence"]["joint_rms_rad"]
    holdout = nat.get("JFID_holdout_real")
    return [
        (
            "final loss (rec / KL)",
            f"{m['final_losses']['reconstruction']:.4f} / {m['final_losses']['kl']:.3f} nats",
        ),
        ("active latent dims", f"{m['active_latent_dims']} of {len(m['latent_kl_per_dim'])}"),
        ("NaN values", str(st["nan_values"])),
        ("joints within limits +5%", f"{100 * st['joint_within_limits_5pct']:.2f}%"),
        ("feature means in train range", f"{100 * st['feature_mean_in_train_range']:.2f}%"),
        ("base speed first -> last", f"{dr['first_m_s']:.3f} -> {dr['last_m_s']:.3f} m/s"),
        ("latent divergence 1 s / end", f"{div['1s']:.3f} / {div['end']:.3f} rad RMS"),
        ("JFID generated (20 s)", _num(nat.get("JFID_generated"))),
        ("JFID held-aside real clips", _num(holdout)),
    ]


def _num(value: Any) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _table(m: dict[str, Any]) -> Table:
    table = Table("figure", "value", title=f"fit-prior ({m['preset']}, {m['epochs']} epochs)")
    for row in _figure_rows(m):
        table.add_row(*row)
    return table


def fit_prior(
    inputs: Annotated[list[str] | None, input_ref("Motion artifacts to fit on", "[REF]...")] = None,
    preset: PresetOpt = "quick",
    epochs: Annotated[
        int | None, typer.Option("--epochs", min=1, help="Override the preset's epochs.")
    ] = None,
    holdout: Annotated[
        list[str] | None,
        typer.Option(
            "--holdout",
            help="Hold clips matching this glob pattern (and their mirrors) out of "
            "training; they give the naturalness baseline (repeatable).",
            show_default=False,
        ),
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
    """Fit the generative motion prior (CVAE) on motion artifacts.

    Trains p(m_t+1 | m_t) with scheduled sampling, then measures 64 auto-regressive
    rollouts of 20 s: NaN, joint limits, feature ranges, base-speed drift, latent
    divergence and JFID against the training clips (and of held-aside clips). Writes a
    prior artifact; checkpoints and TensorBoard logs go to <store>/runs/fit-prior/.
    """
    from gmpctl.core.device import resolve_device
    from gmpctl.core.runner import RunOptions
    from gmpctl.core.store import ArtifactStore
    from gmpctl.prior import FitPriorConfig, preset_config, run_fit_prior

    out = Output(as_json)
    set_torch_threads(threads)
    check_device_spec(device)
    base = FitPriorConfig(preset=preset, train=preset_config(preset)).model_dump(mode="json")
    flags: dict[str, Any] = {"train": {"epochs": epochs}} if epochs else {}
    if holdout:
        flags["holdout"] = list(holdout)
    config = resolve_config(FitPriorConfig, config_file, flags, "fit-prior", base)
    train = config.train
    torch_device = resolve_device(device)
    with progress(out, "fit-prior", train.epochs, _describe, offset=1) as on_epoch:
        art, reused = run_fit_prior(
            inputs or [],
            config,
            ArtifactStore(store),
            opts=RunOptions(seed=seed, device=torch_device, force=force, resume=resume, name=name),
            on_epoch=on_epoch,
        )
    m: dict[str, Any] = dict(art.manifest.metrics)
    payload = {
        **artifact_result(art, reused),
        **{k: m[k] for k in ("preset", "epochs", "final_losses", "active_latent_dims")},
        "generation": m["generation"],
        "wall_seconds": m["wall_seconds"],
    }

    def human(con: Console) -> None:
        con.print(_table(m))
        note = " (reused; --force recomputes)" if reused else ""
        con.print(f"{art.ref}  {m['wall_seconds']} s{note}")
        con.print(f"  {art.path}")

    out.result(payload, human)


def _describe(record: dict[str, float]) -> str:
    return (
        f"rec {record['reconstruction']:.4f}  KL {record['kl']:.3f}  "
        f"p_ss {record['p_sample']:.2f}  lr {record['lr']:.1e}"
    )
