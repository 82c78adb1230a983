"""The solver's shared types and constants, and what it returns: the robot trajectory and the
solve's statistics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

#: Which paper term each solver term belongs to (the rest are the extra terms).
PAPER_TERMS = {
    "vec": "L_vec",
    "foot_height": "L_foot",
    "foot_velocity": "L_foot",
    "sole_velocity": "L_foot",
    "smooth": "L_smo",
    "smooth_orientation": "L_smo",
}
_BOUND_EPS = 1e-12
_ROT = slice(3, 6)


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class SolverStats:
    """How the solve went."""

    warm_start_iterations: int
    """Per-frame iterations run."""
    iterations: int
    """Whole-clip Levenberg-Marquardt iterations run (accepted or not)."""
    rejected_steps: int
    """Whole-clip steps rejected (damping raised)."""
    converged: bool
    """Whether the relative cost decrease fell below the tolerance."""
    cost: dict[str, float]
    """Final weighted cost of every term, ``total`` and the paper groups L_vec/L_foot/L_smo."""
    initial_cost: float
    """Total cost after the warm start."""
    max_lift: float
    """Deepest foot penetration in m left by the optimisation, i.e. the largest base lift
    the final no-penetration projection applied (0 if none was needed)."""
    seconds: float
    """Wall time of :func:`retarget_clip`."""


@dataclass(frozen=True, eq=False)
class RobotTrajectory:
    """A retargeted clip: the robot's configuration and keypoints at every frame."""

    name: str
    fps: float
    joint_names: tuple[str, ...]
    """Active joints, profile order (columns of ``joint_pos``)."""
    keypoint_names: tuple[str, ...]
    """Profile keypoints (axis 1 of ``keypoint_pos``)."""
    base_pos: FloatArray
    """(T, 3) base position in m."""
    base_quat: FloatArray
    """(T, 4) base orientation, wxyz, sign-continuous over time."""
    joint_pos: FloatArray
    """(T, J) active joint angles in rad."""
    keypoint_pos: FloatArray
    """(T, K, 3) keypoint positions in m."""
    foot_clearance: FloatArray
    """(T, 2) height in m of the lowest collision point of each foot (FEET order)."""
    stats: SolverStats = field(repr=False)

    @property
    def n_frames(self) -> int:
        return int(self.base_pos.shape[0])
