"""Gait sources: when and how high each foot should be off the floor, per environment.

The task pays for stepping when and where a *gait source* steps (profile
``rewards.gait``) and shows the source's next targets to the policy (observation block
``gait``):

* ``reference`` (GMP): the foot contacts and sole heights of the prior's own reference
  frame, read off its keypoints (:func:`reference_gait`). The gait is the prior's: its
  stride, its timing, its swing height; nothing is hand-made.
* ``clock`` (the practitioners' baseline, unitree_rl_gym's G1 setup): a fixed-period
  alternating clock (:func:`clock_gait`) with a sine-shaped swing height.

Both give ``contact (B, 2)`` (bool, left then right) and ``height (B, 2)`` (m of sole
above the floor).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch

from gmpctl.core.features import CONTACT_SPEED, FeatureLayout
from gmpctl.core.robot_profile.sections import Feet

if TYPE_CHECKING:
    from gmpctl.locomotion.config import TaskConfig

#: A reference foot touches when its sole is this close to the floor (m) and it moves
#: slower than :data:`~gmpctl.core.features.CONTACT_SPEED` horizontally. On the G1's
#: retargeted data, contact soles sit 1.6-5.4 mm up (10th-90th percentile), swing soles
#: 10-118 mm, swing feet move 0.9-3.1 m/s (``scripts/gait_stats.py``).
REF_CONTACT_HEIGHT = 0.025

#: The clock baseline: period (s), stance share of the period, swing apex (m): the values
#: of unitree_rl_gym's G1 config (period 0.8 s, stance while phase < 0.55, right foot half
#: a period behind, swing height 0.08 m).
CLOCK_PERIOD = 0.8
CLOCK_STANCE = 0.55
CLOCK_SWING_HEIGHT = 0.08


def reference_gait(
    layout: FeatureLayout,
    raw: torch.Tensor,
    feet: tuple[int, int],
    sole: torch.Tensor,
    toes: tuple[int, int] | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Contacts and sole heights of raw reference frames ``(B, D)``; ``feet`` are the foot
    keypoints' indices in the layout, ``sole (2,)`` their keypoint-to-sole heights.

    ``toes`` (profile ``feet.*.toe``, keypoints at sole level): a foot is also in contact
    while its toe is on the floor and slow, as the robot's contacts count any part of the
    sole. Without them a heel-off is a swing: on the G1's reference at 1.0 m/s each foot
    is then in contact 47% of the frames, with no double support and 7% of the frames in
    flight, where with them it is 60%, with 20% double support and no flight
    (``scripts/gait_reward_landscape.py``)."""
    contact, height = _on_floor(layout, raw, feet)
    height = height - sole
    contact = (height < REF_CONTACT_HEIGHT) & contact
    if toes is not None:
        toe_down, toe_height = _on_floor(layout, raw, toes)
        contact = contact | ((toe_height < REF_CONTACT_HEIGHT) & toe_down)
    return contact, height.clamp(min=0.0)


def toe_keys(names: Sequence[str], feet: Feet) -> tuple[int, int] | None:
    """The indices in ``names`` of the profile's toe keypoints (``feet.*.toe``), or None
    where the profile names none: the ``toes`` of :func:`reference_gait`."""
    left, right = feet.left.toe, feet.right.toe
    if left is None or right is None:
        return None
    return names.index(left), names.index(right)


