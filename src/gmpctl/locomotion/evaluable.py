"""Makes ``policy`` artifacts evaluable: ``gmpctl eval policy:<ref>`` rolls the policy out
in MuJoCo under the paper's protocol (12 s at 0.5, 1.0 and 1.5 m/s forward,
:data:`EVAL_ROLLOUTS` environments each, no randomisation) and scores the rollouts, with
their commands, against the motion at the root of the policy's lineage."""

from __future__ import annotations

import numpy as np

from gmpctl.core.errors import InputError
from gmpctl.core.evaluable import (
    EvalOptions,
    EvaluableMotion,
    generated_motion,
    register_evaluable,
)
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.metrics.suite import PAPER_EPISODE_SECONDS, PAPER_SPEEDS

#: Rollouts per commanded speed.
EVAL_ROLLOUTS = 4


def policy_motion(store: ArtifactStore, art: Artifact, options: EvalOptions) -> EvaluableMotion:
    """The evaluable hook of kind ``policy``."""
    from gmpctl.locomotion.policy_profile import profile_of
    from gmpctl.locomotion.rollout import roll_out
    from gmpctl.metrics.suite import paper_commands

    control_hz = profile_of(art).physics.motion_fps
    per_speed = paper_commands(control_hz, PAPER_SPEEDS, PAPER_EPISODE_SECONDS)
    commands = np.stack([c for c in per_speed.values() for _ in range(EVAL_ROLLOUTS)])
    recordings = roll_out(store, art, commands, seed=options.seed)
    if not recordings:
        raise InputError(f"{art.ref}: every rollout fell within 0.2 s; nothing to evaluate")
    names = [
        f"v{r.motion.command[0, 0]:g}_rollout{i}" if r.motion.command is not None else f"r{i}"
        for i, r in enumerate(recordings)
    ]
    falls = sum(r.fell for r in recordings)
    named = [(n, r.motion) for n, r in zip(names, recordings, strict=True)]
    return generated_motion(store, art, options, named, f"rollout(s), {falls} fell")


register_evaluable("policy", policy_motion)
