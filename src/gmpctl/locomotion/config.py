"""Settings of the locomotion task and its training (recorded in the policy artifact)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from gmpctl.core.commands import CommandConfig

Guidance = Literal["gmp", "none", "amp", "clock"]
Anchor = Literal["reset", "continuous", "drift", "interval", "touchdown"]
ActionBase = Literal["default", "reference"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Randomization(_Model):
    """Domain randomisation, drawn per environment at every reset (pushes during episodes)."""

    friction: tuple[float, float] = Field(default=(0.5, 1.25), description="Floor friction.")
    added_mass_kg: tuple[float, float] = Field(
        default=(-1.0, 3.0), description="Mass added to the base body, kg."
    )
    gain_scale: tuple[float, float] = Field(
        default=(0.9, 1.1), description="Scale of every PD gain pair (kp, kd)."
    )
    push_interval_s: float = Field(default=8.0, gt=0, description="Mean time between pushes.")
    push_velocity: float = Field(default=0.5, ge=0, description="Max xy velocity kick, m/s.")
    obs_noise: float = Field(
        default=1.0, ge=0, description="Scale of the observation noise (0: none)."
    )

    @classmethod
    def off(cls) -> Randomization:
        """No randomisation: nominal friction, mass and gains, no pushes, no noise."""
        return cls(
            friction=(1.0, 1.0),
            added_mass_kg=(0.0, 0.0),
            gain_scale=(1.0, 1.0),
            push_velocity=0.0,
            obs_noise=0.0,
        )


class TaskConfig(_Model):
    """The environment: episodes, termination, guidance, commands, randomisation."""

    episode_s: float = Field(default=20.0, gt=0, description="Episode length (time-out), s.")
    guidance: Guidance = Field(
        default="gmp",
        description="gmp (the prior's reference), none (pure RL), amp, or clock (pure RL "
        "with a fixed gait clock and its phase rewards: the practitioners' baseline).",
    )
    gait: bool = Field(
        default=True,
        description="Gait rewards (profile rewards.gait) and the gait observation block from "
        "the gait source: the GMP reference's foot contacts and heights (gmp) or the clock "
        "(clock). Off: the ablation (gmp) or no effect (none, amp).",
    )
    gait_preview: tuple[int, ...] = Field(
        default=(),
        description="Frames ahead (at the control rate) at which the policy also observes "
        "the gait source's foot contacts and sole heights (block gait_preview): the "
        "reference's own next steps (gmp: the reference is generated that many frames "
        "ahead) or the clock's. A one-frame target gives the policy no time to shift its "
        "weight before a lift-off; a clock's phase does. Empty: no preview.",
    )
    gait_phase: bool = Field(
        default=False,
        description="gmp: the policy also observes its reference's gait phase as the clock "
        "baseline observes its clock (block clock_phase, sin and cos; estimated from the "
        "reference's left-foot contacts, gait.GaitPhase), so a policy trained on the clock "
        "can be warm-started on GMP with the same meaning of that input. Off: the "
        "reference's gait is shown only as contacts and heights (gait, gait_preview).",
    )
    gait_phase_smooth: bool = Field(
        default=False,
        description="gait_phase: integrate the observed phase frame by frame toward its "
        "next event (lift-off, touch-down) instead of recomputing it from the elapsed and "
        "expected frames, which jumped by more than 0.1 four times a second at 1.0 m/s "
        "(the clock's phase moves 0.025 a frame; scripts/gait_phase_quality.py).",
    )
    imitation_gate: float | None = Field(
        default=None,
        gt=0,
        description="sigma of a velocity-tracking gate on the imitation terms (guidance "
        "joint_pos and keypoint_pos, gait contact_match and foot_height): each is multiplied "
        "by exp(-|v_xy - c_xy|^2 / sigma), the base velocity in the heading frame (m/s), so "
        "following the reference pays only while the command is followed. Without it a "
        "robot standing beside a walking reference earns more than one walking out of its "
        "phase (scripts/reward_breakdown.py). None: no gate.",
    )
    imitation_gate_yaw: float | None = Field(
        default=None,
        gt=0,
        description="With imitation_gate: sigma of the gate's yaw-rate factor, "
        "exp(-(w_z - c_yaw)^2 / sigma) (rad/s), so a base that swings in yaw (the clock and "
        "GMP policies: 0.8-1.3 rad/s RMS at 1.0 m/s, their references 0.12) keeps less of "
        "the imitation reward. None: the gate reads the linear velocity only.",
    )
    imitation_gate_tau: float | None = Field(
        default=None,
        gt=0,
        description="With imitation_gate: the gate compares the command with an exponential "
        "moving average of the base velocity (heading-frame xy and yaw rate) of this time "
        "constant (s), not with the instantaneous velocity. A walk's velocity swings within "
        "each stride (the retargeted human walks: 0.14 m/s RMS about their 1 s mean), so the "
        "instantaneous gate pays a human-like walker 0.83 (sigma 0.1) or 0.70 (sigma 0.05) "
        "of the imitation terms and a gliding shuffle all of them. None: instantaneous.",
    )
    yaw_tracking_averaged: bool = Field(
        default=False,
        description="The yaw-rate tracking term compares the yaw command with the moving "
        "average of imitation_gate_tau, not with the instantaneous yaw rate. A walking "
        "G1's base swings in yaw within each stride (1.9-4.2 rad/s RMS at 1.0 m/s, "
        "scripts/jitter.py), so the instantaneous kernel, exp(-err^2 / 0.25), pays almost "
        "nothing whichever way the robot turns on average and gives the turn command no "
        "gradient. Needs imitation_gate_tau.",
    )
    imitation_gate_ramp_steps: float = Field(
        default=0.0,
        ge=0,
        description="With imitation_gate: environment steps over which the gate is ramped "
        "in, from no gate (the imitation terms paid in full) to the full gate: the terms "
        "are multiplied by 1 - r + r * gate, r = min(1, steps / this). Gated from the first "
        "step, a robot that cannot yet track its command is paid almost nothing for "
        "imitation, and nothing pays for staying up (a run from scratch learnt to stay up "
        "4x slower). 0: the full gate from the start.",
    )
    imitation_gate_gait: bool = Field(
        default=True,
        description="With imitation_gate: the gait terms (gait contact_match and "
        "foot_height) are gated with the guidance terms. Off: only joint_pos and "
        "keypoint_pos are gated and the gait terms are paid in full, the way the known-good "
        "G1 setups pay their phase reward whatever the velocity error (gated, a larger gait "
        "weight from scratch earned the same share of the gait terms at every iteration: "
        "docs/walking.md).",
    )
    r_dof: bool = Field(default=True, description="The joint-angle guidance term (ablation).")
    r_keypos: bool = Field(default=True, description="The keypoint guidance term (ablation).")
    anchor: Anchor = Field(
        default="drift",
        description="drift (default): the reference rolls out from its own output and is "
        "re-anchored to the robot's measured state at resets and whenever the robot's "
        "joints are farther than reanchor_error from it; continuous: re-anchored every "
        "step, m_{t+1} = f(c, m_t) of the robot's own m_t (a reference one frame ahead of "
        "wherever the robot is, which pays for standing); reset: re-anchored at resets only; "
        "interval: as drift, and also re-anchored every reanchor_every_s of an episode, "
        "so the reference's gait phase is the "
        "robot's own (what the prior would do next from where the robot is, over the "
        "next interval); touchdown: as drift, and also re-anchored when a foot of the "
        "robot touches down (filtered contact, after at least reanchor_min_air s in the "
        "air) while the reference's foot on that side is off the floor or has been down "
        "longer than reanchor_phase_tol, so a robot that "
        "steps out of the reference's phase gets a reference in its own phase (what the "
        "prior does next from the robot's landing) instead of paying less than standing.",
    )
    stand_reference: bool = Field(
        default=False,
        description="gmp: while an environment's command is a stand command (below 0.1 m/s "
        "and 0.1 rad/s, as the gait terms read it), its reference is re-anchored every step "
        "to the robot's standing frame (the default pose, upright, at rest), so the frame "
        "the policy follows is what the prior does from standing. Off: the prior's own "
        "reference under a zero command, which after a walk walks on (the shipped command "
        "encoder's at 0.17 m/s).",
    )
    action_base: ActionBase = Field(
        default="default",
        description="What the policy's action is an offset from: default (PD targets "
        "q_default + action_scale * a, the paper's) or reference (gmp only: PD targets "
        "q_ref + action_scale * a, q_ref the joints of the reference frame m_{t+1} the "
        "policy observes; the policy learns a residual on the prior's walk, so a zero "
        "action already steps as the reference does).",
    )
    action_filter: float | None = Field(
        default=None,
        gt=0,
        lt=1,
        description="Low-pass filter of the actions (gmpctl.locomotion.actions): the PD "
        "targets follow a_f <- alpha * a + (1 - alpha) * a_f. Off (None): the action is "
        "applied as it is. The policies here chatter (knees and ankles 30-60% of their "
        "motion above 4 Hz, the human data 1-2%: scripts/jitter.py).",
    )
    reanchor_error: float = Field(
        default=3.0,
        gt=0,
        description="drift anchor: joint-angle distance (rad, L2 over the joints) that "
        "re-anchors. At 1.0 the policy's own exploration noise crossed it: 89% of the G1's "
        "environments re-anchored every step, i.e. the continuous anchor; at 2.0 (3-5% of "
        "steps) the reference inherited the robot's lean and its left foot touched the "
        "floor 8% of the time; at 3.0 (0.5%) it walks as in its data.",
    )
    reanchor_every_s: float = Field(
        default=0.5,
        gt=0,
        description="interval anchor: re-anchor every this many seconds of an episode "
        "(counted from the episode's start, so environments are staggered).",
    )
    reference_warp: bool = Field(
        default=False,
        description="gmp: time-warp the reference to the robot's steps through its preview "
        "(needs gait_preview): when a robot foot lands while the reference's is in the air, "
        "the reference skips to the frame where its foot lands; when the reference's foot "
        "would land while the robot's is in the air, it waits (at most "
        "reference_warp_hold_s). The reference stays the prior's own motion "
        "(gmpctl.locomotion.reference_warp).",
    )
    reference_warp_hold_s: float = Field(
        default=0.2, ge=0, description="reference_warp: the longest wait for the robot's foot (s)."
    )
    reanchor_min_air: float = Field(
        default=0.2,
        gt=0,
        description="touchdown anchor: the least air time (s) of a touchdown that re-anchors: "
        "a step, not a tap (the reference's own G1 swings last 0.33-0.4 s).",
    )
    reanchor_phase_tol: float = Field(
        default=0.1,
        ge=0,
        description="touchdown anchor: a robot foot that lands at most this long (s) after "
        "the reference's foot on that side is in phase and does not re-anchor (a robot "
        "stepping 0.1 s late earns 73% of the gait terms, 0.2 s late 50%: "
        "scripts/gait_reward_landscape.py).",
    )
    start_from_motion: float = Field(
        default=0.5,
        ge=0,
        le=1,
        description="Share of episodes that start from a random frame of the motion the "
        "prior was trained on (mid-stride, with its velocities and its stride-level "
        "velocity as the first command); the rest start from the default pose.",
    )
    command_curriculum: bool = Field(
        default=True,
        description="Widen the forward-command range as tracking improves: the upper bound "
        "starts at curriculum_vx_start and rises by 0.1 m/s whenever the finished episodes' "
        "mean linear-tracking kernel exceeds curriculum_threshold.",
    )
    penalty_start: float = Field(
        default=0.25,
        gt=0,
        le=1,
        description="Penalty curriculum: the regularisation penalties (not the termination, "
        "air-time or support terms) start at this share of their weights and grow linearly "
        "to the full weights over penalty_ramp_steps environment steps.",
    )
    penalty_ramp_steps: float = Field(
        default=8e6, ge=0, description="Environment steps over which penalties reach full weight."
    )
    curriculum_vx_start: float = Field(default=0.6, gt=0, description="First upper vx bound.")
    curriculum_threshold: float = Field(
        default=0.7, gt=0, le=1, description="Mean tracking kernel (0..1) that widens the range."
    )
    min_base_height: float = Field(
        default=0.45, gt=0, description="A base below this height (m) is a fall."
    )
    max_tilt_cos: float = Field(
        default=0.5,
        description="A fall when the base's up axis has a world z below this (cos of tilt).",
    )
    action_clip: float = Field(default=10.0, gt=0, description="Actions clipped to +-.")
    only_positive_rewards: bool = Field(
        default=True,
        description="Clip each step's summed reward (termination excluded) at zero, as "
        "legged_gym's only_positive_rewards does: early on the penalties outweigh the "
        "task terms and a policy would otherwise learn that falling early pays.",
    )
    commands: CommandConfig = Field(default_factory=CommandConfig, description="Commands.")
    randomization: Randomization = Field(
        default_factory=Randomization, description="Domain randomisation."
    )

    @field_validator("gait_preview")
    @classmethod
    def _preview_frames(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if any(not 1 <= k <= 50 for k in v) or list(v) != sorted(set(v)):
            raise ValueError(f"gait_preview {list(v)}: expected increasing frame counts in 1..50")
        return v

    @model_validator(mode="after")
    def _preview_source(self) -> TaskConfig:
        if self.gait_phase and not (self.gait and self.guidance == "gmp"):
            raise ValueError(
                f"gait_phase needs the GMP reference's gait (guidance gmp, gait on), got "
                f"guidance {self.guidance!r}" + ("" if self.gait else " with gait off")
            )
        if self.gait_preview and not (self.gait and self.guidance in ("gmp", "clock")):
            raise ValueError(
                "gait_preview needs a gait source (guidance gmp or clock, gait on), got "
                f"guidance {self.guidance!r}" + ("" if self.gait else " with gait off")
            )
        if self.reference_warp and not (self.gait and self.guidance == "gmp" and self.gait_preview):
            raise ValueError(
                "reference_warp needs the GMP reference's gait and its preview (guidance gmp, "
                "gait on, gait_preview set)"
            )
        if self.gait_phase_smooth and not self.gait_phase:
            raise ValueError("gait_phase_smooth needs gait_phase (the phase it smooths)")
        if self.anchor == "touchdown" and not (self.gait and self.guidance == "gmp"):
            raise ValueError(
                "anchor touchdown needs the GMP reference's gait (guidance gmp, gait on), got "
                f"guidance {self.guidance!r}" + ("" if self.gait else " with gait off")
            )
        if self.imitation_gate_yaw is not None and self.imitation_gate is None:
            raise ValueError("imitation_gate_yaw needs imitation_gate (the gate it is a factor of)")
        if self.imitation_gate_ramp_steps and self.imitation_gate is None:
            raise ValueError(
                "imitation_gate_ramp_steps needs imitation_gate (the gate it ramps in)"
            )
        if self.imitation_gate_tau is not None and self.imitation_gate is None:
            raise ValueError("imitation_gate_tau needs imitation_gate (the gate it averages for)")
        if self.yaw_tracking_averaged and self.imitation_gate_tau is None:
            raise ValueError(
                "yaw_tracking_averaged needs imitation_gate_tau (the average it reads)"
            )
        if not self.imitation_gate_gait and self.imitation_gate is None:
            raise ValueError(
                "imitation_gate_gait = false needs imitation_gate (the gate it exempts from)"
            )
        return self


#: Settings added after stage version 2 shipped, left out of the recorded config (and so
#: of the artifact id and the run folder) while at their default: runs and artifacts made
#: before they existed keep their ids, and ``--resume`` still finds their run folders.
LATER_SETTINGS: dict[str, dict[str, Any]] = {
    "ppo": {"symmetry": False, "warm_start_std": None, "mirror_loss": 0.0},
    "task": {
        "action_base": "default",
        "action_filter": None,
        "gait_preview": [],
        "gait_phase": False,
        "gait_phase_smooth": False,
        "imitation_gate": None,
        "imitation_gate_yaw": None,
        "imitation_gate_tau": None,
        "imitation_gate_ramp_steps": 0.0,
        "imitation_gate_gait": True,
        "yaw_tracking_averaged": False,
        "stand_reference": False,
        "reanchor_min_air": 0.2,
        "reanchor_phase_tol": 0.1,
        "reference_warp": False,
        "reference_warp_hold_s": 0.2,
    },
}
