"""``gmpctl train``: a command artifact -> a PPO locomotion policy in MuJoCo."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from gmpctl.cli.config_file import given, read_toml, resolve_config
from gmpctl.cli.options import (
    DEFAULT_STORE_PATH,
    ConfigOpt,
    DeviceOpt,
    ForceOpt,
    JsonOpt,
    NameOpt,
    SeedOpt,
    StoreOpt,
    input_ref,
)
from gmpctl.cli.output import Output, artifact_result
from gmpctl.cli.progress import progress
from gmpctl.core.device import check_device_spec
from gmpctl.core.errors import InputError

_GUIDANCE = ("gmp", "none", "amp", "clock")
_ANCHORS = ("drift", "reset", "continuous", "interval", "touchdown")


def train(
    ctx: typer.Context,
    command: Annotated[
        str | None, input_ref("Command artifact giving the reference motion")
    ] = None,
    guidance: Annotated[
        str,
        typer.Option(
            "--guidance",
            help="gmp (the paper's), none (pure RL), amp, or clock (pure RL with a fixed "
            "gait clock and its phase rewards).",
        ),
    ] = "gmp",
    no_gait: Annotated[
        bool,
        typer.Option(
            "--no-gait",
            help="Ablation: no gait rewards or gait observation (the stepping signal from the "
            "reference's foot contacts, or the clock's).",
        ),
    ] = False,
    start_from_motion: Annotated[
        float,
        typer.Option(
            "--start-from-motion",
            min=0.0,
            max=1.0,
            help="Share of episodes that start mid-stride from frames of the training motion.",
        ),
    ] = 0.5,
    no_curriculum: Annotated[
        bool,
        typer.Option("--no-curriculum", help="The full forward-command range from the start."),
    ] = False,
    max_iterations: Annotated[
        int, typer.Option("--max-iterations", min=1, help="PPO iterations.")
    ] = 1500,
    max_minutes: Annotated[
        float | None,
        typer.Option("--max-minutes", min=0.1, help="Stop at the first checkpoint after this."),
    ] = None,
    num_envs: Annotated[int, typer.Option("--num-envs", min=1, help="Environments.")] = 256,
    no_r_dof: Annotated[
        bool, typer.Option("--no-r-dof", help="Ablation: drop the joint-angle guidance term.")
    ] = False,
    no_r_keypos: Annotated[
        bool, typer.Option("--no-r-keypos", help="Ablation: drop the keypoint guidance term.")
    ] = False,
    anchor: Annotated[
        str,
        typer.Option(
            "--anchor",
            help="drift: the reference rolls out on its own, re-anchored to the robot at "
            "resets and when the robot's joints are more than 2 rad away; continuous: "
            "re-anchored every step (one frame ahead of the robot: pays for standing); "
            "reset: re-anchored at resets only; interval: as drift and also every "
            "--reanchor-every s (the reference keeps the robot's own gait phase); "
            "touchdown: as drift and also when a robot foot lands while the reference's "
            "is in the air (the reference's phase follows the robot's steps).",
        ),
    ] = "drift",
    reanchor_every: Annotated[
        float,
        typer.Option(
            "--reanchor-every", min=0.02, help="interval anchor: seconds between anchors."
        ),
    ] = 0.5,
    reanchor_error: Annotated[
        float,
        typer.Option(
            "--reanchor-error",
            min=0.1,
            help="drift/interval anchor: joint distance (rad, L2) that re-anchors the reference.",
        ),
    ] = 2.0,
    curriculum_vx_start: Annotated[
        float,
        typer.Option(
            "--curriculum-vx-start", min=0.1, help="First upper bound of the forward command, m/s."
        ),
    ] = 0.6,
    entropy_coef: Annotated[
        float, typer.Option("--entropy-coef", min=0.0, help="PPO entropy bonus.")
    ] = 0.01,
    symmetry: Annotated[
        bool,
        typer.Option(
            "--symmetry",
            help="Left-right symmetry augmentation (rsl-rl's): each mini-batch plus its mirror.",
        ),
    ] = False,
    mirror_loss: Annotated[
        float,
        typer.Option(
            "--mirror-loss",
            min=0.0,
            help="Weight of rsl-rl's mirror loss (the policy on mirrored observations vs its "
            "mirrored actions); 0: off.",
        ),
    ] = 0.0,
    init_std: Annotated[
        float | None,
        typer.Option(
            "--init-std",
            min=0.01,
            help="Action-noise std to start from (default 1.0; with --init-from: the "
            "source policy's own unless given).",
        ),
    ] = None,
    init_from: Annotated[
        str | None,
        typer.Option(
            "--init-from",
            help="Warm start: a new run whose actor and critic start from this policy's "
            "weights (same observations and actions); optimiser and curricula start afresh.",
        ),
    ] = None,
    no_randomization: Annotated[
        bool,
        typer.Option(
            "--no-randomization",
            help="No domain randomisation, pushes or observation noise (a first curriculum stage).",
        ),
    ] = False,
    threads: Annotated[
        int, typer.Option("--threads", min=0, help="Physics threads (0: every core).")
    ] = 0,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Continue the run with these settings from its newest checkpoint (any "
            "--max-iterations/--max-minutes/--threads); at or below the checkpoint's "
            "iterations, write the checkpoint's policy as it is (a snapshot).",
        ),
    ] = False,
    name: NameOpt = None,
    config_file: ConfigOpt = None,
    store: StoreOpt = DEFAULT_STORE_PATH,
    device: DeviceOpt = "cpu",
    seed: SeedOpt = 0,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Train the PPO locomotion policy (rsl-rl) in MuJoCo, guided online by the frozen
    prior and command encoder (--guidance gmp), or without guidance (none).

    Writes a policy artifact with the checkpoint, TorchScript and ONNX exports and their
    metadata (policy.json); checkpoints and TensorBoard logs go to <store>/runs/train/.
    Data-parallel: torchrun --nproc-per-node N -m gmpctl train ... (gloo on CPUs).
    """
    out = Output(as_json)
    check_device_spec(device)
    if guidance not in _GUIDANCE:
        raise InputError(f"--guidance {guidance!r}: expected one of {', '.join(_GUIDANCE)}")
    if (symmetry or mirror_loss) and guidance == "amp":
        flag = "--symmetry" if symmetry else "--mirror-loss"
        raise InputError(f"{flag}: amp-rsl-rl's runner has no symmetry support")
    if anchor not in _ANCHORS:
        raise InputError(f"--anchor {anchor!r}: expected one of {', '.join(_ANCHORS)}")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from gmpctl.command import command_profile
    from gmpctl.core.commands import CommandConfig
    from gmpctl.core.device import resolve_device
    from gmpctl.core.runner import RunOptions
    from gmpctl.core.store import ArtifactStore
    from gmpctl.locomotion import (
        TrainStageConfig,
        run_train,
    )

    robot = command_profile(ArtifactStore(store), command)  # the robot the prior learnt
    flags = {
        "guidance": guidance,
        "no_gait": no_gait,
        "start_from_motion": start_from_motion,
        "no_curriculum": no_curriculum,
        "max_iterations": max_iterations,
        "max_minutes": max_minutes,
        "num_envs": num_envs,
        "no_r_dof": no_r_dof,
        "no_r_keypos": no_r_keypos,
        "anchor": anchor,
        "reanchor_every": reanchor_every,
        "reanchor_error": reanchor_error,
        "curriculum_vx_start": curriculum_vx_start,
        "entropy_coef": entropy_coef,
        "symmetry": symmetry,
        "mirror_loss": mirror_loss,
        "init_std": init_std,
        "no_randomization": no_randomization,
        "threads": threads,
    }
    base = {
        "profile": robot,
        **_settings(flags, init_from),
        "task": {
            **_settings(flags, init_from)["task"],
            "commands": CommandConfig.from_profile(robot).model_dump(mode="json"),
        },
    }
    config = resolve_config(
        TrainStageConfig, config_file, _settings(given(ctx, flags), init_from), "train", base
    )
    _check_warm_start_std(config_file, init_from)
    if config.task.guidance == "amp" and (config.ppo.symmetry or config.ppo.mirror_loss):
        raise InputError("--symmetry/--mirror-loss: amp-rsl-rl's runner has no symmetry support")
    if config.task.action_base == "reference" and config.task.guidance != "gmp":
        raise InputError(
            f"task.action_base = 'reference' needs --guidance gmp (got "
            f"{config.task.guidance!r}): the action is an offset from the GMP reference's joints"
        )
    max_iterations = config.ppo.max_iterations
    with progress(out, "train", max_iterations, _describe) as on_chunk:
        art, reused = run_train(
            command,
            config,
            ArtifactStore(store),
            opts=RunOptions(
                seed=seed, device=resolve_device(device), force=force, resume=resume, name=name
            ),
            on_chunk=on_chunk,
            init_from=init_from,
        )
    m: dict[str, Any] = dict(art.manifest.metrics)
    final = m.get("final", {})
    payload = {
        **artifact_result(art, reused),
        "guidance": m["guidance"],
        "iterations": m["iterations"],
        "env_steps": m["env_steps"],
        "final": final,
        "train_seconds": m["train_seconds"],
    }

    def human(con: Console) -> None:
        table = Table("figure", "value", title=f"train ({m['guidance']}, {m['iterations']} it)")
        for key in (
            "episode_length_s",
            "episode_reward",
            "reward.lin_vel_tracking",
            "tracking.lin_vel_error",
            "steps_per_s",
        ):
            if key in final:
                table.add_row(key, f"{final[key]:.4g}")
        con.print(table)
        con.print(f"{art.ref}  {m['train_seconds']} s")
        con.print(f"  {art.path}")

    out.result(payload, human)


