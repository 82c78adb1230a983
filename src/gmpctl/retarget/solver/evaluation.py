"""Evaluating the residuals and their Gauss-Newton blocks, ``chunk_frames`` frames at a time."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gmpctl.retarget.kinematics import (
    Pose,
    combination_jacobians,
    combination_values,
    forward_kinematics,
)
from gmpctl.retarget.losses import (
    DiagonalResidual,
    FrameResidual,
    PairResidual,
    Residual,
    direction_residual,
    foot_height_residual,
    foot_velocity_residual,
    orientation_residual,
    orientation_smoothness_residual,
    penetration_residual,
    point_residual,
    posture_residual,
    smoothness_residual,
    sole_height_residual,
)
from gmpctl.retarget.solver.common import PAPER_TERMS, BoolArray, FloatArray
from gmpctl.retarget.solver.problem import _Problem
from gmpctl.retarget.solver.system import _System

# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Costs at a pose, the foot points' floor gaps and (optionally) the Gauss-Newton system."""

    frame_costs: dict[str, FloatArray]
    """(T,) weighted cost in each frame of every per-frame term."""
    clip_costs: dict[str, float]
    """Weighted cost of every coupled term."""
    gaps: FloatArray
    """(T, Pg) height above the margin of each foot collision point's lowest point."""
    gap_jac: FloatArray | None
    """(T, Pg, n) Jacobian of ``gaps``."""
    feet: FloatArray
    """(T, 2, 3) contact keypoints."""
    feet_jac: FloatArray | None
    """(T, 2, 3, n) their Jacobians."""
    system: _System | None
    soles: FloatArray | None = None
    """(T, Ps, 3) the sole points (whose velocity pins a rolling foot's pivot)."""
    soles_jac: FloatArray | None = None
    """(T, Ps, 3, n) their Jacobians."""

    @property
    def costs(self) -> dict[str, float]:
        """Weighted cost of every term."""
        out = {name: float(np.sum(c)) for name, c in self.frame_costs.items()}
        out.update(self.clip_costs)
        return out

    @property
    def frame_cost(self) -> FloatArray:
        """(T,) cost of the per-frame terms in each frame."""
        result: FloatArray = np.sum(list(self.frame_costs.values()), axis=0)
        return result

    def cost(self) -> float:
        return float(sum(self.costs.values()))


def _window(pb: _Problem, start: int, stop: int) -> tuple[FloatArray, FloatArray, BoolArray]:
    return pb.seg_target[start:stop], pb.root_target[start:stop], pb.contacts[start:stop]


@dataclass(frozen=True, eq=False)
class _Accumulator:
    """What the chunks of one evaluation fill in."""

    frame_costs: dict[str, FloatArray]
    clip_costs: dict[str, float]
    gaps: FloatArray
    gap_jac: FloatArray | None
    feet: FloatArray
    feet_jac: FloatArray | None
    system: _System | None
    soles: FloatArray
    soles_jac: FloatArray | None

    @classmethod
    def empty(
        cls, n_frames: int, n_geo: int, n_sole: int, n_dof: int, jacobian: bool
    ) -> _Accumulator:
        return cls(
            frame_costs={},
            clip_costs={},
            gaps=np.empty((n_frames, n_geo)),
            gap_jac=np.empty((n_frames, n_geo, n_dof)) if jacobian else None,
            feet=np.empty((n_frames, 2, 3)),
            feet_jac=np.empty((n_frames, 2, 3, n_dof)) if jacobian else None,
            system=_System.zeros(n_frames, n_dof) if jacobian else None,
            soles=np.empty((n_frames, n_sole, 3)),
            soles_jac=np.empty((n_frames, n_sole, 3, n_dof)) if jacobian else None,
        )

    def add(self, name: str, res: Residual, frames: slice = slice(None)) -> None:
        """Cost of a residual of the given frames."""
        if isinstance(res, FrameResidual | DiagonalResidual):
            if name not in self.frame_costs:
                self.frame_costs[name] = np.zeros(self.gaps.shape[0])
            self.frame_costs[name][frames] += res.frame_cost()
        else:
            self.clip_costs[name] = self.clip_costs.get(name, 0.0) + res.cost()

    def evaluation(self) -> Evaluation:
        return Evaluation(
            self.frame_costs,
            self.clip_costs,
            self.gaps,
            self.gap_jac,
            self.feet,
            self.feet_jac,
            self.system,
            self.soles,
            self.soles_jac,
        )


