"""The fit-command stage: a ``prior`` artifact -> a ``command`` artifact.

The artifact holds ``encoder.pt`` (the :class:`~gmpctl.command.encoder.CommandEncoder`
state dict), ``encoder.json`` (its sizes), ``tracking.png`` (commanded against generated
base velocity over :data:`~gmpctl.core.commands.DEMO_SCHEDULE`), the TensorBoard logs,
and in its manifest the config, the training history and the tracking and naturalness
figures (:mod:`gmpctl.command.figures`). Its input is the prior; the decoder, the
normalisation and the start frames are read from there. Checkpoints go to
``<store>/runs/fit-command/<artifact folder>/`` so that ``--resume`` can continue.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch
from pydantic import BaseModel, ConfigDict, Field

from gmpctl.command.backprop import BackpropConfig, train_backprop
from gmpctl.command.encoder import CommandEncoder
from gmpctl.command.env import LatentEnv, RewardConfig
from gmpctl.command.figures import TrackingConfig, naturalness, targets_met, tracking
from gmpctl.command.ppo import PPOConfig, train_ppo
from gmpctl.core.checkpoint import load_checkpoint
from gmpctl.core.commands import CommandConfig
from gmpctl.core.errors import InputError
from gmpctl.core.features import FeatureLayout
from gmpctl.core.motion import Motion
from gmpctl.core.runner import RunOptions, finish, start
from gmpctl.core.runs import copy_tensorboard
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior import Prior

STAGE = "fit-command"
#: Bump when the algorithm changes what it outputs for the same config.
STAGE_VERSION = 1

Method = Literal["ppo", "backprop"]
IterationCallback = Callable[[int, dict[str, float]], None]


class FitCommandConfig(BaseModel):
    """Everything that decides the output of ``gmpctl fit-command`` (recorded)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    preset: str = Field(default="quick", description="Preset the settings start from.")
    method: Method = Field(default="backprop", description="backprop or ppo (rsl-rl).")
    commands: CommandConfig = Field(default_factory=CommandConfig, description="Commands.")
    reward: RewardConfig = Field(default_factory=RewardConfig, description="Reward terms.")
    episode_s: float = Field(default=10.0, gt=0, description="Rollout length before a reset, s.")
    ppo: PPOConfig = Field(default_factory=PPOConfig, description="PPO settings.")
    backprop: BackpropConfig = Field(
        default_factory=BackpropConfig, description="Back-propagation settings."
    )
    tracking: TrackingConfig = Field(
        default_factory=TrackingConfig, description="How the figures are measured."
    )


#: Reward settings that differ by method (measured in benchmarks/command_methods.py):
#: back-propagation follows the gradient of mean(z^2) exactly, so it takes a larger
#: latent weight before tracking suffers (1.0 before the posterior term; 0.3 with it, the
#: nearest to the data of the weights measured on a free-bits 0.75 prior, README "More
#: information in the latent"); PPO's exploration noise already pays the penalty.
METHOD_REWARD: dict[str, dict[str, Any]] = {
    "ppo": {"w_latent": 0.05},
    "backprop": {"w_latent": 0.3},
}

#: Named settings. ``quick`` fits the 15-minute CPU budget, with the posterior term at
#: weight 10 (it ties the encoder to the latents real motion uses at the commanded speed);
#: ``paper`` trains longer on more rollouts (hours on a CPU, minutes on a GPU).
#: The naturalness figure's start frames per speed in both presets: with 32 (the field's
#: default, every command artifact before 2026-12-18) the JFID of the same encoder's
#: command-following motion moved by up to 0.6x of the real-motion figure between seeds
#: (README "Command encoder").
_NATURALNESS = {"naturalness_rollouts": 128}

PRESETS: dict[str, dict[str, Any]] = {
    "quick": {"backprop": {"posterior_weight": 10.0}, "tracking": _NATURALNESS},
    "paper": {
        "ppo": {"num_envs": 4096, "iterations": 3000, "checkpoint_every": 100},
        "backprop": {"num_envs": 2048, "iterations": 10000, "checkpoint_every": 500},
        "tracking": _NATURALNESS,
    },
}


def preset_config(preset: str, method: Method, profile: str, **overrides: Any) -> FitCommandConfig:
    """The preset's config for ``method`` with the profile's command ranges."""
    if preset not in PRESETS:
        raise InputError(f"--preset {preset!r}: expected one of {', '.join(PRESETS)}")
    body: dict[str, Any] = {
        **PRESETS[preset],
        "preset": preset,
        "method": method,
        "commands": CommandConfig.from_profile(profile).model_dump(),
        "reward": dict(METHOD_REWARD[method]),
    }
    for key, value in overrides.items():
        if isinstance(value, dict):
            body[key] = {**body.get(key, {}), **value}
        else:
            body[key] = value
    return FitCommandConfig.model_validate(body)


