"""The train stage: a command artifact (prior + encoder) -> a ``policy`` artifact.

The artifact holds ``model.pt`` (rsl-rl checkpoint: actor, critic, optimiser), the
deployment exports (:mod:`gmpctl.locomotion.export`), the TensorBoard logs, and in its
manifest the task and PPO settings, the command artifact it was trained with (input; its
lineage gives the prior and the motion) and the training history per checkpoint.
Checkpoints go to ``<store>/runs/train/<artifact folder>/`` for ``--resume``.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.core.errors import InputError
from gmpctl.core.robot_profile import DEFAULT_PROFILE
from gmpctl.core.runner import RunOptions, finish, start
from gmpctl.core.runs import copy_tensorboard
from gmpctl.core.store import Artifact, ArtifactStore, Plan
from gmpctl.locomotion.config import LATER_SETTINGS, TaskConfig
from gmpctl.locomotion.train import CHECKPOINT, AmpData, PPOSettings, train_policy
from gmpctl.locomotion.warm_start import policy_layout

STAGE = "train"
#: Bump when the algorithm changes what it outputs for the same config.
STAGE_VERSION = 2


class TrainStageConfig(BaseModel):
    """Everything that decides the output of ``gmpctl train`` (recorded)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    profile: str = Field(default=DEFAULT_PROFILE, description="Robot profile.")
    task: TaskConfig = Field(default_factory=TaskConfig, description="The environment.")
    ppo: PPOSettings = Field(default_factory=PPOSettings, description="PPO settings.")
    threads: int = Field(default=0, ge=0, description="Physics threads (0: every core).")


def input_command(store: ArtifactStore, ref: str | None) -> Artifact:
    """The command artifact named, or the newest one."""
    return store.named_or_newest(ref, "command", "run `gmpctl fit-command` first")


def run_train(
    ref: str | None,
    config: TrainStageConfig,
    store: ArtifactStore,
    opts: RunOptions = RunOptions(),
    *,
    on_chunk: Callable[[int, dict[str, float]], None] | None = None,
    init_from: str | None = None,
) -> tuple[Artifact, bool]:
    """Train the policy; returns the artifact and whether an identical one was reused.

    ``init_from`` (a policy ref): a new run whose actor and critic (with their observation
    normalisers) start from that policy's weights, not from scratch (a warm start; the
    optimiser, iteration count and curricula start afresh). The policy is an input of
    the new artifact, and ``init_env_steps`` records the steps it had been trained for."""
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.export import export_policy

    command, init, plan, run_name = _plan(store, ref, config, opts.seed, opts.name, init_from)
    rank = int(os.getenv("RANK", "0"))
    folder = f"{run_name}/rank{rank}"
    _keep_checkpoint(store, plan, folder, opts)
    run = start(
        store, plan, force=opts.force, reuse=not opts.resume, run_folder=folder, resume=opts.resume
    )
    if isinstance(run, Artifact):
        return run, True
    run_dir = run.run_dir
    assert run_dir is not None
    if opts.resume and not (run_dir / CHECKPOINT).is_file():
        _checkpoint_from_artifact(store, run_name, run_dir / CHECKPOINT)
    profile = load_robot_profile(config.profile)
    env = _training_env(store, command, config, profile, opts.seed + rank, opts.device)
    amp = amp_data(store, command, profile, run_dir) if config.task.guidance == "amp" else None
    runner, history, resumed = train_policy(
        env,
        config.ppo,
        seed=opts.seed + rank,
        run_dir=run_dir,
        resume=opts.resume,
        device=opts.device,
        on_chunk=on_chunk,
        amp=amp,
        init=init.file("model.pt") if init is not None else None,
        init_layout=policy_layout(init.file("policy.json")) if init is not None else None,
    )
    if rank != 0:
        raise SystemExit(0)
    done = int(history[-1]["iteration"]) if history else 0
    if history and done != config.ppo.max_iterations:  # stopped by --max-minutes, or a snapshot
        inputs = [a for a in (command, init) if a is not None]
        run = replace(run, plan=_trained_plan(store, config, opts.seed, plan.name, done, inputs))
    with run.draft(seed=opts.seed, device=opts.device, force=opts.force or opts.resume) as draft:
        infos = {"iterations": done, "history": history, "env": env.curriculum_state()}
        runner.save(str(draft.file("model.pt")), infos=infos)  # a checkpoint: resumable
        export_policy(runner, env, draft.file, command.manifest.id if env.reference else None)
        copy_tensorboard(run_dir, draft.file)
        draft.metrics.update(_metrics(config, history, resumed, run.seconds, run_name, init))
    return finish(draft)


