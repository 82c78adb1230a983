"""Makes ``prior`` artifacts evaluable: ``gmpctl eval prior:<ref>`` generates rollouts
(as in the fit-prior figures: random training start frames, 20 s each) and scores them
against the motion the prior was fitted on (its lineage's motion artifact)."""

from __future__ import annotations

from gmpctl.core.evaluable import (
    EvalOptions,
    EvaluableMotion,
    generated_motion,
    register_evaluable,
)
from gmpctl.core.motion import Motion
from gmpctl.core.store import Artifact, ArtifactStore
from gmpctl.prior.figures import FigureConfig

#: Rollouts generated for ``gmpctl eval`` (each ``FigureConfig().frames`` frames).
EVAL_ROLLOUTS = 16


def generate_motions(
    art: Artifact, *, n: int, frames: int, seed: int, device: str, temperature: float = 1.0
) -> list[Motion]:
    """``n`` generated motions of ``frames`` frames from random training start frames."""
    from gmpctl.prior.figures import to_motions
    from gmpctl.prior.stage import load_prior

    prior = load_prior(art, device)
    feats, _ = prior.rollouts(n, frames, temperature=temperature, seed=seed)
    return to_motions(feats, prior.layout)


def prior_motion(store: ArtifactStore, art: Artifact, options: EvalOptions) -> EvaluableMotion:
    """The evaluable hook of kind ``prior``."""
    motions = generate_motions(
        art, n=EVAL_ROLLOUTS, frames=FigureConfig().frames, seed=options.seed, device=options.device
    )
    named = [(f"sample{i}", m) for i, m in enumerate(motions)]
    return generated_motion(store, art, options, named, "generated clip(s)")


register_evaluable("prior", prior_motion)
