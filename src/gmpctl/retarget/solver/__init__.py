"""Whole-clip retargeting of a human motion to a robot: the GMP paper's optimisation.

:func:`retarget_clip` minimises ``alpha L_vec + beta L_foot + gamma L_smo`` plus the
small terms of :class:`~gmpctl.retarget.config.SolverConfig` over the trajectory
x_t = (base position, base orientation, active joints), t = 0..T-1. The base
orientation is a rotation matrix updated on the left by the exponential of a
world-frame rotation-vector step (``R <- exp([w]x) R``); see
:mod:`gmpctl.retarget.kinematics` for the tangent.

1. **Initialisation**: base orientation = the human pelvis frame, base position so
   that the robot root sits on the human root, joints at the default pose.
2. **Warm start**: ``warm_start_iterations`` Levenberg-Marquardt iterations of every
   frame on its own (the per-frame terms only; all frames solved at once as a batch
   of (6 + J)-sized systems, each frame with its own damping and step acceptance);
   the second half also pulls each contact foot to its footprint (the mean of its
   positions over the contact run), so the whole-clip solve starts with planted feet.
3. **Whole clip**: Levenberg-Marquardt on all frames together (a step is accepted
   when it lowers the cost; damping lambda * I, down on success, up on failure).
   Smoothness and foot velocity couple neighbouring frames, so the Gauss-Newton matrix
   is block pentadiagonal; its (t, t+2) blocks are diagonal (plus a 3x3 rotation
   block), so in LAPACK's symmetric band storage its half-bandwidth is 2n + 2
   (n = 6 + J); it is filled straight from the blocks and factorised with ``dpbtrf``.
4. **Constraints**: joint limits are box constraints: every step is projected onto
   them (clip) and joints at a bound whose gradient points outwards are held (active
   set), so the output satisfies them exactly. Penetration: a one-sided penalty on
   every foot collision point below the floor; points the linearised step would push
   through the floor are pinned (:func:`guarded_step`); finally the base is lifted in
   any frame still below the floor, so no output frame penetrates.

Residuals and their Gauss-Newton blocks are evaluated ``chunk_frames`` frames at a
time (the arrays stay in cache); nothing is looped per frame in Python.
"""

from gmpctl.retarget.solver.clip import continuous_quaternions, retarget_clip
from gmpctl.retarget.solver.common import PAPER_TERMS, RobotTrajectory, SolverStats
from gmpctl.retarget.solver.evaluation import cost_breakdown
from gmpctl.retarget.solver.problem import human_pelvis_frame

__all__ = [
    "PAPER_TERMS",
    "RobotTrajectory",
    "SolverStats",
    "continuous_quaternions",
    "cost_breakdown",
    "human_pelvis_frame",
    "retarget_clip",
]