#: Settings added after command artifacts were first recorded: left out of the recorded
#: (hashed) config while at these defaults, so earlier artifacts keep their ids.
_LATER_SETTINGS: dict[str, dict[str, Any]] = {
    "backprop": {
        "posterior_weight": 0.0,
        "posterior_batch": 256,
        "posterior_range": "clip",
        "posterior_balance": "none",
    },
    "tracking": {"naturalness_rollouts": 32},
}


def recorded_config(config: FitCommandConfig, seed: int) -> dict[str, Any]:
    """The recorded (and hashed) config of a command artifact, with its seed."""
    from gmpctl.core.hashing import without_later_defaults

    return {**without_later_defaults(config.model_dump(mode="json"), _LATER_SETTINGS), "seed": seed}


def input_prior(store: ArtifactStore, ref: str | None) -> Artifact:
    """The prior named, or the newest prior artifact."""
    return store.named_or_newest(ref, "prior", "run `gmpctl fit-prior` first")


def training_motions(store: ArtifactStore, prior_art: Artifact) -> list[Motion]:
    """The clips the prior was trained on (its lineage's motion, held-aside clips out)."""
    from gmpctl.core.evaluable import lineage_motion
    from gmpctl.core.motion_artifact import load_motions

    motion_art = lineage_motion(store, prior_art)
    if motion_art is None:
        raise InputError(f"{prior_art.ref}: its motion artifact is not in store {store.root}")
    names = list(prior_art.manifest.config.get("train_clips", []))
    return list(load_motions(motion_art, names or None).values())


def make_env(
    prior: Prior, config: FitCommandConfig, num_envs: int, seed: int, device: str
) -> LatentEnv:
    """The kinematic environment of ``prior`` under ``config``."""
    return LatentEnv(
        prior.model,
        prior.mean,
        prior.std,
        torch.from_numpy(prior.start_pool),
        prior.layout,
        num_envs=num_envs,
        episode_frames=round(config.episode_s * prior.layout.fps),
        commands=config.commands,
        reward=config.reward,
        seed=seed,
        device=device,
    )


def run_fit_command(
    ref: str | None,
    config: FitCommandConfig,
    store: ArtifactStore,
    opts: RunOptions = RunOptions(),
    *,
    on_iteration: IterationCallback | None = None,
) -> tuple[Artifact, bool]:
    """Fit the encoder; returns the artifact and whether an identical one was reused."""
    from gmpctl.prior import load_prior

    prior_art = input_prior(store, ref)
    prior = load_prior(prior_art, opts.device)
    train_motions = training_motions(store, prior_art)
    plan = store.plan(
        kind="command",
        name=opts.name or prior_art.manifest.name,
        stage=STAGE,
        stage_version=STAGE_VERSION,
        config=recorded_config(config, opts.seed),
        inputs=[prior_art],
    )
    run = start(store, plan, force=opts.force, run_folder=plan.folder_name, resume=opts.resume)
    if isinstance(run, Artifact):
        return run, True
    run_dir = run.run_dir
    assert run_dir is not None
    encoder, history, resumed = _train(
        prior, config, opts.seed, run_dir, opts.resume, opts.device, on_iteration, train_motions
    )
    train_seconds = run.seconds
    encoder = encoder.to(opts.device).eval()
    track = tracking(prior, encoder, config.tracking, opts.seed)
    natural = naturalness(prior, encoder, train_motions, config.tracking, opts.seed)
    with run.draft(seed=opts.seed, device=opts.device, force=opts.force) as draft:
        save_encoder(encoder, draft.file)
        from gmpctl.command.plot import schedule_trace, tracking_plot

        trace = schedule_trace(prior, encoder, opts.seed)
        tracking_plot(trace, draft.file("tracking.png"), title=f"{plan.name} ({config.method})")
        copy_tensorboard(run_dir, draft.file)
        draft.metrics.update(
            {
                "preset": config.preset,
                "method": config.method,
                "iterations": int(history[-1]["iteration"]) if history else 0,
                "resumed_from_iteration": resumed,
                "history": history,
                "tracking": track,
                "tracking_targets_met": targets_met(track),
                "naturalness": natural,
                "schedule_trace": trace.summary(),
                "train_seconds": round(train_seconds, 2),
                "wall_seconds": round(run.seconds, 2),
            }
        )
    return finish(draft)