@dataclass(eq=False)
class _Evaluator:
    """Evaluates the objective at poses, chunk by chunk of ``chunk_frames`` frames.

    Per chunk the kinematics, residuals and their Gauss-Newton blocks are computed while
    they are in cache; terms that need no kinematics run on the whole clip.
    """

    problem: _Problem
    buffers: dict[int, FloatArray] = field(default_factory=dict)
    """Combination Jacobian arrays by frame count, reused between calls."""

    def __call__(self, pose: Pose, jacobian: bool, coupled: bool) -> Evaluation:
        """All terms at ``pose`` (``coupled``: with foot velocity and smoothness)."""
        pb, cfg = self.problem, self.problem.config
        acc = _Accumulator.empty(
            pb.n_frames, pb.geometry.radius.size, pb.sole.size, pb.n_dof, jacobian
        )
        step = max(cfg.chunk_frames, 1)
        for start in range(0, pb.n_frames, step):
            stop = min(start + step, pb.n_frames)
            reach = min(stop + 1, pb.n_frames) if coupled else stop
            self._chunk(pose, (start, stop, reach), acc, coupled)
        for name, res in self._clip_terms(pose, jacobian, True, coupled).items():
            acc.add(name, res)
            if acc.system is not None:
                acc.system.add(res)
        return acc.evaluation()

    def _chunk(
        self,
        pose: Pose,
        frames: tuple[int, int, int],
        acc: _Accumulator,
        coupled: bool,
    ) -> None:
        """Terms of frames start..stop-1 and, when coupled, the foot velocity of the
        frame pairs in start..reach-1 (reach = stop + 1 except at the clip's end)."""
        pb, cfg = self.problem, self.problem.config
        start, stop, reach = frames
        fk = forward_kinematics(pb.robot.tree, pose.frames(slice(start, reach)), pb.points)
        vals = combination_values(fk, pb.pattern)
        jac: FloatArray | None = None
        if acc.system is not None:
            jac = combination_jacobians(fk, pb.pattern, self.buffers.get(reach - start))
            self.buffers[reach - start] = jac
        m, own = stop - start, slice(start, stop)
        terms = self._frame_terms(vals[:m], None if jac is None else jac[:m], start, stop)
        for name, res in terms.items():
            acc.add(name, res, own)
        acc.gaps[own] = vals[:m, pb.foot_points, 2] - pb.geometry.radius - cfg.penetration_margin
        acc.feet[own] = vals[:m, pb.feet]
        soles = vals[:, pb.foot_points][:, pb.sole]
        acc.soles[own] = soles[:m]
        sole_jac = None if jac is None else jac[:, pb.foot_points][:, pb.sole]
        if acc.gap_jac is not None and acc.feet_jac is not None and jac is not None:
            acc.gap_jac[own] = jac[:m, pb.foot_points, 2]
            acc.feet_jac[own] = jac[:m, pb.feet]
        if acc.soles_jac is not None and sole_jac is not None:
            acc.soles_jac[own] = sole_jac[:m]
        pairs: list[PairResidual] = []
        if coupled and reach - start > 1:
            feet_jac = None if jac is None else jac[:, pb.feet]
            pairs.append(self._foot_velocity(vals[:, pb.feet], feet_jac, start, reach))
            acc.add("foot_velocity", pairs[-1])
            pairs.append(self._sole_velocity(soles, sole_jac, start, reach))
            acc.add("sole_velocity", pairs[-1])
        if acc.system is not None:
            acc.system.window(start, stop).add_frames(list(terms.values()))
            for pair in pairs:
                acc.system.window(start, reach).add_pair(pair)

    def _foot_velocity(
        self, feet: FloatArray, jac: FloatArray | None, start: int, stop: int
    ) -> PairResidual:
        pb, cfg = self.problem, self.problem.config
        return foot_velocity_residual(
            feet, jac, pb.contacts[start:stop], pb.fps, cfg.beta * cfg.foot_velocity_weight
        )

    def _sole_velocity(
        self, soles: FloatArray, jac: FloatArray | None, start: int, stop: int
    ) -> PairResidual:
        """The sole points' velocity between frames where both touch: pins
        the pivot of a rolling foot (the toe in heel-off, the heel at heel strike); the
        foot's weight split over its sole points."""
        pb, cfg = self.problem, self.problem.config
        per_foot = np.bincount(pb.geometry.foot[pb.sole], minlength=2).max()
        weight = cfg.beta * cfg.foot_velocity_weight / max(int(per_foot), 1)
        return foot_velocity_residual(soles, jac, pb.sole_contacts[start:stop], pb.fps, weight)

    def add_coupling(self, ev: Evaluation, pose: Pose) -> Evaluation:
        """``ev`` (a per-frame evaluation at ``pose``, consumed) with the coupled terms."""
        pb = self.problem
        system = ev.system
        acc = _Accumulator(
            dict(ev.frame_costs),
            dict(ev.clip_costs),
            ev.gaps,
            ev.gap_jac,
            ev.feet,
            ev.feet_jac,
            system,
            ev.soles if ev.soles is not None else np.empty((pb.n_frames, 0, 3)),
            ev.soles_jac,
        )
        pair = self._foot_velocity(ev.feet, ev.feet_jac, 0, pb.n_frames)
        acc.add("foot_velocity", pair)
        if system is not None and pb.n_frames > 1:
            system.add_pair(pair)
        if ev.soles is not None:
            sole_pair = self._sole_velocity(ev.soles, ev.soles_jac, 0, pb.n_frames)
            acc.add("sole_velocity", sole_pair)
            if system is not None and pb.n_frames > 1:
                system.add_pair(sole_pair)
        for name, res in self._clip_terms(pose, system is not None, False, True).items():
            acc.add(name, res)
            if system is not None:
                system.add(res)
        return acc.evaluation()

    def _frame_terms(
        self, vals: FloatArray, jac: FloatArray | None, start: int, stop: int
    ) -> dict[str, FrameResidual]:
        """The kinematic per-frame terms of frames start..stop-1."""
        pb, cfg = self.problem, self.problem.config
        seg_target, root_target, contacts = _window(pb, start, stop)

        def j(index: slice) -> FloatArray | None:
            return None if jac is None else jac[:, index]

        feet, geo = vals[:, pb.feet], vals[:, pb.foot_points]
        terms: dict[str, FrameResidual] = {
            "vec": direction_residual(
                vals[:, pb.segments], j(pb.segments), seg_target, pb.seg_weight
            ),
            "root": point_residual(
                vals[:, pb.root.start],
                None if jac is None else jac[:, pb.root.start],
                root_target,
                pb.root_weight,
            ),
            "foot_height": self._foot_height(
                feet, geo, j(pb.feet), j(pb.foot_points), contacts, pb.sole_contacts[start:stop]
            ),
            "penetration": penetration_residual(
                geo,
                j(pb.foot_points),
                pb.geometry.radius,
                cfg.penetration_margin,
                cfg.penetration_weight,
            ),
        }
        return terms

    def _foot_height(
        self,
        feet: FloatArray,
        geo: FloatArray,
        feet_jac: FloatArray | None,
        geo_jac: FloatArray | None,
        contacts: BoolArray,
        sole_contacts: BoolArray,
    ) -> FrameResidual:
        pb = self.problem
        if pb.config.contact_height == "keypoint":
            return foot_height_residual(
                feet,
                feet_jac,
                pb.sole_height,
                contacts,
                pb.config.beta * pb.config.foot_height_weight,
            )
        return sole_height_residual(
            geo[:, pb.sole],
            None if geo_jac is None else geo_jac[:, pb.sole],
            pb.geometry.radius[pb.sole],
            np.arange(pb.sole.size),
            sole_contacts,
            pb.sole_weight,
        )

    def _clip_terms(
        self, pose: Pose, jacobian: bool, per_frame: bool, coupled: bool
    ) -> dict[str, Residual]:
        """Terms that need no kinematics: per frame orientation and posture; coupled the
        smoothness terms."""
        pb, cfg = self.problem, self.problem.config
        terms: dict[str, Residual] = {}
        if per_frame:
            terms["orientation"] = orientation_residual(
                pose.base_rot, pb.orient_target, cfg.base_orientation_weight, pb.n_dof, jacobian
            )
            terms["posture"] = posture_residual(pose.joints, pb.default, cfg.posture_weight)
        if coupled:
            terms["smooth"] = smoothness_residual(
                pose.base_pos, pose.joints, cfg.gamma * cfg.smooth_base_position_weight, cfg.gamma
            )
            terms["smooth_orientation"] = orientation_smoothness_residual(
                pose.base_rot, cfg.gamma * cfg.smooth_base_orientation_weight, jacobian
            )
        return terms


def cost_breakdown(costs: dict[str, float]) -> dict[str, float]:
    """Weighted cost of every term, the paper groups and the total."""
    out = dict(costs)
    for group in ("L_vec", "L_foot", "L_smo"):
        out[group] = sum(v for k, v in costs.items() if PAPER_TERMS.get(k) == group)
    out["total"] = float(sum(costs.values()))
    return out
