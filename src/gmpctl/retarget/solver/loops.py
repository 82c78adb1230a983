"""The Levenberg-Marquardt loops: the per-frame warm start and the whole-clip solve."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from gmpctl.retarget.kinematics import (
    Pose,
    combination_values,
    forward_kinematics,
)
from gmpctl.retarget.losses import (
    FrameResidual,
    anchor_residual,
)
from gmpctl.retarget.solver.common import BoolArray, FloatArray
from gmpctl.retarget.solver.evaluation import Evaluation, _Evaluator
from gmpctl.retarget.solver.problem import _Problem
from gmpctl.retarget.solver.steps import free_coordinates, guarded_step, pin_rows, projected_step
from gmpctl.retarget.solver.system import _System, solve_banded, solve_frames

# --------------------------------------------------------------------------- loops


def _initial_pose(pb: _Problem) -> Pose:
    n_frames = pb.n_frames
    rot = pb.orient_target.copy()
    joints = np.broadcast_to(pb.default, (n_frames, pb.default.size)).copy()
    rest = Pose(np.zeros((1, 3)), np.eye(3)[None], joints[:1])
    fk = forward_kinematics(pb.robot.tree, rest, pb.points)
    offset = combination_values(fk, pb.pattern)[0, pb.root.start]
    base_pos = pb.root_target - rot @ offset
    return Pose(base_pos, rot, joints)


def run_means(values: FloatArray, mask: BoolArray) -> FloatArray:
    """(T, F, D) mean of (T, F, D) ``values`` over each run of True in (T, F) ``mask``
    (left as is outside the runs)."""
    out = values.copy()
    for f in range(mask.shape[1]):
        m = mask[:, f]
        if not m.any():
            continue
        start = m & ~np.concatenate([[False], m[:-1]])
        run = np.cumsum(start) - 1
        ids, vals = run[m], values[m, f]
        count = np.bincount(ids)
        for d in range(values.shape[2]):
            out[m, f, d] = (np.bincount(ids, weights=vals[:, d]) / count)[ids]
    return out


def warm_start(pb: _Problem, evaluate: _Evaluator, pose: Pose) -> tuple[Pose, Evaluation]:
    """Per-frame Levenberg-Marquardt from ``pose`` (every frame independent, batched).

    The second half of the iterations also pulls every contact foot to its footprint
    (mean xy over the contact run after the first half). Returns the pose and its
    per-frame evaluation (without the footprint pull).
    """
    cfg = pb.config
    first = (cfg.warm_start_iterations + 1) // 2
    ev = evaluate(pose, jacobian=True, coupled=False)
    pose, ev = _frame_lm(pb, evaluate, pose, ev, first, None)
    if cfg.anchor_weight > 0.0 and cfg.warm_start_iterations > first:
        anchors = run_means(ev.feet[..., :2], pb.contacts)
        pose, ev = _frame_lm(pb, evaluate, pose, ev, cfg.warm_start_iterations - first, anchors)
    return pose, ev


def _anchor_rows(pb: _Problem, ev: Evaluation, anchors: FloatArray | None) -> list[FrameResidual]:
    if anchors is None:
        return []
    return [anchor_residual(ev.feet, ev.feet_jac, anchors, pb.contacts, pb.config.anchor_weight)]


def _frame_lm(
    pb: _Problem,
    evaluate: _Evaluator,
    pose: Pose,
    ev: Evaluation,
    iterations: int,
    anchors: FloatArray | None,
) -> tuple[Pose, Evaluation]:
    """``iterations`` per-frame LM steps, each frame with its own damping and acceptance;
    ``anchors`` (T, 2, 2): footprints the contact feet are pulled to."""
    cfg = pb.config
    assert ev.system is not None
    damping = np.full(
        pb.n_frames, max(cfg.initial_damping * ev.system.mean_diagonal(), cfg.min_damping)
    )
    pinned = np.zeros(ev.gaps.shape, dtype=np.bool_)
    extra = _anchor_rows(pb, ev, anchors)
    cost = ev.frame_cost + sum((r.frame_cost() for r in extra), np.zeros(pb.n_frames))
    for _ in range(iterations):
        system = ev.system
        assert system is not None
        rows = extra + ([pin_rows(ev, pinned, cfg.penetration_weight)] if pinned.any() else [])
        if rows:
            system = system.copy_frames()
            system.add_frames(rows)
        free = free_coordinates(pose, system.g, pb.lower, pb.upper)
        lam = damping
        guarded = guarded_step(
            pb, ev, system, pinned, lam, partial(solve_frames, free=free, damping=lam)
        )
        assert guarded is not None
        trial = projected_step(pose, guarded.step, pb.lower, pb.upper)
        trial_ev = evaluate(trial, jacobian=True, coupled=False)
        trial_extra = _anchor_rows(pb, trial_ev, anchors)
        trial_cost = trial_ev.frame_cost + sum(
            (r.frame_cost() for r in trial_extra), np.zeros(pb.n_frames)
        )
        better = trial_cost < cost
        pose = _select(better, trial, pose)
        ev = _select_evaluation(better, trial_ev, ev)
        extra = _anchor_rows(pb, ev, anchors)
        cost = np.where(better, trial_cost, cost)
        pinned = np.where(better[:, None], guarded.active, pinned)
        damping = np.maximum(
            np.where(better, damping * cfg.damping_down, damping * cfg.damping_up), cfg.min_damping
        )
    return pose, ev


def _select(mask: BoolArray, a: Pose, b: Pose) -> Pose:
    return Pose(
        np.where(mask[:, None], a.base_pos, b.base_pos),
        np.where(mask[:, None, None], a.base_rot, b.base_rot),
        np.where(mask[:, None], a.joints, b.joints),
    )


def _select_evaluation(mask: BoolArray, a: Evaluation, b: Evaluation) -> Evaluation:
    """Per frame, ``a`` where ``mask`` else ``b`` (per-frame evaluations only)."""
    if mask.all():
        return a
    if not mask.any():
        return b
    assert a.gap_jac is not None and b.gap_jac is not None
    assert a.system is not None and b.system is not None
    m2, m3 = mask[:, None], mask[:, None, None]
    system = _System(
        np.where(m3, a.system.hd, b.system.hd),
        a.system.h1,
        a.system.h2d,
        a.system.h2r,
        np.where(m2, a.system.g, b.system.g),
    )
    assert a.feet_jac is not None and b.feet_jac is not None
    return Evaluation(
        {name: np.where(mask, c, b.frame_costs[name]) for name, c in a.frame_costs.items()},
        {},
        np.where(m2, a.gaps, b.gaps),
        np.where(m3, a.gap_jac, b.gap_jac),
        np.where(m3, a.feet, b.feet),
        np.where(mask[:, None, None, None], a.feet_jac, b.feet_jac),
        system,
        None if a.soles is None or b.soles is None else np.where(m3, a.soles, b.soles),
        None
        if a.soles_jac is None or b.soles_jac is None
        else np.where(mask[:, None, None, None], a.soles_jac, b.soles_jac),
    )


@dataclass
class _ClipResult:
    pose: Pose
    evaluation: Evaluation
    iterations: int
    rejected: int
    converged: bool
    initial_cost: float


def whole_clip(pb: _Problem, evaluate: _Evaluator, pose: Pose, ev: Evaluation) -> _ClipResult:
    """Levenberg-Marquardt on all frames together (banded normal equations) from ``pose``
    and its per-frame evaluation ``ev`` (consumed)."""
    cfg = pb.config
    ev = evaluate.add_coupling(ev, pose)
    cost = initial = ev.cost()
    damping = -1.0
    iterations = rejected = streak = 0
    converged = False
    pinned = np.zeros(ev.gaps.shape, dtype=np.bool_)
    while iterations < cfg.max_iterations:
        iterations += 1
        system = ev.system
        assert system is not None
        if damping < 0:
            damping = max(cfg.initial_damping * system.mean_diagonal(), cfg.min_damping)
        free = free_coordinates(pose, system.g, pb.lower, pb.upper)
        lam = damping
        guarded = guarded_step(
            pb, ev, system, pinned, lam, partial(solve_banded, free=free, damping=lam)
        )
        trial_ev = None
        if guarded is not None:
            trial = projected_step(pose, guarded.step, pb.lower, pb.upper)
            last = iterations == cfg.max_iterations
            trial_ev = evaluate(trial, jacobian=not last, coupled=True)
        if guarded is None or trial_ev is None or not trial_ev.cost() < cost:
            rejected += 1
            streak += 1
            damping *= cfg.damping_up
            if streak >= cfg.max_rejections:
                break
            continue
        streak = 0
        decrease = (cost - trial_ev.cost()) / max(cost, 1e-300)
        pose, ev, cost = trial, trial_ev, trial_ev.cost()
        pinned = guarded.active
        damping = max(damping * cfg.damping_down, cfg.min_damping)
        if decrease < cfg.tolerance:
            converged = True
            break
        if ev.system is not None and pinned.any():
            ev.system.add_frames([pin_rows(ev, pinned, cfg.penetration_weight)])
    return _ClipResult(pose, ev, iterations, rejected, converged, initial)