def _train(
    prior: Prior,
    config: FitCommandConfig,
    seed: int,
    run_dir: Path,
    resume: bool,
    device: str,
    on_iteration: IterationCallback | None,
    motions: list[Motion],
) -> tuple[CommandEncoder, list[dict[str, float]], int]:
    """Train the encoder by ``config.method``: the encoder, its history, the iteration
    resumed from (``motions``: the prior's training clips, for the posterior term)."""
    if config.method == "ppo":
        env = make_env(prior, config, config.ppo.num_envs, seed, device)
        return train_ppo(
            env,
            config.ppo,
            seed=seed,
            run_dir=run_dir,
            resume=resume,
            device=device,
            on_iteration=on_iteration,
        )
    env = make_env(prior, config, config.backprop.num_envs, seed, device)
    targets = None
    if config.backprop.posterior_weight > 0:
        from gmpctl.command.posterior import posterior_targets

        targets = posterior_targets(
            prior, motions, config.commands, config.backprop.posterior_range
        )
    return train_backprop(
        env,
        config.backprop,
        seed=seed,
        run_dir=run_dir,
        resume=resume,
        on_iteration=on_iteration,
        targets=targets,
    )


def save_encoder(encoder: CommandEncoder, file: Callable[[str], Path]) -> None:
    """``encoder.pt`` and ``encoder.json`` of a command artifact."""
    torch.save({k: v.cpu() for k, v in encoder.state_dict().items()}, file("encoder.pt"))
    sizes = {
        "feature_dim": encoder.feature_dim,
        "latent_dim": encoder.latent_dim,
        "hidden": [m.out_features for m in encoder.net if isinstance(m, torch.nn.Linear)][:-1],
        "action_clip": encoder.action_clip,
    }
    file("encoder.json").write_text(json.dumps(sizes, indent=2) + "\n", encoding="utf-8")


@dataclass(frozen=True)
class CommandModel:
    """A command artifact ready to generate: its prior and its encoder."""

    prior: Prior
    encoder: CommandEncoder
    prior_artifact: Artifact


def load_command(store: ArtifactStore, art: Artifact, device: str = "cpu") -> CommandModel:
    """The prior (from the artifact's input) and the encoder of a command artifact."""
    from gmpctl.prior import load_prior

    if art.manifest.kind != "command":
        raise InputError(f"{art.ref}: a {art.manifest.kind} artifact; expected a command encoder")
    parents = [i for i in art.manifest.inputs if i.kind == "prior"]
    prior_art = store.by_id(parents[0].id) if parents else None
    if prior_art is None:
        raise InputError(f"{art.ref}: its prior artifact is not in store {store.root}")
    prior = load_prior(prior_art, device)
    sizes = json.loads(art.file("encoder.json").read_text(encoding="utf-8"))
    state = load_checkpoint(art.file("encoder.pt"), label=f"{art.ref}: encoder.pt")
    encoder = CommandEncoder(
        int(sizes["feature_dim"]),
        int(sizes["latent_dim"]),
        tuple(int(h) for h in sizes["hidden"]),
        state["command_scale"],
        float(sizes["action_clip"]),
    )
    encoder.load_state_dict(state)
    return CommandModel(prior, encoder.to(device).eval(), prior_art)


def command_profile(store: ArtifactStore, ref: str | None) -> str:
    """The robot profile of the command artifact ``ref`` names (its prior's robot)."""
    art = store.named_or_newest(ref, "command", "run `gmpctl fit-command` first")
    parents = [i for i in art.manifest.inputs if i.kind == "prior"]
    prior = store.by_id(parents[0].id) if parents else None
    if prior is None:
        raise InputError(f"{art.ref}: its prior artifact is not in store {store.root}")
    return _layout_profile(prior)


def training_profile(store: ArtifactStore, ref: str | None) -> str:
    """The robot profile of the prior ``ref`` names (for the command ranges)."""
    return _layout_profile(input_prior(store, ref))


def prior_layout(prior: Artifact) -> FeatureLayout:
    """The feature layout of a prior artifact (its robot's joints, keypoints and rate)."""
    return FeatureLayout.from_dict(
        json.loads(prior.file("layout.json").read_text(encoding="utf-8"))
    )


def command_layout(store: ArtifactStore, art: Artifact) -> FeatureLayout:
    """The feature layout of a command artifact's prior: the motion it generates."""
    ref = art.manifest.inputs[0]
    prior = store.by_id(ref.id)
    if prior is None:
        raise InputError(
            f"{art.ref}: its prior {ref.kind}:{ref.name}@v{ref.version} is not in the store"
        )
    return prior_layout(prior)


def _layout_profile(prior: Artifact) -> str:
    layout = prior_layout(prior)
    if not layout.profile:
        raise InputError(f"{prior.ref}: its feature layout names no robot profile")
    return layout.profile