def _plan(
    store: ArtifactStore,
    ref: str | None,
    config: TrainStageConfig,
    seed: int,
    name: str | None,
    init_from: str | None,
) -> tuple[Artifact, Artifact | None, Plan, str]:
    """The command input, the warm-start policy (or None), the store's plan of the policy
    artifact and the run folder's name."""
    command = input_command(store, ref)
    init = store.resolve(init_from, "policy") if init_from else None
    inputs = [command] if init is None else [command, init]
    if config.task.guidance == "amp" and int(os.getenv("WORLD_SIZE", "1")) > 1:
        raise InputError("--guidance amp: amp-rsl-rl's runner trains on one process; drop torchrun")
    artifact_name = name or f"{config.profile}-{config.task.guidance}"
    plan = _policy_plan(store, config, seed, artifact_name, inputs)
    return command, init, plan, run_folder(store, config, seed, artifact_name, inputs)


def _policy_plan(
    store: ArtifactStore,
    config: TrainStageConfig,
    seed: int,
    name: str,
    inputs: list[Artifact],
) -> Plan:
    """The store's plan of the policy artifact."""
    return store.plan(
        kind="policy",
        name=name,
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config=recorded_config(config, seed),
        inputs=inputs,
    )


def _trained_plan(
    store: ArtifactStore,
    config: TrainStageConfig,
    seed: int,
    name: str,
    done: int,
    inputs: list[Artifact],
) -> Plan:
    """The plan of a run that trained ``done`` iterations, whatever its budget was: a run
    written before its budget was spent (``--max-minutes``) or as a snapshot is planned
    with ``max_iterations`` = the iterations it trained. Its id says how far it got, so a
    resumed run that trains on is another artifact (with its own evaluations), never the
    same id with new weights."""
    trained = config.model_copy(
        update={"ppo": config.ppo.model_copy(update={"max_iterations": done})}
    )
    return _policy_plan(store, trained, seed, name, inputs)


def _keep_checkpoint(store: ArtifactStore, plan: Plan, folder: str, opts: RunOptions) -> None:
    """Refuse to empty a run folder that holds a checkpoint (a run stopped by
    ``--max-minutes`` or killed) unless asked to: ``--resume`` continues it, ``--force``
    starts over. A finished run's artifact is reused as before."""
    from gmpctl.core.runs import RUNS_DIR

    checkpoint = store.root / RUNS_DIR / STAGE / folder / CHECKPOINT
    if opts.resume or opts.force or not checkpoint.is_file() or store.existing(plan):
        return
    raise InputError(
        f"{checkpoint.parent}: holds the checkpoint of an unfinished run; add --resume to "
        "continue it, or --force to start over"
    )


def _metrics(
    config: TrainStageConfig,
    history: list[dict[str, float]],
    resumed: int,
    seconds: float,
    run_name: str,
    init: Artifact | None,
) -> dict[str, Any]:
    """The policy artifact's metrics: the run's history and where it started from."""
    last = history[-1] if history else {}
    return {
        "guidance": config.task.guidance,
        "iterations": int(last["iteration"]) if history else 0,
        "resumed_from_iteration": resumed,
        "env_steps": last["env_steps"] if history else 0,
        "history": history,
        "final": last,
        "world_size": int(os.getenv("WORLD_SIZE", "1")),
        "train_seconds": round(seconds, 2),
        "run": run_name,
        "init_from": init.ref if init is not None else None,
        "init_env_steps": _steps(init),
        "total_env_steps": _steps(init) + float(last["env_steps"] if history else 0),
    }


