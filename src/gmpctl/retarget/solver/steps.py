"""Steps under the constraints: joint limits as box constraints (projection and an active set),
and the floor guard that pins collision points a step would push through the floor."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gmpctl.retarget.kinematics import (
    BASE_DOF,
    Pose,
)
from gmpctl.retarget.losses import (
    FrameResidual,
)
from gmpctl.retarget.solver.common import _BOUND_EPS, BoolArray, FloatArray
from gmpctl.retarget.solver.evaluation import Evaluation
from gmpctl.retarget.solver.problem import _Problem
from gmpctl.retarget.solver.system import _System

# --------------------------------------------------------------------------- steps


def free_coordinates(pose: Pose, g: FloatArray, lower: FloatArray, upper: FloatArray) -> BoolArray:
    """(T, n) False for joints at a bound whose gradient pushes them outwards."""
    free = np.ones(g.shape, dtype=np.bool_)
    q, gq = pose.joints, g[:, BASE_DOF:]
    held = ((q <= lower + _BOUND_EPS) & (gq > 0.0)) | ((q >= upper - _BOUND_EPS) & (gq < 0.0))
    free[:, BASE_DOF:] = ~held
    return free


def projected_step(pose: Pose, step: FloatArray, lower: FloatArray, upper: FloatArray) -> Pose:
    """The pose moved by ``step`` with its joints clipped to the limits."""
    moved = pose.retract(step)
    return Pose(moved.base_pos, moved.base_rot, np.clip(moved.joints, lower, upper))


def model_decrease(system: _System, step: FloatArray, damping: FloatArray | float) -> float:
    """Decrease of the Gauss-Newton model |r + J h|^2 for the solution h of
    (H + damping I) h = -g: h . (damping h - g) (Nielsen), >= 0."""
    lam = np.asarray(damping, dtype=np.float64)
    lam = lam[:, None] if lam.ndim == 1 else lam
    return float(np.sum(step * (lam * step - system.g)))


# --------------------------------------------------------------------------- floor guard


def pin_rows(ev: Evaluation, pinned: BoolArray, weight: float) -> FrameResidual:
    """Rows sqrt(w) * (gap + J step) for the ``pinned`` foot points that are not below the
    floor (those below already have their penetration row)."""
    assert ev.gap_jac is not None
    scale = np.sqrt(weight) * (pinned & (ev.gaps >= 0.0))
    return FrameResidual(scale * ev.gaps, scale[..., None] * ev.gap_jac, sparse=True)


def _predicted_gaps(ev: Evaluation, step: FloatArray) -> FloatArray:
    assert ev.gap_jac is not None
    result: FloatArray = ev.gaps + (ev.gap_jac @ step[:, :, None])[..., 0]
    return result


@dataclass(frozen=True, eq=False)
class _Step:
    step: FloatArray
    active: BoolArray
    """(T, Pg) foot points the model puts below the floor (pinned next iteration)."""


def guarded_step(
    pb: _Problem,
    ev: Evaluation,
    system: _System,
    pinned: BoolArray,
    damping: FloatArray | float,
    solve: Callable[[_System], FloatArray | None],
) -> _Step | None:
    """A step that keeps foot points out of the floor in the linearised model.

    Points above the floor have no penetration residual, so the Gauss-Newton model does
    not see them. ``system`` already holds :func:`pin_rows` for the ``pinned`` points
    (those the previous step's model put below the floor), which hold them at the
    floor. After solving, if the step would push other points below the floor and the
    penetration cost this causes exceeds ``floor_guard_fraction`` of the model decrease,
    they are pinned too and the system re-solved (at most ``floor_guard_passes`` times).
    Returned ``active``: the points the final model keeps below the floor (a pinned
    point that the other terms pull upwards ends slightly above and is released).
    """
    cfg = pb.config
    weight = cfg.penetration_weight
    step = solve(system)
    base, added = system, np.zeros_like(pinned)
    for _ in range(cfg.floor_guard_passes):
        if step is None:
            return None
        predicted = _predicted_gaps(ev, step)
        new = (predicted < 0.0) & (ev.gaps >= 0.0) & ~pinned & ~added
        if not new.any():
            break
        crossing = weight * float(np.sum(predicted[new] ** 2))
        if crossing <= cfg.floor_guard_fraction * model_decrease(base, step, damping):
            break
        added |= new
        system = base.copy_frames()
        system.add_frames([pin_rows(ev, added, weight)])
        step = solve(system)
    if step is None:
        return None
    return _Step(step, _predicted_gaps(ev, step) < 0.0)
