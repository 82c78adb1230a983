"""Schedules over training epochs: scheduled sampling probability, KL weight, learning rate.

Scheduled sampling (Bengio et al. 2015): within a training window, after each step the
next input is the model's own prediction with probability ``p(epoch)`` and the ground
truth otherwise. ``p`` is 0 (teacher forcing) until ``start`` (a fraction of the
epochs), rises linearly to ``p_max`` at ``end``, and stays there.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator


class SamplingSchedule(BaseModel):
    """Probability of feeding back the model's prediction, by training progress."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    start: float = Field(
        default=0.1, ge=0.0, le=1.0, description="Fraction of epochs of pure teacher forcing."
    )
    end: float = Field(
        default=0.5, ge=0.0, le=1.0, description="Fraction of epochs where p reaches p_max."
    )
    p_max: float = Field(
        default=1.0, ge=0.0, le=1.0, description="Final probability (0 = teacher forcing)."
    )

    @model_validator(mode="after")
    def _ordered(self) -> SamplingSchedule:
        if self.end < self.start:
            raise ValueError(f"end {self.end} must be >= start {self.start}")
        return self


def ramp(progress: float, start: float, end: float) -> float:
    """0 before ``start``, 1 from ``end``, linear in between (a step when equal)."""
    if progress >= end:
        return 1.0
    if progress < start:
        return 0.0
    return (progress - start) / (end - start)


def sampling_probability(schedule: SamplingSchedule, epoch: int, epochs: int) -> float:
    """``p`` for 0-based ``epoch`` of ``epochs`` (progress = epoch / epochs)."""
    return schedule.p_max * ramp(epoch / max(epochs, 1), schedule.start, schedule.end)


def kl_weight(beta: float, anneal: float, epoch: int, epochs: int) -> float:
    """KL annealing: ``beta`` ramped linearly from 0 over the first ``anneal`` of epochs."""
    if anneal <= 0:
        return beta
    return beta * min(1.0, (epoch + 1) / (anneal * max(epochs, 1)))


def learning_rate(lr_start: float, lr_end: float, epoch: int, epochs: int) -> float:
    """Exponential decay from ``lr_start`` at epoch 0 to ``lr_end`` at the last epoch."""
    if epochs <= 1:
        return lr_start
    frac = epoch / (epochs - 1)
    return math.exp(math.log(lr_start) + frac * (math.log(lr_end) - math.log(lr_start)))