def _training_env(
    store: ArtifactStore,
    command: Artifact,
    config: TrainStageConfig,
    profile: Any,
    seed: int,
    device: str,
) -> Any:
    """The training task: its GMP reference from ``command`` (gmp guidance) and its start
    states from the motion in ``command``'s lineage (``start_from_motion``)."""
    from gmpctl.locomotion.env import LocomotionEnv
    from gmpctl.locomotion.reference import reference_from_artifact

    n = config.ppo.num_envs
    reference = (
        reference_from_artifact(store, command, n, device)
        if config.task.guidance == "gmp"
        else None
    )
    starts = start_states_of(store, command, profile) if config.task.start_from_motion else None
    return LocomotionEnv(
        profile,
        config.task,
        num_envs=n,
        seed=seed,
        reference=reference,
        nthread=config.threads or None,
        device=device,
        starts=starts,
    )


def _steps(art: Artifact | None) -> float:
    """The environment steps behind a policy artifact, its warm starts included."""
    if art is None:
        return 0.0
    m = art.manifest.metrics
    steps = m.get("total_env_steps") or m.get("env_steps") or 0.0
    return float(steps) if isinstance(steps, (int, float)) else 0.0


def _checkpoint_from_artifact(store: ArtifactStore, run_name: str, target: Path) -> None:
    """Seed an empty run folder from the furthest policy artifact of the same run (its
    ``model.pt`` is a full checkpoint): ``--resume`` then continues a run on a machine that
    has the artifact (e.g. imported from a bundle) but not the run folder."""
    runs = [a for a in store.artifacts("policy") if a.manifest.metrics.get("run") == run_name]
    if not runs:
        return
    best = max(runs, key=lambda a: float(a.manifest.metrics.get("env_steps") or 0.0))  # type: ignore[arg-type]
    shutil.copyfile(best.file("model.pt"), target)
    print(f"gmpctl: resuming run {run_name} from {best.ref}", file=sys.stderr)


#: Keys of a policy's recorded config that are not settings (added when it is recorded).
_RECORDED_ONLY = ("seed", "profile_sha256")


def settings_of(art: Artifact) -> TrainStageConfig:
    """The settings a policy artifact was trained with (its recorded config)."""
    body = {k: v for k, v in art.manifest.config.items() if k not in _RECORDED_ONLY}
    return TrainStageConfig.model_validate(body)


def recorded_config(config: TrainStageConfig, seed: int) -> dict[str, Any]:
    """The recorded (and hashed) config of a policy: the settings without the wall-time
    budget, later settings at their default left out, and the seed."""
    return {**_dump(config, {"ppo": {"max_minutes"}}), "seed": seed}


def _dump(config: TrainStageConfig, exclude: dict[str, Any]) -> dict[str, Any]:
    """The recorded form of ``config`` without ``exclude`` and later settings at default,
    with the hash of the robot profile's contents (its rewards, gains, commands: a run
    with other rewards is another run, not a reuse or a resume of this one)."""
    from gmpctl.core.hashing import without_later_defaults
    from gmpctl.core.robot_profile import load_robot_profile
    from gmpctl.locomotion.policy_profile import profile_sha256

    out = without_later_defaults(config.model_dump(mode="json", exclude=exclude), LATER_SETTINGS)
    out["profile_sha256"] = profile_sha256(load_robot_profile(config.profile))
    return out


