"""The settings of one ``gmpctl play`` call that a ``--config`` file may hold (what to
play and how to render it; the output paths stay flags)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class PlaySettings(BaseModel):
    """``gmpctl play``'s flags of the same names (underscores for dashes)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    clip: str | None = None
    command: str | None = None
    schedule: str | None = None
    seconds: float | None = Field(default=None, ge=0.0, le=3600.0)
    frames: int = Field(default=1000, ge=2)
    width: int = Field(default=640, ge=16)
    height: int = Field(default=480, ge=16)
    video_fps: float = Field(default=25.0, ge=1.0, le=1000.0)