def _on_floor(
    layout: FeatureLayout, raw: torch.Tensor, keys: tuple[int, int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """Of keypoints ``keys`` in raw frames ``(B, D)``: whether they move slower than
    :data:`CONTACT_SPEED` horizontally ``(B, 2)``, and their height above the floor."""
    s = layout.slices
    n, k = raw.shape[0], len(layout.keypoint_names)
    p_key = raw[:, s["p_key"]].view(n, k, 3)[:, list(keys)]
    v_key = raw[:, s["v_key"]].view(n, k, 3)[:, list(keys)]
    speed = (v_key[..., :2] + raw[:, None, s["v_base"]][..., :2]).norm(dim=-1)
    return speed < CONTACT_SPEED, raw[:, s["height"]] + p_key[..., 2]


def clock_phase(time_s: torch.Tensor, period: float = CLOCK_PERIOD) -> torch.Tensor:
    """``(B,)`` clock phase in [0, 1) at ``time_s``."""
    return torch.remainder(time_s / period, 1.0)


def clock_gait(
    time_s: torch.Tensor,
    moving: torch.Tensor,
    *,
    period: float = CLOCK_PERIOD,
    stance: float = CLOCK_STANCE,
    swing_height: float = CLOCK_SWING_HEIGHT,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The clock's contacts and sole heights at ``time_s (B,)``; environments not
    ``moving`` stand on both feet."""
    phase = clock_phase(time_s, period)
    phases = torch.stack((phase, torch.remainder(phase + 0.5, 1.0)), dim=1)
    contact = phases < stance
    progress = ((phases - stance) / (1.0 - stance)).clamp(0.0, 1.0)
    height = swing_height * torch.sin(math.pi * progress) * (~contact)
    still = ~moving[:, None]
    return contact | still, height * (~still)


def contact_match(contact: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``(B,)`` share of feet whose contact equals the target's."""
    return (contact == target).float().mean(dim=1)


def timing_mismatch(
    contact: torch.Tensor, last_contact: torch.Tensor, target: torch.Tensor, seen: torch.Tensor
) -> torch.Tensor:
    """``(B,)`` number of the feet's contact events out of the gait's phase: a lift-off
    (``last_contact`` and not ``contact``) while the gait's foot is in stance, or a
    touch-down while it swings. Touch-downs of feet not yet ``seen`` on the floor since
    the reset (a reset's first landing) do not count.

    Per-frame agreement (:func:`contact_match`) is half earned by a shuffle that taps its
    feet five times a second under a gait that steps once; this counts each out-of-phase
    tap. Events that come after the gait's own (a lagging copy of its timing) cost
    nothing; early ones do.
    """
    lift_off = last_contact & ~contact & target
    touch_down = ~last_contact & contact & seen & ~target
    return (lift_off | touch_down).float().sum(dim=1)


def foot_height_kernel(height: torch.Tensor, target: torch.Tensor, sigma: float) -> torch.Tensor:
    """``(B,)`` exp(-sum_f (h_f - h_ref_f)^2 / sigma)."""
    return torch.exp(-((height - target) ** 2).sum(dim=1) / sigma)


class GaitPhase:
    """The reference's gait phase in the clock's convention, estimated from one foot's
    contacts, so that a GMP policy observes its gait source's phase as the clock baseline
    observes its clock (block ``clock_phase``: sin and cos of it).

    Phase 0 is the foot's touch-down; it rises to :data:`CLOCK_STANCE` at its lift-off
    and to 1 at the next touch-down, as the clock's left foot does. Within a stance (or
    swing) the progress is ``elapsed / (elapsed + remaining)``: ``elapsed`` the frames
    since the phase began, ``remaining`` the frames still expected, from the last
    stance's (swing's) length and, where the reference's own next frames are known (the
    gait preview), bounded by when they show the next event. The reference's gait is
    the prior's, not periodic: its period and stance share vary with the command and
    within a walk, and the estimate follows them one phase late.
    """

    def __init__(self, n: int, dt: float, smooth: bool = False) -> None:
        stance = round(CLOCK_PERIOD * CLOCK_STANCE / dt)
        self._default = torch.tensor([round(CLOCK_PERIOD / dt) - stance, stance]).float()
        self.stance = torch.ones(n, dtype=torch.bool)
        self.elapsed = torch.zeros(n)
        self.length = self._default.repeat(n, 1)  # frames of the last swing, stance
        self.smooth = smooth
        """``task.gait_phase_smooth``: the phase is integrated (:meth:`update`), not
        recomputed each frame; the estimate jumped by more than 0.1 four times a second."""
        self.value = torch.zeros(n)  # the integrated phase (smooth)

    def reset(self, ids: torch.Tensor, contact: torch.Tensor) -> None:
        """Restart ``ids`` at the start of a phase: stance where ``contact (k,)``."""
        self.stance[ids] = contact
        self.elapsed[ids] = 0.0
        self.length[ids] = self._default
        self.value[ids] = torch.where(contact, 0.0, CLOCK_STANCE)

    def update(
        self,
        ids: torch.Tensor,
        contact: torch.Tensor,
        preview: torch.Tensor | None = None,
        frames: tuple[int, ...] = (),
    ) -> None:
        """One frame on for ``ids``, whose foot's contact is now ``contact (k,)``; with
        ``smooth``, the phase moves toward its next event's (lift-off at
        :data:`CLOCK_STANCE`, touch-down at 1) by the share of it one frame is of the
        frames still expected (``preview (k, K)``: as :meth:`phase`'s), without jumps:
        an early event leaves it behind to catch up, a late one holds it at the event's
        phase."""
        stance, elapsed = self.stance[ids], self.elapsed[ids]
        changed = contact != stance
        ended = ids[changed]
        self.length[ended, stance[changed].long()] = (elapsed[changed] + 1).clamp(2, 150)
        self.elapsed[ids] = torch.where(changed, 0.0, elapsed + 1)
        self.stance[ids] = contact
        if self.smooth:
            remaining = self._remaining(ids, preview, frames)
            value = self.value[ids]
            target = torch.where(contact, CLOCK_STANCE, 1.0)
            ahead = torch.remainder(target - value, 1.0)
            ahead = torch.where(ahead > 0.75, 0.0, ahead)  # past its event: wait for it
            self.value[ids] = torch.remainder(value + ahead / remaining, 1.0)

    def _remaining(
        self, ids: torch.Tensor | None, preview: torch.Tensor | None, frames: tuple[int, ...]
    ) -> torch.Tensor:
        """Frames still expected in the current phase of ``ids`` (all if None), from the
        last one's length and, where known, the foot's contacts ``frames`` ahead."""
        sel = slice(None) if ids is None else ids
        stance, elapsed = self.stance[sel], self.elapsed[sel]
        remaining = (self.length[sel].gather(1, stance.long()[:, None])[:, 0] - elapsed).clamp(
            min=1.0
        )
        if preview is not None and frames:
            change = preview != stance[:, None]
            seen = change.any(dim=1)
            first = change.float().argmax(dim=1)
            ks = torch.tensor(frames, dtype=torch.float32)
            before = torch.where(first > 0, ks[(first - 1).clamp(min=0)], 0.0) + 1
            bounded = torch.minimum(torch.maximum(remaining, before), ks[first])
            remaining = torch.where(seen, bounded, torch.maximum(remaining, ks[-1] + 1))
        return remaining

    def phase(
        self, preview: torch.Tensor | None = None, frames: tuple[int, ...] = ()
    ) -> torch.Tensor:
        """``(B,)`` phase in [0, 1); ``preview (B, K)``: the foot's contacts ``frames``
        (increasing) ahead, when known (with ``smooth``: the integrated phase)."""
        if self.smooth:
            return self.value.clone()
        elapsed = self.elapsed
        progress = elapsed / (elapsed + self._remaining(None, preview, frames))
        return torch.where(
            self.stance, CLOCK_STANCE * progress, CLOCK_STANCE + (1 - CLOCK_STANCE) * progress
        )


def gait_phase_of(config: TaskConfig, n: int, dt: float) -> GaitPhase | None:
    """The reference's phase estimate of ``n`` environments, where the task observes it
    (``task.gait_phase``)."""
    return GaitPhase(n, dt, config.gait_phase_smooth) if config.gait_phase else None