def run_folder(
    store: ArtifactStore,
    config: TrainStageConfig,
    seed: int,
    name: str,
    inputs: Artifact | list[Artifact],
) -> str:
    """The run folder of a training run: named by everything that decides it except the
    budget (``max_iterations``, ``max_minutes``) and the physics thread count (runs repeat
    bit for bit at any count), so that ``--resume`` with a larger budget continues the
    same run, and one at or below the checkpoint's iterations writes its policy as it is."""
    budget: Any = {"ppo": {"max_iterations", "max_minutes"}, "threads": True}
    run = store.plan(
        kind="policy",
        name=name,
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config={**_dump(config, budget), "seed": seed},
        inputs=inputs if isinstance(inputs, list) else [inputs],
    )
    return run.folder_name


def _train_motions(store: ArtifactStore, command: Artifact) -> dict[str, Any]:
    """The clips the command's prior was trained on (the motion at the lineage's root)."""
    from gmpctl.core.evaluable import lineage_motion
    from gmpctl.core.motion_artifact import load_motions

    motion = lineage_motion(store, command)
    if motion is None:
        raise InputError(f"{command.ref}: no motion artifact in its lineage")
    priors = [store.by_id(i.id) for i in command.manifest.inputs if i.kind == "prior"]
    clips = priors[0].manifest.config.get("train_clips") if priors and priors[0] else None
    return load_motions(motion, list(clips) if clips else None)


def start_states_of(store: ArtifactStore, command: Artifact, profile: Any) -> Any:
    """Episode start states from the clips the command's prior was trained on."""
    from gmpctl.core.commands import CommandConfig
    from gmpctl.locomotion.start import start_states

    cc = CommandConfig.from_profile(profile.name)
    return start_states(
        _train_motions(store, command),
        tuple(profile.joints.active),
        cc.low.double().numpy(),
        cc.high.double().numpy(),
    )


def amp_data(store: ArtifactStore, command: Artifact, profile: Any, run_dir: Path) -> AmpData:
    """The AMP baseline's expert data: the clips the command's prior was trained on."""
    from gmpctl.locomotion.amp import DATA_DIR, write_dataset

    motions = _train_motions(store, command)
    names = list(profile.joints.active)
    datasets = write_dataset(motions, names, run_dir / DATA_DIR)
    guidance = profile.rewards.guidance
    budget = guidance.joint_pos.weight + guidance.keypoint_pos.weight
    dt = profile.physics.timestep * profile.physics.decimation
    return AmpData(run_dir / DATA_DIR, datasets, names, budget * dt)


def load_policy(art: Artifact, env: Any) -> Callable[[torch.Tensor], torch.Tensor]:
    """The actor of a policy artifact for the task ``env`` (built from the artifact's
    config, :func:`gmpctl.locomotion.rollout.eval_env`): rsl-rl's actor network is built
    from the recorded PPO settings and given the weights of ``model.pt``, read as tensors
    only (``torch.load(weights_only=True)``: no code in a checkpoint can run). The
    deployment exports (``policy.pt``, ``policy.pt2``, ``policy.onnx``) are outputs for
    users and are never loaded by gmpctl. Returns observation ``(B, obs)`` -> action."""
    from gmpctl.core.checkpoint import load_checkpoint
    from gmpctl.locomotion.train import actor_of, make_runner

    if art.manifest.kind != "policy":
        raise InputError(f"{art.ref}: a {art.manifest.kind} artifact; expected a policy")
    config = settings_of(art)
    with contextlib.redirect_stdout(io.StringIO()):
        runner = make_runner(env, config.ppo, None, "cpu")
    state = load_checkpoint(art.file("model.pt"), "cpu", f"{art.ref}: model.pt")
    try:
        actor_of(runner).load_state_dict(state["actor_state_dict"])
    except (KeyError, RuntimeError) as exc:
        raise InputError(
            f"{art.ref}: model.pt: its actor does not fit the recorded network "
            f"({str(exc).splitlines()[0]})"
        ) from None
    module: Callable[[torch.Tensor], torch.Tensor] = actor_of(runner).as_jit().eval()
    return module