#: Flags -> (section, field) of TrainStageConfig; a leading "!" inverts a --no-* flag.
_FIELDS = {
    "guidance": ("task", "guidance"),
    "no_gait": ("task", "!gait"),
    "start_from_motion": ("task", "start_from_motion"),
    "no_curriculum": ("task", "!command_curriculum"),
    "no_r_dof": ("task", "!r_dof"),
    "no_r_keypos": ("task", "!r_keypos"),
    "anchor": ("task", "anchor"),
    "reanchor_every": ("task", "reanchor_every_s"),
    "reanchor_error": ("task", "reanchor_error"),
    "curriculum_vx_start": ("task", "curriculum_vx_start"),
    "max_iterations": ("ppo", "max_iterations"),
    "max_minutes": ("ppo", "max_minutes"),
    "num_envs": ("ppo", "num_envs"),
    "entropy_coef": ("ppo", "entropy_coef"),
    "symmetry": ("ppo", "symmetry"),
    "mirror_loss": ("ppo", "mirror_loss"),
}


def _check_warm_start_std(config_file: Path | None, init_from: str | None) -> None:
    """A warm start keeps its source's action std unless ``ppo.warm_start_std`` restarts
    it; a ``ppo.init_std`` in the file would be silently ignored, so it is an error."""
    if init_from is None or config_file is None:
        return
    if "init_std" in read_toml(config_file).get("ppo", {}):
        raise InputError(
            f"{config_file}: field ppo.init_std: has no effect with --init-from (the warm "
            "start keeps the source policy's std); expected ppo.warm_start_std to restart it"
        )


def _settings(flags: dict[str, Any], init_from: str | None) -> dict[str, Any]:
    """The nested TrainStageConfig entries of ``flags`` (flag name -> value): --init-std is
    a fresh run's initial std or a warm start's restart std; --no-randomization turns the
    randomisation off; ``None`` values are left out."""
    from gmpctl.locomotion import Randomization

    out: dict[str, Any] = {"task": {}, "ppo": {}}
    for flag, value in flags.items():
        if flag in _FIELDS and value is not None:
            section, field = _FIELDS[flag]
            if field.startswith("!"):
                out[section][field[1:]] = not value
            else:
                out[section][field] = value
    if flags.get("init_std") is not None:
        out["ppo"]["warm_start_std" if init_from else "init_std"] = flags["init_std"]
    if "no_randomization" in flags:
        off = Randomization.off() if flags["no_randomization"] else Randomization()
        out["task"]["randomization"] = off.model_dump(mode="json")
    if "threads" in flags:
        out["threads"] = flags["threads"]
    return out


def _describe(record: dict[str, float]) -> str:
    err = record.get("tracking.lin_vel_error", float("nan"))
    return f"episode {record['episode_length_s']:.1f} s  lin vel err {err:.2f} m/s"
