"""Stage 2, `gmpctl fit-prior`: the generative motion prior (a conditional VAE that
predicts the next pose from the current one).

Public face (what other packages may import from it; loaded on first use,
:mod:`gmpctl.core.face`): ``Prior``, ``jfid``, ``to_motions``, ``generate``, ``MotionCVAE``,
``load_prior``, ``FitPriorConfig``, ``run_fit_prior``, ``preset_config``,
``generate_motions``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gmpctl.core.face import face

_FACE = {
    "Prior": "figures",
    "jfid": "figures",
    "to_motions": "figures",
    "generate": "sampling",
    "MotionCVAE": "model",
    "load_prior": "stage",
    "FitPriorConfig": "stage",
    "run_fit_prior": "stage",
    "preset_config": "train",
    "generate_motions": "evaluable",
}
__all__ = [
    "FitPriorConfig",
    "MotionCVAE",
    "Prior",
    "generate",
    "generate_motions",
    "jfid",
    "load_prior",
    "preset_config",
    "run_fit_prior",
    "to_motions",
]
__getattr__ = face(__name__, _FACE)

if TYPE_CHECKING:
    from gmpctl.prior.evaluable import generate_motions
    from gmpctl.prior.figures import Prior, jfid, to_motions
    from gmpctl.prior.model import MotionCVAE
    from gmpctl.prior.sampling import generate
    from gmpctl.prior.stage import FitPriorConfig, load_prior, run_fit_prior
    from gmpctl.prior.train import preset_config
