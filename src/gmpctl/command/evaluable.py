"""Makes ``command`` artifacts evaluable: ``gmpctl eval command:<ref>`` runs the paper's
protocol on generated motion (12 s under forward commands of 0.5, 1.0 and 1.5 m/s,
:data:`EVAL_ROLLOUTS` rollouts each from random training frames) and scores it against
the motion the prior was fitted on; every motion carries its command, so the windows
are matched by commanded velocity and MELV applies."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from gmpctl.core.evaluable import (
    EvalOptions,
    EvaluableMotion,
    generated_motion,
    register_evaluable,
)
from gmpctl.core.features import features_to_motion
from gmpctl.core.motion import Motion
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.metrics.suite import PAPER_EPISODE_SECONDS, PAPER_SPEEDS

#: Rollouts generated per commanded speed for ``gmpctl eval``.
EVAL_ROLLOUTS = 8


def commanded_motions(
    store: ArtifactStore,
    art: Artifact,
    commands: np.ndarray,
    *,
    n: int,
    seed: int,
    device: str,
    label: str = "sample",
) -> list[Motion]:
    """``n`` motions following ``commands (T, 3)`` from random training frames, each
    with its command attached (finite rollouts only)."""
    from gmpctl.command.encoder import follow
    from gmpctl.command.stage import load_command

    model = load_command(store, art, device)
    prior = model.prior
    gen = torch.Generator().manual_seed(seed)
    pick = torch.randint(0, prior.start_pool.shape[0], (n,), generator=gen)
    start = torch.from_numpy(prior.start_pool[pick.numpy()]).float()
    cmd = torch.from_numpy(np.asarray(commands, dtype=np.float64)).float()
    feats = follow(prior.model, model.encoder, prior.mean, prior.std, start, cmd)
    out = []
    for i, f in enumerate(feats.double().cpu().numpy()):
        if np.isfinite(f).all():
            motion = features_to_motion(f, prior.layout, metadata={"source": f"{label}{i}"})
            out.append(dataclasses.replace(motion, command=np.asarray(commands, dtype=np.float64)))
    return out


def command_motion(store: ArtifactStore, art: Artifact, options: EvalOptions) -> EvaluableMotion:
    """The evaluable hook of kind ``command``."""
    from gmpctl.command.stage import command_layout
    from gmpctl.metrics.suite import paper_commands

    model_fps = command_layout(store, art).fps

    names: list[str] = []
    motions: list[Motion] = []
    for speed, cmd in paper_commands(model_fps, PAPER_SPEEDS, PAPER_EPISODE_SECONDS).items():
        gen = commanded_motions(
            store,
            art,
            cmd,
            n=EVAL_ROLLOUTS,
            seed=options.seed,
            device=options.device,
            label=f"v{speed:g}_",
        )
        motions += gen
        names += [f"v{speed:g}_sample{i}" for i in range(len(gen))]
    speeds = ", ".join(f"{v:g}" for v in PAPER_SPEEDS)
    named = list(zip(names, motions, strict=True))
    return generated_motion(store, art, options, named, f"generated clip(s) at {speeds} m/s")


register_evaluable("command", command_motion)
