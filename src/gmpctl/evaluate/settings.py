"""The settings of one ``gmpctl eval`` call that a ``--config`` file may hold."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from gmpctl.metrics.suite import DEFAULT_SEGMENT_SECONDS, DEFAULT_STRIDE_SECONDS


class EvalSettings(BaseModel):
    """What ``gmpctl eval`` measures and against what: the flags that a ``--config`` file
    may also set (the same names, underscores for dashes)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    metrics: str = "fid,dtw,melv"
    reference: str | None = None
    clip: list[str] | None = None
    reference_clip: list[str] | None = None
    exclude_reference_clip: list[str] | None = None
    holdout: bool = False
    segment_seconds: float = Field(default=DEFAULT_SEGMENT_SECONDS, ge=0.02, le=3600.0)
    stride_seconds: float = Field(default=DEFAULT_STRIDE_SECONDS, ge=0.02, le=3600.0)
